"""A simulated Universal Robots controller on loopback TCP, so the UR driver (`devices.ur_rtde`) runs end to end
over real sockets without a robot or URSim.

* RTDE server (the controller side of protocol v1/v2, `devices.rtde_protocol`): version negotiation (the
  accepted versions are configurable), URControl version, output recipes at the requested rate (at most the
  control rate: 125 Hz for software 3.x, 500 Hz for 5.x), input recipes, start/pause, data packages both
  ways, text messages for bad requests. Field names are checked against a catalogue of real RTDE names
  with their real types: an unknown name comes back NOT_FOUND, an input that another connected client
  writes (or registers 0..23 while a fieldbus is enabled) IN_USE, and such a recipe gets id 0.
* Secondary interface (port 30002 on a real controller): accepts URScript text; a new program replaces the
  running one. It cannot interpret URScript in general: it recognises the follow program of
  `devices.ur_script` (`parse_follow_program` reads its parameters) and executes that program's logic in
  Python each control cycle: the start wait, the watchdog on ``input_int_register_24``, the jump and
  deviation checks, the status in ``output_int_register_24``, ``stopl`` on stop. Other programs are
  recorded and refused (they end at once).
* The arm: a TCP pose (position + orientation) tracking the servo target like servoj: velocity feed-forward
  from the last two setpoints plus a correction with the lookahead time as time constant, under the
  controller's TCP speed and acceleration limits (linear and angular); ``stopl`` decelerates along the
  path; a protective stop brakes hard. Joints are not modelled (``actual_q`` and friends read zeros).
  The reported pose and speed carry a little Gaussian noise (seeded).
* Timing: fixed control cycles stamped cycles × period; a late thread catches up (`_control_loop`) and,
  like a busy controller, skips output packages it is too late for.

Fault switches for tests: `drop_inputs` (input packages are ignored, as if they were lost on the way),
`disconnect_clients()`, `protective_stop()`, `robot_mode` / `safety_mode` (settable while running).
"""
from __future__ import annotations

import collections
import logging
import math
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np

from slipgrip.devices import rtde_protocol as rp
from slipgrip.devices import ur_script
from slipgrip.devices.rotation_vector import rotation_matrix, rotation_vector

log = logging.getLogger(__name__)

CB3_VERSION = (3, 15, 8, 106339)    # a UR10 CB3 on software 3.15 (the paper's arm)
E_SERIES_VERSION = (5, 11, 6, 108249)

#: the fingers point down (tool +z → base −z), the grasp axis (tool +y) lies along base +x
DEFAULT_TCP_POSE = (0.40, -0.50, 0.30) + tuple(math.pi / math.sqrt(2.0) * np.array([1.0, 1.0, 0.0]))


def _output_catalogue() -> dict[str, str]:
    names = {
        "timestamp": "DOUBLE", "target_q": "VECTOR6D", "target_qd": "VECTOR6D", "actual_q": "VECTOR6D",
        "actual_qd": "VECTOR6D", "actual_current": "VECTOR6D", "actual_TCP_pose": "VECTOR6D",
        "actual_TCP_speed": "VECTOR6D", "actual_TCP_force": "VECTOR6D", "target_TCP_pose": "VECTOR6D",
        "target_TCP_speed": "VECTOR6D", "actual_digital_input_bits": "UINT64",
        "actual_digital_output_bits": "UINT64", "robot_mode": "INT32", "joint_mode": "VECTOR6INT32",
        "safety_mode": "INT32", "safety_status": "INT32", "runtime_state": "UINT32",
        "speed_scaling": "DOUBLE", "target_speed_fraction": "DOUBLE", "robot_status_bits": "UINT32",
        "safety_status_bits": "UINT32", "output_bit_registers0_to_31": "UINT32",
        "output_bit_registers32_to_63": "UINT32", "actual_execution_time": "DOUBLE",
    }
    for k in range(48):
        names[f"output_int_register_{k}"] = "INT32"
        names[f"output_double_register_{k}"] = "DOUBLE"
        names[f"input_int_register_{k}"] = "INT32"      # inputs can be read back as outputs
        names[f"input_double_register_{k}"] = "DOUBLE"
    return names


def _input_catalogue() -> dict[str, str]:
    names = {"speed_slider_mask": "UINT32", "speed_slider_fraction": "DOUBLE",
             "standard_digital_output_mask": "UINT8", "standard_digital_output": "UINT8",
             "configurable_digital_output_mask": "UINT8", "configurable_digital_output": "UINT8"}
    for k in range(48):
        names[f"input_int_register_{k}"] = "INT32"
        names[f"input_double_register_{k}"] = "DOUBLE"
    for k in range(64, 128):
        names[f"input_bit_register_{k}"] = "BOOL"
    return names


OUTPUT_CATALOGUE = _output_catalogue()
INPUT_CATALOGUE = _input_catalogue()


def _register_index(name: str) -> int | None:
    tail = name.rsplit("_", 1)[-1]
    return int(tail) if "register_" in name and tail.isdigit() else None


@dataclass(frozen=True)
class ArmLimits:
    """The controller's own TCP limits (what servoj can do) and the protective-stop braking."""

    speed: float = 1.0                    # m/s
    acceleration: float = 5.0             # m/s²
    angular_speed: float = 3.0            # rad/s
    angular_acceleration: float = 25.0    # rad/s²
    brake_deceleration: float = 10.0      # m/s² on a protective stop (angular scaled to stop together)


class _Session:
    """One RTDE client connection."""

    def __init__(self, sock: socket.socket, peer) -> None:
        self.sock, self.peer = sock, peer
        self.reader = rp.PackageReader()
        self.protocol = 1
        self.output: rp.Recipe | None = None
        self.output_period = 0.0
        self.next_due = 0.0
        self.inputs: dict[int, rp.Recipe] = {}
        self.owned: set[str] = set()
        self.started = False
        self.alive = True
        self.send_lock = threading.Lock()


class _FollowRun:
    """The follow program's state while the controller executes it."""

    def __init__(self, params: ur_script.FollowProgram, counter: int) -> None:
        self.params = params
        self.phase = "waiting"           # waiting → following → stopping → done
        self.start_counter = counter
        self.waited = 0.0
        self.last_counter = counter
        self.stale = 0.0
        self.previous: tuple[np.ndarray, np.ndarray] | None = None
        self.stop_code = 0


class SimulatedURController:
    """Controller side of RTDE + the secondary interface on 127.0.0.1 (ephemeral ports, see `url`)."""

    def __init__(self, version: tuple[int, int, int, int] = CB3_VERSION, *, tcp_pose=DEFAULT_TCP_POSE,
                 robot_mode: int = rp.ROBOT_MODE_RUNNING, safety_mode: int = rp.SAFETY_MODE_NORMAL,
                 accepted_protocols: tuple[int, ...] = (1, 2), limits: ArmLimits = ArmLimits(),
                 fieldbus: bool = False, pose_noise: float = 2e-6, speed_noise: float = 2e-4, seed: int = 0,
                 host: str = "127.0.0.1") -> None:
        self.version = tuple(version)
        self.control_rate = rp.CB3_MAX_FREQUENCY if self.version[0] < 5 else rp.E_SERIES_MAX_FREQUENCY
        self.robot_mode, self.safety_mode = robot_mode, safety_mode
        self.accepted_protocols = tuple(accepted_protocols)
        self.limits, self.fieldbus = limits, fieldbus
        self.pose_noise, self.speed_noise = pose_noise, speed_noise
        self.host = host
        self.drop_inputs = False
        pose = np.asarray(tcp_pose, float)
        if pose.shape != (6,) or not np.all(np.isfinite(pose)):
            raise ValueError(f"tcp_pose must be 6 finite numbers (x, y, z m, rotation vector rad), got {tcp_pose!r}")
        self._p, self._r = pose[:3].copy(), rotation_matrix(pose[3:])
        self._v, self._w = np.zeros(3), np.zeros(3)
        self._target: tuple[np.ndarray, np.ndarray] | None = None
        self._target_hist: collections.deque = collections.deque(maxlen=2)  # (t, p, R) of setpoint arrivals
        self._in_int, self._in_double = [0] * 48, [0.0] * 48
        self._out_int, self._out_double = [0] * 48, [0.0] * 48
        self._runtime_state = rp.RUNTIME_STOPPED
        self._run: _FollowRun | None = None
        self._rng = np.random.default_rng(seed)
        self._lock = threading.RLock()
        self._sessions: list[_Session] = []
        self._next_recipe_id = 1
        self._closing = False
        self._threads: list[threading.Thread] = []
        self._t0 = time.monotonic()
        self._time = 0.0
        self._catching_up = False
        #: every program text received on the secondary interface, and what happened to it
        self.programs: list[str] = []
        self.events: list[tuple[float, str]] = []
        self.messages_from_clients: list[tuple[str, str, int]] = []
        self.cycles = 0
        self.max_lateness = 0.0  # s: the latest the control thread woke up (this is not a real-time OS)
        self._rtde_sock: socket.socket | None = None
        self._secondary_sock: socket.socket | None = None

    # -- lifecycle -----------------------------------------------------------------------------------------
    def start(self) -> "SimulatedURController":
        self._rtde_sock = self._listen()
        self._secondary_sock = self._listen()
        self._t0 = time.monotonic()
        for target, name in ((self._accept_loop, "rtde-accept"), (self._secondary_loop, "secondary-accept"),
                             (self._control_loop, "control")):
            t = threading.Thread(target=target, name=f"simur-{name}", daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def _listen(self) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind((self.host, 0))
        s.listen(8)
        s.settimeout(0.2)
        return s

    def close(self) -> None:
        self._closing = True
        self.disconnect_clients()
        for s in (self._rtde_sock, self._secondary_sock):
            if s is not None:
                s.close()
        for t in self._threads:
            t.join(timeout=2.0)

    def __enter__(self) -> "SimulatedURController":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def rtde_port(self) -> int:
        return self._rtde_sock.getsockname()[1]

    @property
    def secondary_port(self) -> int:
        return self._secondary_sock.getsockname()[1]

    @property
    def url(self) -> str:
        """``ur://`` URL of this controller for `open_robot` / `URConfig.from_url`."""
        return f"ur://{self.host}:{self.rtde_port}?secondary_port={self.secondary_port}"

    # -- observation and faults ------------------------------------------------------------------------
    def tcp_pose(self) -> np.ndarray:
        """The arm's true TCP pose (no noise): x, y, z (m) and rotation vector (rad), base frame."""
        with self._lock:
            return np.concatenate([self._p, rotation_vector(self._r)])

    def tcp_speed(self) -> np.ndarray:
        with self._lock:
            return np.concatenate([self._v, self._w])

    @property
    def program_status(self) -> int:
        return self._out_int[ur_script.STATUS_REGISTER]

    @property
    def runtime_state(self) -> int:
        return self._runtime_state

    def input_registers(self) -> tuple[list[int], list[float]]:
        with self._lock:
            return list(self._in_int), list(self._in_double)

    def disconnect_clients(self) -> None:
        """Drops every RTDE connection at once (cable pulled, controller rebooting)."""
        with self._lock:
            sessions, self._sessions = list(self._sessions), []
        for s in sessions:
            self._drop(s)

    def protective_stop(self) -> None:
        """Safety mode PROTECTIVE_STOP: the arm brakes, the running program pauses."""
        with self._lock:
            self.safety_mode = rp.SAFETY_MODE_PROTECTIVE_STOP
            self._event("protective stop")

    def _event(self, text: str) -> None:
        self.events.append((self._time, text))
        log.info("simulated UR controller: %s", text)

    # -- RTDE server ------------------------------------------------------------------------------------
    def _accept_loop(self) -> None:
        while not self._closing:
            try:
                sock, peer = self._rtde_sock.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.settimeout(0.2)
            session = _Session(sock, peer)
            with self._lock:
                self._sessions.append(session)
            t = threading.Thread(target=self._serve, args=(session,), name="simur-rtde", daemon=True)
            t.start()

    def _drop(self, s: _Session) -> None:
        s.alive = False
        try:
            s.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        s.sock.close()
        with self._lock:
            s.owned.clear()
            if s in self._sessions:
                self._sessions.remove(s)

    def _serve(self, s: _Session) -> None:
        try:
            while s.alive and not self._closing:
                try:
                    data = s.sock.recv(65536)
                except socket.timeout:
                    continue
                if not data:
                    break
                for kind, payload in s.reader.feed(data):
                    self._handle(s, kind, payload)
        except (OSError, rp.RTDEProtocolError) as e:
            if s.alive:
                log.info("simulated UR controller: RTDE client %s dropped: %s", s.peer, e)
        finally:
            self._drop(s)

    def _reply(self, s: _Session, kind: int, payload: bytes) -> None:
        data = rp.encode_package(kind, payload)
        with s.send_lock:
            s.sock.sendall(data)

    def _text(self, s: _Session, message: str, level: int = rp.MessageLevel.ERROR) -> None:
        if s.protocol >= 2:
            payload = rp.encode_text_message(message[:255], "RTDE", level)
        else:
            payload = bytes([level]) + message.encode("utf-8")
        self._reply(s, rp.PackageType.TEXT_MESSAGE, payload)

    def _handle(self, s: _Session, kind: int, payload: bytes) -> None:
        T = rp.PackageType
        if kind == T.REQUEST_PROTOCOL_VERSION:
            version = rp.decode_protocol_request(payload)
            ok = version in self.accepted_protocols
            if ok:
                s.protocol = version
            self._reply(s, kind, rp.encode_accepted(ok))
        elif kind == T.GET_URCONTROL_VERSION:
            self._reply(s, kind, rp.encode_urcontrol_version(self.version))
        elif kind == T.CONTROL_PACKAGE_SETUP_OUTPUTS:
            self._setup_outputs(s, payload)
        elif kind == T.CONTROL_PACKAGE_SETUP_INPUTS:
            self._setup_inputs(s, payload)
        elif kind == T.CONTROL_PACKAGE_START:
            ok = s.output is not None
            if ok:
                s.started = True
                s.next_due = time.monotonic()
            self._reply(s, kind, rp.encode_accepted(ok))
        elif kind == T.CONTROL_PACKAGE_PAUSE:
            s.started = False
            self._reply(s, kind, rp.encode_accepted(True))
        elif kind == T.DATA_PACKAGE:
            self._input_data(s, payload)
        elif kind == T.TEXT_MESSAGE:
            if s.protocol >= 2:
                self.messages_from_clients.append(rp.decode_text_message(payload))
        else:
            self._text(s, f"unknown RTDE package type {kind}")

    def _new_recipe_id(self) -> int:
        rid = self._next_recipe_id
        self._next_recipe_id = rid % 255 + 1
        return rid

    def _setup_outputs(self, s: _Session, payload: bytes) -> None:
        if s.protocol >= 2:
            frequency, names = rp.decode_setup_outputs(payload)
        else:
            frequency, names = self.control_rate, rp.decode_setup_inputs(payload)
        types = tuple(OUTPUT_CATALOGUE.get(n, rp.NOT_FOUND) for n in names)
        if s.started:
            self._text(s, "output setup while synchronizing: pause first")
            self._reply(s, rp.PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, rp.encode_setup_reply(0, types))
            return
        if not (math.isfinite(frequency) and 0 < frequency <= self.control_rate):
            self._text(s, f"output frequency {frequency} Hz outside (0, {self.control_rate:g}]")
            self._reply(s, rp.PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, rp.encode_setup_reply(0, types))
            return
        if rp.NOT_FOUND in types or not names:
            self._reply(s, rp.PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, rp.encode_setup_reply(0, types))
            return
        with self._lock:
            rid = self._new_recipe_id()
        s.output = rp.Recipe(rid, tuple(names), types)
        s.output_period = 1.0 / frequency
        self._reply(s, rp.PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, rp.encode_setup_reply(rid, types))

    def _setup_inputs(self, s: _Session, payload: bytes) -> None:
        names = rp.decode_setup_inputs(payload)
        with self._lock:
            taken = set().union(*(o.owned for o in self._sessions if o is not s and o.alive))
            types = []
            for n in names:
                t = INPUT_CATALOGUE.get(n, rp.NOT_FOUND)
                idx = _register_index(n)
                fieldbus_reg = self.fieldbus and idx is not None and "bit_register" not in n and idx < 24
                if t != rp.NOT_FOUND and (n in taken or fieldbus_reg):
                    t = rp.IN_USE
                types.append(t)
            if rp.NOT_FOUND in types or rp.IN_USE in types or not names:
                rid = 0
            else:
                rid = self._new_recipe_id()
                s.inputs[rid] = rp.Recipe(rid, tuple(names), tuple(types))
                s.owned |= set(names)
        self._reply(s, rp.PackageType.CONTROL_PACKAGE_SETUP_INPUTS, rp.encode_setup_reply(rid, types))

    def _input_data(self, s: _Session, payload: bytes) -> None:
        rid = rp.data_recipe_id(payload)
        recipe = s.inputs.get(rid)
        if recipe is None:
            self._text(s, f"data package for unknown input recipe {rid}")
            return
        if not s.started or self.drop_inputs:
            return
        values = recipe.unpack(payload)
        with self._lock:
            pose_changed = False
            for name, value in values.items():
                idx = _register_index(name)
                if name.startswith("input_int_register_"):
                    self._in_int[idx] = int(value)
                elif name.startswith("input_double_register_"):
                    pose_changed |= ur_script.POSE_REGISTER <= idx < ur_script.POSE_REGISTER + 6 \
                        and self._in_double[idx] != value
                    self._in_double[idx] = float(value)
            if pose_changed:
                p, r = self._register_target()
                self._target_hist.append((self._time, p, r))

    # -- secondary interface (URScript) ---------------------------------------------------------------
    def _secondary_loop(self) -> None:
        while not self._closing:
            try:
                sock, _ = self._secondary_sock.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            threading.Thread(target=self._receive_script, args=(sock,), name="simur-script", daemon=True).start()

    def _receive_script(self, sock: socket.socket) -> None:
        sock.settimeout(0.2)
        buf = ""
        try:
            while not self._closing:
                try:
                    data = sock.recv(65536)
                except socket.timeout:
                    continue
                if not data:
                    break
                buf += data.decode("utf-8", "replace")
                buf = self._take_programs(buf)
        except OSError:
            pass
        finally:
            sock.close()
        if buf.strip():
            self._take_command(buf.strip())

    def _take_programs(self, buf: str) -> str:
        """Runs every complete top-level `def …` program in buf (it ends at an unindented `end` line) and
        every complete single line outside one; returns what is still incomplete."""
        while True:
            buf = buf.lstrip()
            if buf.startswith("def "):
                lines = buf.split("\n")
                ends = [i for i, ln in enumerate(lines) if ln.rstrip() == "end"]
                if not ends:
                    return buf
                self._load_program("\n".join(lines[:ends[0] + 1]) + "\n")
                buf = "\n".join(lines[ends[0] + 1:])
            elif "\n" in buf:
                line, _, buf = buf.partition("\n")
                self._take_command(line.strip())
            else:
                return buf

    def _take_command(self, line: str) -> None:
        with self._lock:
            self.programs.append(line)
            if line.startswith(("stopl(", "stopj(", "halt")) and self._run is not None:
                self._stop_program(self._run.stop_code or 0, f"stopped by a command: {line}")
            else:
                self._event(f"ignored script line {line[:60]!r}")

    def _load_program(self, text: str) -> None:
        with self._lock:
            self.programs.append(text)
            if self.robot_mode != rp.ROBOT_MODE_RUNNING or self.safety_mode != rp.SAFETY_MODE_NORMAL:
                self._event(f"program refused: robot mode {rp.mode_name(rp.ROBOT_MODES, self.robot_mode)}, "
                            f"safety mode {rp.mode_name(rp.SAFETY_MODES, self.safety_mode)}")
                return
            try:
                params = ur_script.parse_follow_program(text)
            except ValueError as e:
                self._event(f"program not runnable by the simulator: {e}")
                return
            if self._run is not None and self._run.phase in ("waiting", "following"):
                self._event("a new program replaces the running one")
            self._run = _FollowRun(params, self._in_int[ur_script.WATCHDOG_REGISTER])
            self._out_int[ur_script.STATUS_REGISTER] = ur_script.STATUS_WAITING
            self._runtime_state = rp.RUNTIME_PLAYING
            self._event("follow program started")

    # -- the control cycle --------------------------------------------------------------------------------
    def _control_loop(self) -> None:
        """Fixed control cycles like a real-time controller: every cycle advances the arm by exactly one
        period and stamps `timestamp` = cycles × period, and no cycle is lost: like a real controller's,
        `timestamp` stays on real time (the host maps it to its own clock to sample the setpoints; a clock
        that fell behind would make the arm play the host's moves late). This is not a real-time OS: when the
        thread wakes late it runs the missed cycles at once without sending their packages (to the host that
        looks like a busy controller skipping packages), then the current one, which it sends. The host had
        no package to answer in those cycles, so the program's watchdog does not count them (the simulator's
        own stalls do not look like a silent host) and servoj goes on along the host's last setpoint step."""
        period = 1.0 / self.control_rate
        next_t = time.monotonic()
        while not self._closing:
            next_t += period
            delay = next_t - time.monotonic()
            missed = 0
            if delay > 0:
                time.sleep(delay)
            else:
                self.max_lateness = max(self.max_lateness, -delay)
                missed = int(-delay / period)
            with self._lock:
                for _ in range(missed):
                    self._cycle(period, catching_up=True)
                self._cycle(period, catching_up=missed > 0)
            next_t += missed * period
            self._emit(time.monotonic())

    def _cycle(self, period: float, catching_up: bool) -> None:
        self.cycles += 1
        self._time = self.cycles * period
        self._catching_up = catching_up
        self._step(period, self._time)

    def _register_target(self) -> tuple[np.ndarray, np.ndarray]:
        r = ur_script.POSE_REGISTER
        pose = np.array(self._in_double[r:r + 6])
        return pose[:3], rotation_matrix(pose[3:])

    def _stop_program(self, code: int, why: str) -> None:
        run = self._run
        run.stop_code = code
        run.phase = "stopping"
        self._out_int[ur_script.STATUS_REGISTER] = code
        self._runtime_state = rp.RUNTIME_PLAYING  # stopl still executes
        self._event(f"follow program stopping, status {code}: {why}")

    def _step(self, dt: float, now: float) -> None:
        """One control cycle: the arm moves over the last dt at the velocity commanded then, and the program
        sets the velocity for the next cycle."""
        self._integrate(dt)
        run = self._run
        if self.robot_mode != rp.ROBOT_MODE_RUNNING or self.safety_mode not in (rp.SAFETY_MODE_NORMAL,
                                                                                 rp.SAFETY_MODE_REDUCED):
            if run is not None and run.phase in ("waiting", "following"):
                run.phase = "paused"
                self._runtime_state = (rp.RUNTIME_PAUSED if self.robot_mode == rp.ROBOT_MODE_RUNNING
                                       else rp.RUNTIME_STOPPED)
            self._decelerate(self.limits.brake_deceleration, dt)
            return
        if run is None or run.phase in ("done", "paused"):
            self._decelerate(self.limits.brake_deceleration, dt)
        elif run.phase == "waiting":
            self._wait_first_setpoint(run, dt)
            self._decelerate(self.limits.brake_deceleration, dt)
        elif run.phase == "following":
            self._follow(run, dt, now)
        elif run.phase == "stopping":
            self._decelerate(run.params.stop_acceleration, dt)
            if not self._v.any() and not self._w.any():
                run.phase = "done"
                self._runtime_state = rp.RUNTIME_STOPPED
                self._event(f"follow program ended, status {run.stop_code}")

    def _wait_first_setpoint(self, run: _FollowRun, dt: float) -> None:
        counter = self._in_int[ur_script.WATCHDOG_REGISTER]
        if counter != run.start_counter:
            run.phase, run.last_counter = "following", counter
            run.previous = self._register_target()
            self._out_int[ur_script.STATUS_REGISTER] = ur_script.STATUS_FOLLOWING
            return
        run.waited += dt
        if run.waited > run.params.start_timeout:
            self._stop_program(ur_script.STATUS_NO_SETPOINT, "no setpoint after the start")

    def _follow(self, run: _FollowRun, dt: float, now: float) -> None:
        prm = run.params
        counter = self._in_int[ur_script.WATCHDOG_REGISTER]
        if counter == run.last_counter:
            run.stale += 0.0 if self._catching_up else dt
        else:
            run.stale, run.last_counter = 0.0, counter
        p_t, r_t = self._register_target()
        p_prev, r_prev = run.previous
        if run.stale > prm.watchdog:
            self._stop_program(ur_script.STATUS_WATCHDOG, f"counter unchanged for {run.stale * 1e3:.0f} ms")
        elif (np.linalg.norm(p_t - p_prev) > prm.max_step_m
              or np.linalg.norm(rotation_vector(r_t @ r_prev.T)) > prm.max_step_rad):
            self._stop_program(ur_script.STATUS_JUMP, "setpoint jumped")
        elif (np.linalg.norm(p_t - self._p) > prm.max_deviation_m
              or np.linalg.norm(rotation_vector(r_t @ self._r.T)) > prm.max_deviation_rad):
            self._stop_program(ur_script.STATUS_DEVIATION, "setpoint too far from the arm")
        else:
            run.previous = (p_t, r_t)
            self._servo(p_t, r_t, prm.lookahead_time, prm.period, dt, now)
            return
        self._decelerate(prm.stop_acceleration, dt)

    def _servo(self, p_t: np.ndarray, r_t: np.ndarray, tau: float, period: float, dt: float, now: float) -> None:
        """servoj's tracking of the newest register target: the velocity the setpoints move at (their last
        step, while they keep coming) plus the remaining error over the lookahead time, within the
        controller's speed and acceleration limits."""
        v_ff, w_ff = np.zeros(3), np.zeros(3)
        hist = self._target_hist
        ahead = now - hist[-1][0] - period if hist else 0.0  # how long the newest setpoint is overdue
        if len(hist) == 2 and (ahead < 0.5 * period or self._catching_up and ahead < self._run.params.watchdog):
            # servoj's t: the host promised a setpoint every period; when this simulator skipped a package
            # (a late thread catching up) the host's next setpoint is that many periods further along
            (t0, p0, r0), (t1, p1, r1) = hist
            step = max(period, t1 - t0)
            v_ff = (p1 - p0) / step
            w_ff = rotation_vector(r1 @ r0.T) / step
            if self._catching_up and ahead > 0:  # where the setpoints the host had no package to answer would be
                p_t, r_t = p_t + v_ff * ahead, rotation_matrix(w_ff * ahead) @ r_t
        self._target = (p_t, r_t)
        v_cmd = v_ff + (p_t - self._p) / tau
        w_cmd = w_ff + rotation_vector(r_t @ self._r.T) / tau
        lim = self.limits
        self._v = self._limited(self._v, v_cmd, lim.speed, lim.acceleration * dt)
        self._w = self._limited(self._w, w_cmd, lim.angular_speed, lim.angular_acceleration * dt)

    @staticmethod
    def _limited(current: np.ndarray, wanted: np.ndarray, speed: float, max_change: float) -> np.ndarray:
        n = np.linalg.norm(wanted)
        if n > speed:
            wanted = wanted * (speed / n)
        change = wanted - current
        c = np.linalg.norm(change)
        return current + (change * (max_change / c) if c > max_change else change)

    def _decelerate(self, deceleration: float, dt: float) -> None:
        """Slows down along the path (stopl): linear speed by `deceleration`, angular in the same time."""
        speed = np.linalg.norm(self._v)
        if speed > 0:
            remaining = speed / deceleration
            if remaining <= dt:
                self._v, self._w = np.zeros(3), np.zeros(3)
                return
            scale = 1.0 - dt / remaining
            self._v, self._w = self._v * scale, self._w * scale
            return
        rate = np.linalg.norm(self._w)
        if rate > 0:
            step = self.limits.angular_acceleration * dt
            self._w = np.zeros(3) if rate <= step else self._w * (1.0 - step / rate)

    def _integrate(self, dt: float) -> None:
        self._p = self._p + self._v * dt
        self._r = rotation_matrix(self._w * dt) @ self._r
        u, _, vt = np.linalg.svd(self._r)  # keep it a rotation despite rounding
        self._r = u @ vt

    # -- output data --------------------------------------------------------------------------------------
    def _values(self) -> dict:
        rng = self._rng
        pose = np.concatenate([self._p + rng.normal(0, self.pose_noise, 3),
                               rotation_vector(rotation_matrix(rng.normal(0, self.pose_noise, 3)) @ self._r)])
        speed = np.concatenate([self._v, self._w]) + rng.normal(0, self.speed_noise, 6)
        target = self._target or (self._p, self._r)
        running = self._runtime_state == rp.RUNTIME_PLAYING
        v = {
            "timestamp": self._time, "actual_TCP_pose": pose.tolist(), "actual_TCP_speed": speed.tolist(),
            "target_TCP_pose": np.concatenate([target[0], rotation_vector(target[1])]).tolist(),
            "target_TCP_speed": np.concatenate([self._v, self._w]).tolist(), "robot_mode": self.robot_mode,
            "safety_mode": self.safety_mode, "safety_status": self.safety_mode,
            "runtime_state": self._runtime_state, "speed_scaling": 1.0, "target_speed_fraction": 1.0,
            # bit 0 power on, 1 program running, 2 teach button, 3 power button
            "robot_status_bits": (1 if self.robot_mode >= 4 else 0) | (2 if running else 0),
            "safety_status_bits": 1 << (self.safety_mode - 1) if self.safety_mode >= 1 else 0,
            "actual_execution_time": 0.3e-3,
        }
        for k in range(48):
            v[f"output_int_register_{k}"] = self._out_int[k]
            v[f"output_double_register_{k}"] = self._out_double[k]
            v[f"input_int_register_{k}"] = self._in_int[k]
            v[f"input_double_register_{k}"] = self._in_double[k]
        return v

    def _emit(self, now: float) -> None:
        due = []
        with self._lock:
            values = None
            for s in self._sessions:
                if s.started and s.output is not None and now >= s.next_due - 0.5 / self.control_rate:
                    s.next_due += s.output_period
                    if s.next_due < now - s.output_period:
                        s.next_due = now + s.output_period
                    values = values or self._values()
                    due.append((s, s.output.pack({n: values.get(n, _zero(t)) for n, t in
                                                  zip(s.output.names, s.output.types)})))
        for s, payload in due:
            try:
                self._reply(s, rp.PackageType.DATA_PACKAGE, payload)
            except OSError:
                self._drop(s)


def _zero(kind: str):
    if kind in rp.VECTOR_LENGTHS:
        return [0] * rp.VECTOR_LENGTHS[kind]
    return False if kind == "BOOL" else 0


class ControllerWrist:
    """The simulated arm's wrist as the host sees it (devices.ur_rtde.TCPWrist on the controller's true TCP),
    for a virtual plant whose object the arm moves: `state()` like a Robot's."""

    def __init__(self, controller: SimulatedURController, config=None) -> None:
        from slipgrip.devices.ur_rtde import TCPWrist, URConfig

        self.controller = controller
        self._wrist = TCPWrist(config or URConfig(host=controller.host), controller.tcp_pose())
        self._lock = threading.Lock()

    def state(self):
        with self._lock:
            return self._wrist.update(self.controller.tcp_pose(), self.controller.tcp_speed(), time.monotonic())
