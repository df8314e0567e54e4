"""The URScript program that makes a Universal Robots arm follow the host's TCP setpoints.

`URRobot` sends it once, on connect, to the controller's secondary interface (TCP port 30002; on e-Series
the robot must be in Remote Control mode for that). It then runs on the controller:

* registers (RTDE inputs the host writes every cycle): ``input_double_register_24..29`` = target TCP pose
  ``p[x, y, z, rx, ry, rz]`` in the base frame (m, rotation vector in rad) for program cycle N,
  ``30..35``, ``36..41``, ``42..47`` = the targets for cycles N + 1, N + 2, N + 3 (`SETPOINTS` poses in
  all), ``input_int_register_25`` = N, ``input_int_register_24`` = a counter the host increments with every
  answer (the watchdog);
* outputs (RTDE ``output_int_register_24``, one of `STATUS_NAMES`): 1 waiting for the host's first setpoint,
  2 following, ≥ 3 stopped and why; ``output_int_register_25`` = the program's cycle number (0 when it
  starts, +1 per cycle), which the host reads with every sample and answers with N = that number + 1;
* each cycle of ``period`` s it takes the target the host planned for this very cycle (number c: the pose
  c − N of the newest answer; past its last, see below) and hands it to ``servoj`` (inverse
  kinematics near the current joints, ``lookahead_time``/``gain`` smoothing), once per controller step:
  servoj's ``t`` is the controller's step time (``steptime``: 0.008 s on CB3, 0.002 s on e-Series, the
  program stops at the start if ``get_steptime()`` says otherwise), as UR's ServoJ article asks ("a new
  setpoint (q) in each time step"), not the RTDE period. A cycle longer than a step (e-Series below 500 Hz)
  servos along the straight line from the last target to this one (``interpolate_pose``), reaching it at
  the cycle's end. Choosing by cycle number, an
  answer that arrives a cycle later than the host could know (its package crossed a cycle boundary on the
  way) neither repeats a target nor skips one: up to two late answers in a row cost nothing; after that it
  goes on along the last target's step for up to `FollowProgram.extrapolated` cycles (a target that stopped
  would make servoj brake the arm hard, a jerk a held object may slip under), then holds. That horizon covers
  the host's specified lateness `HOST_LATENESS` in every configuration (at least `EXTRAPOLATED` cycles). It
  stops the arm with ``stopl(stop_acceleration)``
  and ends when the counter has not changed for more than ``watchdog`` s (the host went silent), when the
  target jumps by more than ``max_step_m``/``max_step_rad`` in one cycle (garbage in the registers, stale
  setpoints from an earlier session), or when it is more than ``max_deviation_m``/``max_deviation_rad``
  away from the arm's actual pose.

The program is generated from `FollowProgram`. The simulated controller (`sim.ur_controller`) runs this text
with its URScript interpreter, so what the tests see is what this program does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

POSE_REGISTER = 24      # input_double_register_24..29: target pose for program cycle N, then
SETPOINTS = 4           # the targets for cycles N + 1..N + 3 in 30..35, 36..41, 42..47
EXTRAPOLATED = 3        # at least this many cycles past the last target the program goes on along its last step
#: the latest the host's answer to a sample may arrive after the cycle it was due in (s), which the program's
#: extrapolation must cover without holding a target: the driver answers in its receive thread as the sample
#: arrives (`ur_rtde.URRobot._on_sample`); on a 2-core machine with the other core busy that thread waits up
#: to one scheduler slice to run (CFS: 0.75 ms × (1 + log2 of 2 CPUs) = 1.5 ms), up to the interpreter's
#: switch interval for the GIL (Python's default 5 ms; URRobot lowers it to 0.5 ms while following, so this
#: holds whatever the process set), and one slice more if the GIL's holder is itself preempted:
#: 2 × 1.5 + 5 = 8 ms. (The later setpoints N + 2, N + 3 of an answer cover its crossing a cycle boundary.)
HOST_LATENESS = 0.008
WATCHDOG_REGISTER = 24  # input_int_register_24: setpoint counter
FIRST_CYCLE_REGISTER = 25  # input_int_register_25: N, the program cycle of the first target
STATUS_REGISTER = 24    # output_int_register_24: program status
CYCLE_REGISTER = 25     # output_int_register_25: the program's cycle number
PROGRAM_NAME = "slipgrip_follow"

STATUS_NOT_STARTED = 0
STATUS_WAITING = 1
STATUS_FOLLOWING = 2
STATUS_WATCHDOG = 3
STATUS_JUMP = 4
STATUS_DEVIATION = 5
STATUS_NO_SETPOINT = 6
STATUS_STEPTIME = 7
STATUS_NAMES = {
    STATUS_NOT_STARTED: "not started",
    STATUS_WAITING: "waiting for the host's first setpoint",
    STATUS_FOLLOWING: "following",
    STATUS_WATCHDOG: "stopped: no new setpoint from the host within the watchdog time",
    STATUS_JUMP: "stopped: the setpoint jumped further in one cycle than the speed limit allows",
    STATUS_DEVIATION: "stopped: the setpoint was too far from the arm's actual pose",
    STATUS_NO_SETPOINT: "stopped: the host sent no setpoint after the program started",
    STATUS_STEPTIME: "stopped: the controller's step time is not the one the program was made for",
}
CB3_STEPTIME = 0.008      # s, the control step of controller software 3.x (125 Hz)
E_SERIES_STEPTIME = 0.002  # s, 5.x (500 Hz)


@dataclass(frozen=True)
class FollowProgram:
    """Parameters of the follow program (s, m, rad, m/s²)."""

    period: float = 0.008             # one program cycle = the host's setpoint period (1 / RTDE rate)
    steptime: float = CB3_STEPTIME    # the controller's control step (get_steptime()): servoj's t
    watchdog: float = 0.1             # stop when the counter has not changed for longer than this
    start_timeout: float = 2.0        # stop when no setpoint arrives this long after the program starts
    max_step_m: float = 0.026         # largest target step in one cycle
    max_step_rad: float = 0.11
    max_deviation_m: float = 0.02     # largest distance between target and actual pose
    max_deviation_rad: float = 0.2
    lookahead_time: float = 0.05      # servoj smoothing, URScript allows [0.03, 0.2] s
    gain: float = 500.0               # servoj proportional gain, URScript allows [100, 2000]
    stop_acceleration: float = 2.0    # stopl deceleration, m/s²

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"follow program {f.name} must be a finite number > 0, got {v!r}")
        if not 0.002 <= self.period <= 0.1:
            raise ValueError(f"follow program period must be in [0.002, 0.1] s, got {self.period}")
        if abs(self.period / self.steptime - self.substeps) > 1e-6 or self.substeps < 1:
            raise ValueError(f"follow program period ({self.period} s) must be a whole number of controller "
                             f"steps ({self.steptime} s: 0.008 s on CB3, 0.002 s on e-Series)")
        if self.watchdog < 2 * self.period:
            raise ValueError(f"watchdog ({self.watchdog} s) must cover at least two periods ({self.period} s)")
        if not 0.03 <= self.lookahead_time <= 0.2:
            raise ValueError(f"servoj lookahead_time must be in [0.03, 0.2] s, got {self.lookahead_time}")
        if not 100 <= self.gain <= 2000:
            raise ValueError(f"servoj gain must be in [100, 2000], got {self.gain}")

    @property
    def extrapolated(self) -> int:
        """Cycles past the newest answer's last target the program goes on along its last step before it holds:
        enough cycles of `period` to cover HOST_LATENESS (e-Series at 500 Hz: ⌈8 / 2⌉ = 4), at least
        EXTRAPOLATED (CB3: 3 × 8 ms)."""
        return max(EXTRAPOLATED, math.ceil(HOST_LATENESS / self.period - 1e-9))

    @property
    def substeps(self) -> int:
        """Controller steps per program cycle: servoj calls per setpoint."""
        return round(self.period / self.steptime)

    def script(self) -> str:
        """The URScript program text (one `def … end`, ready for the secondary interface)."""
        poses = ["p[" + ", ".join(f"read_input_float_register({POSE_REGISTER + 6 * n + k})" for k in range(6)) + "]"
                 for n in range(SETPOINTS)]
        choose = "\n".join(f"    {'if' if n == 0 else 'elif'} n {'<=' if n == 0 else '=='} {n}:\n"
                           f"      return {poses[n]}" for n in range(SETPOINTS - 1))
        # past the newest answer's last target: on along its last step (pose3 ∘ (pose2⁻¹ ∘ pose3) per cycle) for
        # up to `extrapolated` cycles, then held there; holding at once would brake the arm hard (servoj servos
        # to a target that stopped: gain × lookahead_time × velocity, 25 m/s² per m/s at the defaults)
        choose += (f"\n    end\n    local last = {poses[-1]}\n    local step = pose_trans(pose_inv({poses[-2]}), last)"
                   f"\n    local k = {SETPOINTS - 1}\n    while k < n and k < {SETPOINTS - 1 + self.extrapolated}:"
                   f"\n      last = pose_trans(last, step)\n      k = k + 1\n    end\n    return last")
        w, s, n, c = WATCHDOG_REGISTER, STATUS_REGISTER, FIRST_CYCLE_REGISTER, CYCLE_REGISTER
        consts = "\n".join(f"  SG_{f.name.upper()} = {getattr(self, f.name)!r}" for f in fields(self))
        consts += f"\n  SG_SUBSTEPS = {self.substeps}"
        return f"""def {PROGRAM_NAME}():
  # slipgrip: follow TCP pose setpoints streamed over RTDE (slipgrip/devices/ur_script.py)
{consts}
  def sg_rotation_between(a, b):
    local d = pose_trans(pose_inv(a), b)
    return norm([d[3], d[4], d[5]])
  end
  def sg_setpoint(cycle):
    # the target the host planned for program cycle `cycle` (registers of the newest answer)
    local n = cycle - read_input_integer_register({n})
{choose}
  end
  write_output_integer_register({s}, {STATUS_WAITING})
  local cycle = 0
  write_output_integer_register({c}, cycle)
  local last = read_input_integer_register({w})
  local waited = 0.0
  while read_input_integer_register({w}) == last and waited <= SG_START_TIMEOUT:
    sleep(SG_PERIOD)
    cycle = cycle + 1
    write_output_integer_register({c}, cycle)
    waited = waited + SG_PERIOD
  end
  local stop_code = 0
  if read_input_integer_register({w}) == last:
    stop_code = {STATUS_NO_SETPOINT}
  end
  if norm(get_steptime() - SG_STEPTIME) > 0.000001:
    stop_code = {STATUS_STEPTIME}
  end
  last = read_input_integer_register({w})
  local previous = sg_setpoint(cycle)
  local stale = 0.0
  if stop_code == 0:
    write_output_integer_register({s}, {STATUS_FOLLOWING})
  end
  while stop_code == 0:
    local count = read_input_integer_register({w})
    if count == last:
      stale = stale + SG_PERIOD
    else:
      stale = 0.0
      last = count
    end
    local target = sg_setpoint(cycle)
    local actual = get_actual_tcp_pose()
    if stale > SG_WATCHDOG:
      stop_code = {STATUS_WATCHDOG}
    elif point_dist(previous, target) > SG_MAX_STEP_M or sg_rotation_between(previous, target) > SG_MAX_STEP_RAD:
      stop_code = {STATUS_JUMP}
    elif point_dist(actual, target) > SG_MAX_DEVIATION_M or sg_rotation_between(actual, target) > SG_MAX_DEVIATION_RAD:
      stop_code = {STATUS_DEVIATION}
    else:
      # one servoj per controller step (its t), along the straight line from the last target to this one
      local step = 1.0
      while step <= SG_SUBSTEPS:
        local x = interpolate_pose(previous, target, step / SG_SUBSTEPS)
        local q = get_inverse_kin(x, qnear=get_actual_joint_positions())
        servoj(q, t=SG_STEPTIME, lookahead_time=SG_LOOKAHEAD_TIME, gain=SG_GAIN)
        step = step + 1.0
      end
      previous = target
      cycle = cycle + 1
      write_output_integer_register({c}, cycle)
    end
  end
  write_output_integer_register({s}, stop_code)
  stopl(SG_STOP_ACCELERATION)
  textmsg("slipgrip_follow stopped, status ", stop_code)
end
"""

