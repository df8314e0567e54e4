"""`Gripper`: the session a researcher uses — grasp an unknown object, learn its friction in two seconds,
then hold, slide, rotate or hinge it in hand. Runs on the simulated plant by default (lockstep, faster than
real time) and on hardware through a RealtimeRuntime; the controllers cannot tell the difference.

Every method blocks until its motion is done. The servo checks on every tick and every window: stale F/T or
velocity data or invalid velocity estimates make the active slip controller fall back to slip-avoidance at
the last safe force (never below `f_min`), and an object that leaves the grasp is reported; both go to
`events`.

Leaving the session (normally, by an exception or by Ctrl-C) applies `SessionConfig.on_exit`: "hold" keeps
an object that is in the grasp at the last safe force and hands it to the firmware's watchdog hold (which
limits |V| to its hold_v_max), "release" opens the fingers and disarms. With `log_path` every tick and
event is recorded to an MCAP file (slipgrip.recording), closed intact on every way out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from slipgrip._core import ffi, lib
from slipgrip.control.frames import average_in_middle, planar_wrench
from slipgrip.control.linear_slip import LinearSlip, LinearSlipConfig
from slipgrip.control.rotational_slip import Hinge, HingeConfig, RotationalSlip, RotationalSlipConfig
from slipgrip.control.runtime import LockstepRuntime
from slipgrip.control.servo import FLAGS, FORCE, IDLE, OPEN
from slipgrip.control.slip_avoidance import ContactEstimate, SlipAvoidance, SlipAvoidanceConfig
from slipgrip.estimation import estimate_friction, estimate_radius

OPEN_LOOP, NO_COMMAND, LINK_DOWN = FLAGS["open_loop"], FLAGS["no_command"], FLAGS["link_down"]
_C = TypeVar("_C", SlipAvoidanceConfig, LinearSlipConfig, RotationalSlipConfig, HingeConfig)


def ft_reason(flags: int) -> str:
    """Which box and why, from the servo's supervisor flags."""
    out = []
    for k in (1, 2):
        if flags & FLAGS[f"ft{k}_never"]:
            out.append(f"box {k} never answered")
        elif flags & FLAGS[f"ft{k}_stale"]:
            out.append(f"box {k} silent")
        if flags & FLAGS[f"ft{k}_status"]:
            out.append(f"box {k} reports an error")
        if flags & FLAGS[f"ft{k}_saturated"]:
            out.append(f"box {k} saturated")
    return ", ".join(out) or "?"


def older_age(ft_age: np.ndarray) -> np.ndarray:
    """Per tick, the older of the two boxes' record ages (n, 2) → (n,), s; −1 when a box has no usable record
    yet (a box that never answered is not read as fresh because the other one is)."""
    a = np.asarray(ft_age, dtype=float).reshape(-1, 2)
    return np.where((a < 0).any(axis=1), -1.0, a.max(axis=1))


@dataclass
class Readings:
    """The newest tick of the servo: wrench per finger (2, 6) in {S1}, {S2} (tare removed, N, N·m), its time
    (s), the grasp force (N), the supervisor's flags and each box's record age (s, −1: never)."""

    ft: np.ndarray
    time: float
    f_n: float
    flags: int
    ft_age: np.ndarray
    gripper: object = None  # newest gripper telemetry (slipgrip.protocol.Message), None before any


@dataclass(frozen=True)
class SessionConfig:
    period: float = 0.002            # grasp-force loop, s (500 Hz; 0.001 for 1 kHz)
    ft_max_age: float = 0.05         # s
    velocity_max_age: float = 0.1    # s
    f_min: float = 2.0               # N: the fallback never holds with less
    drop_force: float = 0.3          # N: below it for drop_time, while grasping, the object is gone
    drop_time: float = 0.1           # s
    max_force: float = 45.0          # N: the paper's measured maximum; grasp() refuses more, controllers clamp
    open_voltage: float = 2.0        # V used to release
    on_exit: str = "hold"            # "hold" or "release": what leaving the session does with a grasped object
    realtime_priority: bool = True   # on devices: SCHED_FIFO (spinning the last 100 µs) and mlockall for the C
    #                                  servo thread where permitted; an "info" event says when they are not

    def __post_init__(self) -> None:
        if self.period not in (0.002, 0.001):
            raise ValueError(f"period must be 0.002 (500 Hz) or 0.001 s (1 kHz), got {self.period}")
        if self.on_exit not in ("hold", "release"):
            raise ValueError(f"on_exit must be 'hold' or 'release', got {self.on_exit!r}")


@dataclass
class Event:
    time: float
    kind: str      # "fallback", "dropped", "info"
    text: str


@dataclass
class Session:
    contact: ContactEstimate | None = None
    events: list[Event] = field(default_factory=list)
    log: list[tuple] = field(default_factory=list)  # (t, mode, f_d, f_n, V, f̄ (3), v̄ (3))


class Gripper:
    """See the module docstring. `runtime` is a LockstepRuntime or a RealtimeRuntime: either way the
    grasp-force loop and the slip controllers are the host servo in C (slipgrip.control.servo, slip.h), which
    steps the active controller once per pair of velocity windows with the boards' own dt; this object chooses
    the controller and the target, and reads back its ticks, windows and the controller's state."""

    def __init__(self, runtime, config: SessionConfig | None = None, log_path=None,
                 metadata: dict | None = None) -> None:
        self.rt = runtime
        self.config = config or SessionConfig()
        if abs(self.rt.period - self.config.period) > 1e-9:
            raise ValueError(f"the runtime's servo runs at {self.rt.period} s, the session asks for "
                             f"{self.config.period} s")
        self.servo = runtime.servo
        self.recorder = None
        if log_path is not None:
            from slipgrip.recording import Recorder

            self.recorder = Recorder(log_path, {"period_s": self.config.period, **(metadata or {})})
        self._closed = False
        self._ticks = 0
        self.state = Session()
        self.f_d = 0.0
        self.mode = "idle"
        self._law = ffi.new("sg_servo_law_t *")  # the servo's slip law as last read (_sync_law)
        self._law_events = 0
        self._active = None  # (law field, LinearSlip / RotationalSlip) the servo runs; _sync_law copies its state back
        self._armed = False
        self._grasping = False
        self.readings: Readings | None = None
        self._low_since = None
        self._last_telemetry = None
        self._ft_stale = False
        self._link_down_since: float | None = None
        self._rearms = 0
        # estimate_contact collects here, per finger, one (arrival s, F/T wrench (6,), v (3,)) per velocity
        # window: the wrench is the mean over the ticks within that window's own span (arrival − dt, arrival],
        # so a host that takes several windows at once still gets one sample per window, each with its force
        self._window_rows: list[list] | None = None
        self._ft_ticks: list = []  # (tick times s (n,), wrenches (n, 2, 6)) absorbed while collecting
        # beside state.log, per tick: the supervisor's flags, the older box's record age (s, −1: never) and how
        # late the tick ran after its deadline (s)
        self.tick_flags: list[int] = []
        self.tick_ft_age: list[float] = []
        self.tick_late: list[float] = []
        #: per tick, the sequence number of the GRIPPER_COMMAND the servo sent (0: none was sent); the
        #: voltage it carried is the log row's V
        self.tick_command_seq: list[int] = []
        #: every velocity window per finger as the servo received it (slipgrip.control.servo.Window)
        self.windows: tuple[list, list] = ([], [])
        #: ground truth of a served simulated plant in another process (slipgrip.sim.virtual.PlantTruth)
        self.truth = None
        for note in getattr(runtime, "notes", []):
            self._event("info", note)

    # -- opening -------------------------------------------------------------------------------
    @classmethod
    def simulated(cls, obj: str = "wood", config: SessionConfig | None = None, plants=None, seed: int = 1,
                  overrides: dict | None = None, log_path=None, sensing: str = "ideal") -> "Gripper":
        """A session on the simulated plant with one of the paper's objects standing on the table.
        `plants` (an AlignedPlants) saves the boot when many sessions run; `seed` seeds the sensor noise;
        `overrides` change the object (sg_plant_object_config_t fields, e.g. {"cog": (0.0, 0.04)});
        `sensing` the velocity sensors' profile ("ideal", "paper-defects": docs/sensing_defects.md)."""
        import dataclasses

        from slipgrip.control.servo import ServoConfig
        from slipgrip.experiments.step_response import AlignedPlants
        from slipgrip.sim.objects import grasp_object, with_sensing

        config = config or SessionConfig()
        plants = plants or AlignedPlants()
        plant = plants.new(with_sensing(dataclasses.replace(grasp_object(obj), seed=seed), obj, sensing))
        servo = ServoConfig(period=config.period, ft_max_age=config.ft_max_age,
                            velocity_max_age=config.velocity_max_age, max_force=config.max_force, priority=0,
                            lock_memory=False)
        return cls(LockstepRuntime(plant, obj=obj, overrides=overrides, config=servo), config, log_path,
                   {"runtime": "lockstep", "object": obj, "seed": seed, "sensing": sensing})

    @classmethod
    def open(cls, gripper: str, ft: list[str], velsense: list[str] = (), robot=None,
             config: SessionConfig | None = None, log_path=None) -> "Gripper":
        """A real-time session on devices: gripper URL (serial://…), two netft:// URLs, the two velocity-sensor
        URLs (needed by the slip controllers) and a Robot (default: a SimulatedRobot that only keeps time).
        The devices are opened and configured here, then handed to the servo thread (C)."""
        from slipgrip.control.runtime import RealtimeRuntime
        from slipgrip.control.servo import ServoConfig
        from slipgrip.devices import NetFTClient, open_device

        if len(ft) != 2:
            raise ValueError(f"need two F/T sensors (one per finger), got {len(ft)}")
        if len(velsense) not in (0, 2):
            raise ValueError(f"need zero or two velocity sensors, got {len(velsense)}")
        config = config or SessionConfig()
        opened: list = []
        try:
            g = open_device(gripper, "gripper")
            opened.append(g)
            clients = []
            for u in ft:
                clients.append(NetFTClient(u))
                opened.append(clients[-1])
                clients[-1].start()
            vs = []
            for u in velsense:
                vs.append(open_device(u, "velsense"))
                opened.append(vs[-1])
            servo = ServoConfig(period=config.period, ft_max_age=config.ft_max_age,
                                velocity_max_age=config.velocity_max_age, max_force=config.max_force,
                                priority=80 if config.realtime_priority else 0, lock_memory=config.realtime_priority)
            rt = RealtimeRuntime(g, clients, vs, robot, servo)
        except BaseException:
            for dev in reversed(opened):
                dev.close()
            raise
        g = cls(rt, config, log_path,
                {"runtime": "realtime", "gripper": gripper, "ft": ",".join(ft), "velsense": ",".join(velsense)})
        from slipgrip.sim.virtual import plant_truth

        g.truth = plant_truth(gripper)  # None on hardware: only a served simulated plant registers one
        return g

    def __enter__(self) -> "Gripper":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        why = "" if exc_type is None else f" after {exc_type.__name__}: {exc}".rstrip(": ")
        self.close(why)

    def close(self, why: str = "") -> None:
        """Applies `on_exit` to a grasped object (hold at the last safe force, or release) and closes the log.
        Safe to call more than once; the log is closed even if the devices no longer answer."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._armed and self._grasping and self.config.on_exit == "hold":
                f_safe = min(max(self.f_d, self.config.f_min), self.config.max_force)
                self._set_law(lib.SG_SLIP_NONE)
                self.mode = "exit-hold"
                self._set_force(f_safe)
                first = len(self.tick_flags)
                self.run(0.1)  # settle at the safe force before the firmware's watchdog takes over
                if not self.rt.link_up() or any(f & LINK_DOWN for f in self.tick_flags[first:]):
                    from slipgrip.devices.link import DeviceError
                    raise DeviceError(f"the gripper link is down: {f_safe:.2f} N not applied; the firmware's "
                                      "watchdog policy acts on the last voltage it received")
                self._event("exit", f"session closed{why}: holding at {f_safe:.2f} N; the gripper's watchdog "
                                    f"keeps the last voltage within its hold_v_max")
            elif self._armed:
                self.release()
                self._event("exit", f"session closed{why}: released")
        except Exception as e:  # noqa: BLE001 - a dead link must not keep the log from closing
            self._event("exit", f"session closed{why}: could not apply on_exit ({type(e).__name__}: {e})")
            raise
        finally:
            try:
                self._report_losses()
                self.rt.close()
            finally:
                if self.recorder is not None:
                    self.recorder.close()

    def _report_losses(self) -> None:
        """What the servo's rings could not keep (nothing is lost without being counted), as an event."""
        s = self.servo.snapshot()
        lost = {"ticks": s.tick_overflow, "velocity windows": s.window_overflow, "frames": s.frame_overflow,
                "bytes to the devices": s.tx_overflow}
        if any(lost.values()):
            self._event("fallback", "the servo's rings overflowed (the host fell behind): " +
                        ", ".join(f"{n} {what}" for what, n in lost.items() if n) + " lost")

    # -- the loop --------------------------------------------------------------------------------
    def _event(self, kind: str, text: str, t: float | None = None) -> None:
        """Records an event at `t` (s, the runtime's clock; default now)."""
        t = self.rt.now() if t is None else t
        self.state.events.append(Event(t, kind, text))
        if self.recorder is not None:
            self.recorder.write("/events", t, kind=kind, text=text)

    def _set_force(self, f_d: float) -> None:
        """The grasp force the servo controls to from now on (N; the servo clamps to ±max_force)."""
        self.f_d = f_d
        if self._armed:
            self.servo.set_target(FORCE, f_d)

    def _step(self, limit: float) -> None:
        """Lets up to `limit` s pass (until the next velocity window), then takes in what the servo did."""
        self.rt.advance(limit)
        self.rt.pump.pump()
        ticks = self.servo.ticks()
        if len(ticks):
            self._absorb(ticks)
        self._control()
        self.rt.complete()  # lockstep: the period's tick runs now, with what the controller just set
        ticks = self.servo.ticks()
        if len(ticks):
            self._absorb(ticks)

    def _absorb(self, ticks) -> None:
        """Ticks into the log and the recording; F/T staleness, link and drop events."""
        t = ticks["t_us"] * 1e-6
        ft = ticks["ft"].astype(float)
        f_bar = average_in_middle(planar_wrench(ft[:, 0]), planar_wrench(ft[:, 1]))
        v_bar = average_in_middle(ticks["v"][:, 0].astype(float), ticks["v"][:, 1].astype(float))
        commanded = (ticks["flags"] & NO_COMMAND) == 0
        voltage = np.where(commanded, ticks["voltage"], 0.0)
        f_n = ticks["f_n"].astype(float)
        rows = list(zip(t.tolist(), [self.mode] * len(t), ticks["f_d"].astype(float).tolist() if self._armed else
                        [self.f_d] * len(t), f_n.tolist(), voltage.tolist(), *f_bar.T.tolist(), *v_bar.T.tolist()))
        self.state.log.extend(rows)
        if self._window_rows is not None:
            self._ft_ticks.append((t, ft))
        self.tick_flags.extend(ticks["flags"].tolist())
        self.tick_ft_age.extend(older_age(ticks["ft_age"]).tolist())
        self.tick_late.extend(((ticks["t_us"] - ticks["deadline_us"]).astype(float) * 1e-6).tolist())
        self.tick_command_seq.extend(ticks["command_seq"].astype(int).tolist())
        last = ticks[-1]
        telemetry = self.rt.gripper_link.latest("gripper_telemetry")
        self.readings = Readings(ft[-1].copy(), float(t[-1]), f_n[-1], int(last["flags"]), ticks[-1:]["ft_age"][0],
                                 telemetry)
        if self.recorder is not None:
            for k in range(len(t)):
                self.recorder.write("/grasp", t[k], mode=self.mode, f_d=rows[k][2], f_n=rows[k][3], voltage=rows[k][4],
                                    f_bar=list(f_bar[k]), v_bar=list(v_bar[k]))
                self.recorder.write("/ft", t[k], finger1=ft[k, 0], finger2=ft[k, 1],
                                    age=float(older_age(ticks["ft_age"][k:k + 1])[0]))
            if telemetry is not None and telemetry is not self._last_telemetry:
                self._last_telemetry = telemetry
                self.recorder.write("/gripper", t[-1], state=int(telemetry.state), flags=int(telemetry.flags),
                                    opening=float(telemetry.opening), voltage=float(telemetry.voltage))
            self._ticks += len(t)
            if self._ticks % 250 < len(t):
                self.recorder.flush()
        if self._armed:
            stale = (ticks["flags"] & OPEN_LOOP) != 0
            for k in np.flatnonzero(np.diff(np.concatenate([[self._ft_stale], stale]).astype(int))):
                self._event("fallback" if stale[k] else "info", f"F/T data stale: open-loop voltage for "
                            f"{ticks['f_d'][k]:.2f} N ({ft_reason(int(ticks['flags'][k]))})" if stale[k] else
                            "F/T data fresh again: closed loop")
            self._ft_stale = bool(stale[-1])
            down = (ticks["flags"] & LINK_DOWN) != 0
            if down.any() and self._link_down_since is None:
                k = int(np.argmax(down))
                self._link_down_since = float(t[k])
                self._event("fallback", "gripper link down (the port failed); the firmware's watchdog takes over")
        snap = self.servo.snapshot()
        if snap.rearms != self._rearms:
            self._rearms = snap.rearms
            if self._link_down_since is not None:
                self._event("info", f"gripper link back after {t[-1] - self._link_down_since:.2f} s: re-armed")
                self._link_down_since = None
        if self._grasping and self.mode in ("hold", "slide", "rotate", "hinge"):
            for k in range(len(t)):
                if f_n[k] < self.config.drop_force:
                    self._low_since = t[k] if self._low_since is None else self._low_since
                    if t[k] - self._low_since >= self.config.drop_time:
                        self._event("dropped", f"grasp force {f_n[k]:.2f} N for {self.config.drop_time} s: the "
                                               f"object left the grasp")
                        self._grasping = False
                        self._set_law(lib.SG_SLIP_NONE)
                        self.mode = "lost"
                        break
                else:
                    self._low_since = None

    @property
    def pairs(self) -> int:
        """Slip-law steps on a window of each finger, as the servo counted them."""
        return int(self._law.pairs)

    def _control(self) -> None:
        """Velocity windows into the log, the recording and the estimation; then the servo's slip law read back
        (the servo steps it in C on each pair of windows, slip.h): its force, its mode, its fallbacks."""
        for k in (0, 1):
            got = self.servo.windows(k)
            if got:
                self.windows[k].extend(got)
                if self._window_rows is not None:
                    self._collect_windows(k, got)
                if self.recorder is not None:
                    for w in got:
                        self.recorder.write(f"/velocity{k + 1}", w.arrival, v=w.v, dt=w.dt, board_time=w.board_time,
                                            used_mask=w.used_mask)
        self._sync_law()

    #: sg_slip_kind → (the session's mode while the servo runs that law, the law's field for its controller)
    LAWS = {lib.SG_SLIP_HOLD: ("hold", "hold"), lib.SG_SLIP_LINEAR: ("slide", "linear"),
            lib.SG_SLIP_ROTATE: ("rotate", "rotate"), lib.SG_SLIP_HINGE: ("hinge", "hinge")}

    def _set_law(self, kind: int, ctrl=None) -> None:
        """The servo steps `ctrl` (the slip controller of sg_slip_kind `kind`; its state is copied) from now on,
        with the session's slip-avoidance as the hold it falls back to or ends in; SG_SLIP_NONE: no law, f_d
        stays what _set_force sets."""
        self._sync_law()  # what the previous law did up to now
        law = ffi.new("sg_slip_law_t *")
        law.kind = kind
        if kind != lib.SG_SLIP_NONE:
            law.hold = SlipAvoidance(self._need_contact(), self._limited(SlipAvoidanceConfig)).c[0]
            setattr(law, self.LAWS[kind][1], ctrl.c[0])  # a hold's own state replaces the default one
            law.f_min = self.config.f_min
        self.servo.set_law(law)
        self._active = (self.LAWS[kind][1], ctrl) if kind in (lib.SG_SLIP_LINEAR, lib.SG_SLIP_ROTATE) else None
        self._sync_law()

    def _sync_law(self) -> None:
        """Reads the servo's law: its f_d and mode, the active controller's state, and any fallback it made."""
        run = self._law
        self.servo.law(run)
        if run.events != self._law_events:
            self._law_events = run.events
            if run.event != lib.SG_LAW_EVENT_DONE:
                self._event("fallback", f"{self.LAWS.get(run.event_from, ('?',))[0]} → hold at {run.event_f_d:.2f} "
                                        f"N: {self._law_event_reason(run)}", run.event_us * 1e-6)
        if self._active is not None:  # a slide or rotation: its wrapper reads what the servo made of it
            name, ctrl = self._active
            ctrl.c[0] = getattr(run.law, name)
        if run.law.kind != lib.SG_SLIP_NONE:
            self.mode = self.LAWS[run.law.kind][0]
            self.f_d = float(lib.sg_slip_law_f_d(ffi.addressof(run.law)))

    def _law_event_reason(self, run) -> str:
        """Why the servo made the law (an sg_servo_law_t) a hold, in words."""
        if run.event == lib.SG_LAW_EVENT_FT_STALE:
            return f"F/T data stale ({ft_reason(int(run.event_flags))})"
        if run.event == lib.SG_LAW_EVENT_VEL_STALE:
            fingers = ", ".join(str(k + 1) for k in (0, 1) if run.event_finger & (1 << k))
            return f"velocity data stale (finger {fingers}: no window for {self.config.velocity_max_age * 1e3:.0f} ms)"
        return "a velocity sensor has fewer than two valid chips"

    def _collect_windows(self, k: int, windows) -> None:
        """Estimation samples of finger k: each valid window (≥ 2 chips used) with the mean F/T wrench (finger
        k's sensor) of the ticks absorbed in its span (≈ 4 at 500 Hz; in lockstep the period's own tick runs
        just after)."""
        if not self._ft_ticks:
            return
        t = np.concatenate([c[0] for c in self._ft_ticks])
        ft = np.concatenate([c[1] for c in self._ft_ticks])
        for w in windows:
            inside = (t > w.arrival - w.dt) & (t <= w.arrival)
            if w.valid and inside.any():
                self._window_rows[k].append((w.arrival, ft[inside, k].mean(axis=0), np.array(w.v, dtype=float)))
        keep = t > t[-1] - 0.1  # the ticks of the last 100 ms are enough for any window still to come
        self._ft_ticks = [(t[keep], ft[keep])]

    def run(self, seconds: float) -> None:
        """Keeps the current mode for `seconds`."""
        t_end = self.rt.now() + max(seconds, self.config.period)
        while (left := t_end - self.rt.now()) > 1e-9:
            self._step(min(left, self.POLL))

    #: longest wait between looks at the servo, s (the velocity staleness limit is 0.1 s)
    POLL = 0.01

    def _run_until(self, done, timeout: float, what: str) -> None:
        t_end = self.rt.now() + timeout
        while not done():
            if self.rt.now() > t_end:
                raise TimeoutError(f"{what} did not finish within {timeout:.1f} s")
            self._step(self.POLL)

    def true_pose(self) -> np.ndarray | None:
        """The object's true (x, y, θ) in the grasp (m, m, rad) when a simulated plant is behind the session
        (lockstep, an in-process virtual plant, or a served one), else None."""
        plant = getattr(self.rt, "plant", None)
        if plant is not None:
            return np.array(plant.object_pose, dtype=float)
        return None if self.truth is None else np.array(self.truth.pose(), dtype=float)

    @property
    def force(self) -> float:
        """Measured grasp force, N."""
        return float(self.readings.f_n) if self.readings else 0.0

    def _telemetry(self):
        return self.rt.gripper_link.latest("gripper_telemetry")

    # -- commands ----------------------------------------------------------------------------------
    def bias_ft(self, seconds: float = 0.2, open_first: bool | None = None) -> None:
        """Tares both F/T sensors (average over `seconds`, nothing in the grasp). With `open_first` (default:
        on devices) the fingers open for 0.3 s and the gripper disarms first: a session that starts where the
        last one left an object squeezed (its exit hold, or a served plant's re-placed object) would otherwise
        tare the squeeze away. In lockstep the plant is fresh and the fingers are open already."""
        if open_first if open_first is not None else self.rt.realtime:
            self.release()
            self.run(0.05)  # the pads leave the object, the sensors settle
        self.run(0.02)  # what came before the call does not count
        first = len(self.state.log)
        tare = self.servo.tare
        samples = []
        t_end = self.rt.now() + seconds
        while (left := t_end - self.rt.now()) > 0:
            self._step(min(self.POLL, left))
            samples.append(self.readings.ft + tare)
        if len(self.state.log) == first:
            raise RuntimeError("no F/T data to tare with")
        untrusted = [f for f in self.tick_flags[first:] if f & OPEN_LOOP]
        if untrusted:  # a silent, never-answering or faulted box would tare a frozen or zero reading away
            raise RuntimeError(f"cannot tare the F/T sensors: {ft_reason(untrusted[0])}")
        self.servo.tare = np.mean(samples, axis=0)

    def grasp(self, force: float = 5.0, timeout: float = 5.0) -> None:
        """Arms the gripper and closes on the object until the grasp force is `force` N."""
        if not 0 < force <= self.config.max_force:
            raise ValueError(f"force must be in (0, {self.config.max_force}] N, got {force}")
        self._arm(always=True)
        self._set_law(lib.SG_SLIP_NONE)
        self.mode = "grasp"
        self._set_force(force)
        self._run_until(lambda: self.force > 0.9 * force, timeout, f"grasp at {force} N")
        self.run(0.2)
        self._grasping = True

    def command_force(self, force: float, amplitude: float = 0.0, frequency: float = 0.0) -> float:
        """Arms the gripper if needed and controls the grasp force to `force` N (negative opens), with no slip
        controller (the step-response experiment, fixed-force comparisons). With `amplitude` (N) and `frequency`
        (Hz) the servo itself adds amplitude·sin(2π·frequency·(t − t₀)) at every tick (t its deadline), a
        sinusoidal reference no Python scheduling can delay, until the next command. Returns t₀ (s, the
        runtime's clock)."""
        if not abs(force) + abs(amplitude) <= self.config.max_force:
            raise ValueError(f"force ± amplitude must be within ±{self.config.max_force} N, got {force} ± {amplitude}")
        self._arm()
        self._set_law(lib.SG_SLIP_NONE)
        self.mode = "force"
        self._set_force(force)
        t0 = self.rt.now()
        if amplitude:
            self.servo.set_sine(amplitude, frequency, t0)
        return t0

    def home(self, timeout: float = 20.0) -> None:
        """Finds both end stops at low voltage and zeroes the opening (the gripper must be idle)."""
        if self._armed:
            self._disarm()
        self.run(0.05)
        self.rt.send("gripper_home")
        self._run_until(lambda: self._telemetry() is not None and self._telemetry().state == 5, 1.0, "homing start")
        self._run_until(lambda: self._telemetry().state != 5, timeout, "homing")
        if not self._telemetry().flags & 2:  # SG_GRIPPER_FLAG_HOMED
            raise RuntimeError(f"homing failed (detail {self._telemetry().detail})")

    def _arm(self, always: bool = False) -> None:
        """ARM (when not armed, or `always`) once the board is idle, armed, or in the watchdog state a previous
        session left it in (an explicit ARM resumes)."""
        if self._armed and not always:
            return
        self._run_until(lambda: self._telemetry() is not None and self._telemetry().state in (2, 3, 4), 5.0,
                        "gripper boot")
        self.rt.send("gripper_arm")
        self._armed = True

    def _disarm(self) -> None:
        self.servo.set_target(IDLE)
        self.rt.send("gripper_disarm")
        self._armed = False

    def open_fingers(self, voltage: float) -> None:
        """Opens the fingers at `voltage` V (> 0), open loop: the servo's OPEN mode sends exactly that voltage
        through the setpoint path (f_d = −voltage·k_f with the servo's k_f), whatever the sensors measure, until
        the next command. Arms first when needed (a session starting where the last one left an object
        squeezed)."""
        if not 0 < voltage <= self.config.max_force / self.servo.k_f:
            raise ValueError(f"voltage must be in (0, {self.config.max_force / self.servo.k_f:.2f}] V, got {voltage}")
        self._set_law(lib.SG_SLIP_NONE)
        self.mode, self._grasping = "release", False
        self._arm()
        self.f_d = -voltage * self.servo.k_f  # V = −f_d/k_f = voltage
        self.servo.set_target(OPEN, self.f_d)

    def release(self) -> None:
        """Opens the fingers at `open_voltage` for 0.3 s (open_fingers) and disarms."""
        self.open_fingers(self.config.open_voltage)
        self.run(0.3)
        self._disarm()
        self.mode = "idle"

    def estimate_contact(self, d_e: float = 0.010, t_1: float = 0.2, t_2: float = 0.8,
                         theta_e: float = math.radians(10), t_theta: float = 0.5) -> ContactEstimate:
        """The paper's exploration (object still on the table, grasped at the current force): linear
        move down d_e in t_2 (Alg. 1), rotation θ_e in t_θ and back (Alg. 2); both fingers averaged."""
        t0 = self.rt.now()
        self.rt.robot.linear_exploration(d_e, t_1, t_2)
        t_rot = t0 + t_1 + t_2
        self.rt.robot.rotational_exploration(theta_e, t_theta)
        t_end = self.rt.robot.busy_until()  # once: a driver may fold finished moves away
        rows: list[list] = [[], []]
        fingers = []
        self._window_rows, self._ft_ticks = rows, []
        try:
            while self.rt.now() < t_end + 0.05:
                self._step(self.POLL)
        finally:
            self._window_rows, self._ft_ticks = None, []
        if min(len(r) for r in rows) < 10:
            raise RuntimeError(f"exploration saw only {min(len(r) for r in rows)} velocity windows of a finger")
        for k in (0, 1):
            t = np.array([r[0] for r in rows[k]])
            ft = np.array([r[1] for r in rows[k]])
            v = np.array([r[2] for r in rows[k]])
            lin = (t > t0) & (t < t_rot)
            rot = t >= t_rot
            fric = estimate_friction(ft[lin, 0], ft[lin, 1], -ft[lin, 2], v[lin, 0], v[lin, 1], v[lin, 2])
            r = estimate_radius(ft[rot, 5], -ft[rot, 2], v[rot, 0], v[rot, 1], v[rot, 2], fric.mu_c, fx=ft[rot, 0],
                                fy=ft[rot, 1])
            fingers.append((fric.mu_c, r))
        self.state.contact = ContactEstimate(float(np.mean([f[0] for f in fingers])),
                                             float(np.mean([f[1] for f in fingers])))
        self._event("info", f"contact: μ_c {self.state.contact.mu_c:.3f}, r {self.state.contact.r * 1e3:.2f} mm")
        return self.state.contact

    def _need_contact(self) -> ContactEstimate:
        if self.state.contact is None:
            raise RuntimeError("no contact estimate yet: call estimate_contact() after grasp()")
        return self.state.contact

    def _limited(self, config_type: type[_C]) -> _C:
        """The default config of a slip controller with the session's max_force (N) as its clamp."""
        return config_type(max_force=self.config.max_force)

    def _start_hold(self, initial: float | None = None) -> None:
        ctrl = SlipAvoidance(self._need_contact(), self._limited(SlipAvoidanceConfig),
                             initial=initial if initial is not None else self.f_d)
        self._set_law(lib.SG_SLIP_HOLD, ctrl)  # its f_d now, not at the next pair of windows

    def lift(self, height: float = 0.05, duration: float = 1.0) -> None:
        """Lifts the object off the table with the arm, holding it with slip-avoidance."""
        self._start_hold()
        self.rt.robot.move((0.0, 0.0, height), duration)
        self.run(0.05)
        self.rt.lift_off()
        self.run(duration)

    def hold(self, seconds: float) -> None:
        """Slip-avoidance for `seconds`."""
        if self.mode != "hold":
            self._start_hold()
        self.run(seconds)

    def slide(self, distance: float, duration: float) -> float:
        """Lets the object slide `distance` m along gravity in `duration` s, then holds it. Returns the
        distance measured by the velocity sensors."""
        if not (0 < distance <= 0.1) or not (0 < duration <= 30):
            raise ValueError(f"slide needs 0 < distance ≤ 0.1 m and 0 < duration ≤ 30 s, got {distance}, {duration}")
        ctrl = LinearSlip(distance, duration, self._need_contact(), f_start=max(self.f_d, self.config.f_min),
                          config=self._limited(LinearSlipConfig))
        self._set_law(lib.SG_SLIP_LINEAR, ctrl)
        self._run_until(lambda: self.mode != "slide", duration + 3.0, "slide")  # the servo holds when it is done
        return ctrl.p

    def rotate(self, angle: float, duration: float) -> float:
        """Lets gravity turn the object by `angle` rad in the grasp in `duration` s, then holds it."""
        if not (0 < angle <= math.pi) or not (0 < duration <= 30):
            raise ValueError(f"rotate needs 0 < angle ≤ π rad and 0 < duration ≤ 30 s, got {angle}, {duration}")
        ctrl = RotationalSlip(angle, duration, self._need_contact(), f_start=max(self.f_d, self.config.f_min),
                              config=self._limited(RotationalSlipConfig))
        self._set_law(lib.SG_SLIP_ROTATE, ctrl)
        self._run_until(lambda: self.mode != "rotate", duration + 3.0, "rotate")  # the servo holds when it is done
        return ctrl.theta

    def hinge(self, angle: float, duration: float, settle: float = 0.5) -> None:
        """Turns the wrist by `angle` rad in `duration` s while the object hangs free in the grasp; hinge
        mode runs `settle` s first, so the grasp is down at the hinge force before the wrist moves."""
        if not (abs(angle) <= math.pi) or not (0 < duration <= 30) or not (0 <= settle <= 5):
            raise ValueError(f"hinge needs |angle| ≤ π rad, 0 < duration ≤ 30 s and 0 ≤ settle ≤ 5 s, got "
                             f"{angle}, {duration}, {settle}")
        ctrl = Hinge(self._need_contact(), self._limited(HingeConfig), initial=self.f_d)
        self._set_law(lib.SG_SLIP_HINGE, ctrl)
        self.run(settle)
        self.rt.robot.rotate(angle, duration)
        self.run(duration + 0.3)
        self._start_hold(self.f_d)
