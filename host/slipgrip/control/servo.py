"""The host servo (host/csrc/servo.c) from Python: grasp-force loop, supervisor and device decoding in C,
in lockstep with the plant or in its own real-time thread on the device file descriptors.

Python sets the target (mode, f_d), reads consistent snapshots and drains three lossless rings: every tick
(`ticks()`, a numpy structured array in SI units), every velocity window per finger, every other frame
(gripper telemetry, replies) which `ServoLink` turns back into the request/reply API of a serial link.
Times are seconds on the servo's clock (CLOCK_MONOTONIC in real time, the plant's clock in lockstep).
"""
from __future__ import annotations

import collections
import os
import termios
import threading
import time
import tty
from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np

from slipgrip._core import ffi, lib
from slipgrip.protocol import Decoder, Message, encode

GRIPPER, VELSENSE1, VELSENSE2 = lib.SG_SERVO_GRIPPER, lib.SG_SERVO_VELSENSE1, lib.SG_SERVO_VELSENSE2
IDLE, FORCE, OPEN = lib.SG_SERVO_IDLE, lib.SG_SERVO_FORCE, lib.SG_SERVO_OPEN

#: Supervisor flags by name (sg_supervisor_flag).
FLAGS = {n[len("SG_SUP_"):].lower(): int(getattr(lib, n)) for n in dir(lib) if n.startswith("SG_SUP_")}
FT_UNTRUSTED = lib.SG_SUP_OPEN_LOOP


def _tick_dtype() -> np.dtype:
    """numpy layout of sg_servo_tick_t, read from the C struct (never hand-copied)."""
    def off(name: str) -> int:
        return ffi.offsetof("sg_servo_tick_t", name)
    fields = [("t_us", "<u8"), ("deadline_us", "<u8"), ("flags", "<u4"), ("mode", "u1"), ("gripper_state", "u1"),
              ("command_seq", "<u2"), ("f_d", "<f4"), ("f_n", "<f4"), ("voltage", "<f4"), ("ft", "<f4", (2, 6)),
              ("ft_age", "<f4", (2,)), ("v", "<f4", (2, 3))]
    formats = [f[1] if len(f) == 2 else (f[1], f[2]) for f in fields]
    return np.dtype({"names": [f[0] for f in fields], "formats": formats,
                     "offsets": [off(f[0]) for f in fields], "itemsize": ffi.sizeof("sg_servo_tick_t")})


TICK_DTYPE = _tick_dtype()


@dataclass(frozen=True)
class Window:
    """One velocity-sensor window: arrival on the host clock (s), the board's own clock (s) and its length."""

    arrival: float
    board_time: float
    dt: float
    v: np.ndarray          # (v_x, v_y, ω) in {S_i}, m/s, m/s, rad/s
    valid: bool            # the fusion used ≥ 2 chips
    used_mask: int         # chips the fusion used (bit j: chip j)
    valid_mask: int        # chips in sync for the whole window
    rejected: int          # chip dropped by the outlier rejection, 0..2, or −1
    counts: tuple[int, ...]  # counts per chip and axis in the window, chip-major (x₁, y₁, x₂, y₂, x₃, y₃)


@dataclass
class ServoConfig:
    """period s (0.002 or 0.001), F/T and velocity staleness limits s, |f_d| limit N, each Net F/T box's counts
    per N and per N·m (box 0, box 1: NetFTClient.counts_per_force / counts_per_torque, from the box's
    configuration; a single number is used for both boxes), and in real time the SCHED_FIFO priority to ask
    for (0: none) and whether to mlockall."""

    period: float = 0.002
    ft_max_age: float = 0.05
    velocity_max_age: float = 0.1
    max_force: float = 45.0
    counts_per_force: float | tuple[float, float] = 1e6
    counts_per_torque: float | tuple[float, float] = 1e6
    priority: int = 80
    lock_memory: bool = True


class Servo:
    """One sg_servo_t. In lockstep the caller drives it (servo_lockstep); `start` runs it in real time."""

    def __init__(self, config: ServoConfig | None = None) -> None:
        self.config = config or ServoConfig()
        c = self.config
        cfg = ffi.new("sg_servo_config_t *")
        lib.sg_servo_default_config(cfg)
        cfg.period_us = int(round(c.period * 1e6))
        cfg.supervisor.ft_max_age_us = int(round(c.ft_max_age * 1e6))
        cfg.supervisor.velocity_max_age_us = int(round(c.velocity_max_age * 1e6))
        cfg.supervisor.max_force = c.max_force
        for name in ("counts_per_force", "counts_per_torque"):
            value = getattr(c, name)
            per_box = (value, value) if isinstance(value, (int, float)) else tuple(value)
            if len(per_box) != 2:
                raise ValueError(f"{name} must be one number or one per box (2), got {value!r}")
            getattr(cfg, name)[0:2] = [float(v) for v in per_box]
        cfg.priority, cfg.lock_memory = int(c.priority), int(bool(c.lock_memory))
        self.c = ffi.new("sg_servo_t *")
        status = lib.sg_servo_init(self.c, cfg)
        if status != lib.SG_OK:
            raise ValueError(f"servo configuration refused: {ffi.string(lib.sg_status_name(status)).decode()} "
                             f"(period {c.period} s in 0.0005..0.01, ft_max_age > 0, max_force > 0, counts > 0, "
                             f"priority 0..99)")
        self._ticks = ffi.new("sg_servo_tick_t[1024]")
        self._windows = ffi.new("sg_servo_window_t[256]")
        self._frames = ffi.new("sg_servo_frame_t[256]")
        self._snap = ffi.new("sg_servo_snapshot_t *")
        self._tare = np.zeros((2, 6))
        self.running = False

    # -- target ------------------------------------------------------------------------------------------
    def set_target(self, mode: int, f_d: float = 0.0) -> None:
        status = lib.sg_servo_set_target(self.c, mode, float(f_d))
        if status != lib.SG_OK:
            raise ValueError(f"servo target refused: mode {mode} (0 idle, 1 force, 2 open), f_d {f_d} N (must be "
                             "finite)")

    @property
    def k_f(self) -> float:
        """The setpoint path's force-per-volt gain k_f, N/V (V = −f/k_f)."""
        return float(self.c.cfg.setpoint.k_f)

    def set_sine(self, amplitude: float, frequency: float, start: float) -> None:
        """From now on every tick adds amplitude·sin(2π·frequency·(t − start)) to f_d (N, Hz; t the tick's
        deadline and start in s on the servo's clock); amplitude 0 switches it off, and so does set_target."""
        status = lib.sg_servo_set_sine(self.c, float(amplitude), float(frequency), int(round(start * 1e6)))
        if status != lib.SG_OK:
            raise ValueError(f"sine reference refused: amplitude {amplitude} N (finite, ≥ 0), frequency {frequency} Hz "
                             f"(finite, 0 < f < {0.5 / self.config.period:g})")

    @property
    def tare(self) -> np.ndarray:
        return self._tare.copy()

    @tare.setter
    def tare(self, value) -> None:
        t = np.asarray(value, dtype=float).reshape(2, 6)
        if lib.sg_servo_set_tare(self.c, ffi.new("float[12]", t.ravel().tolist())) != lib.SG_OK:
            raise ValueError(f"tare must be 12 finite values (N, N·m), got {t}")
        self._tare = t

    def set_law(self, law) -> None:
        """Makes `law` (an sg_slip_law_t *) the slip law the servo steps on each pair of velocity windows."""
        if lib.sg_servo_set_law(self.c, law) != lib.SG_OK:
            raise ValueError(f"unknown slip law kind {law.kind}")

    def law(self, out) -> None:
        """Copies the servo's slip law, its counters and last event into `out` (an sg_servo_law_t *)."""
        lib.sg_servo_get_law(self.c, out)

    def queue(self, link: int, data: bytes) -> bool:
        """Queues frame bytes towards a link; False when its queue is full (counted in the snapshot)."""
        return lib.sg_servo_queue_tx(self.c, link, data, len(data)) == lib.SG_OK

    # -- reading -----------------------------------------------------------------------------------------
    def snapshot(self):
        """A consistent copy of the state (sg_servo_snapshot_t; times in µs)."""
        lib.sg_servo_snapshot(self.c, self._snap)
        return self._snap

    def ticks(self) -> np.ndarray:
        """Every tick since the last call (TICK_DTYPE), oldest first."""
        parts = []
        while True:
            n = lib.sg_servo_drain_ticks(self.c, self._ticks, 1024)
            if n:
                parts.append(np.frombuffer(ffi.buffer(self._ticks, n * TICK_DTYPE.itemsize), TICK_DTYPE).copy())
            if n < 1024:
                break
        return np.concatenate(parts) if parts else np.zeros(0, TICK_DTYPE)

    def windows(self, finger: int) -> list[Window]:
        out = []
        while True:
            n = lib.sg_servo_drain_windows(self.c, finger, self._windows, 256)
            for i in range(n):
                w = self._windows[i]
                out.append(Window(w.arrival_us * 1e-6, w.time_us * 1e-6, float(w.dt), np.array(list(w.v)),
                                  w.used_mask != 0, int(w.used_mask), int(w.valid_mask), int(w.rejected),
                                  tuple(w.counts)))
            if n < 256:
                return out

    def frames(self) -> list[tuple[int, float, object]]:
        """(link, arrival s, sg_proto_frame_t copy) of every other frame since the last call."""
        out = []
        while True:
            n = lib.sg_servo_drain_frames(self.c, self._frames, 256)
            for i in range(n):
                f = self._frames[i]
                frame = ffi.new("sg_proto_frame_t *", f.frame)
                out.append((int(f.link), f.arrival_us * 1e-6, frame))
            if n < 256:
                return out

    # -- real time ---------------------------------------------------------------------------------------
    def start(self, gripper_fd: int = -1, velsense_fds=(-1, -1), ft_fds=(-1, -1)) -> None:
        """Hands the fds to the real-time thread, which owns (and closes) them from now on."""
        status = lib.sg_servo_start(self.c, gripper_fd, velsense_fds[0], velsense_fds[1], ft_fds[0], ft_fds[1])
        if status != lib.SG_OK:
            raise RuntimeError(f"cannot start the servo thread: {ffi.string(lib.sg_status_name(status)).decode()}")
        self.running = True

    def set_fd(self, link: int, fd: int) -> None:
        if lib.sg_servo_set_fd(self.c, link, fd) != lib.SG_OK:
            os.close(fd)
            raise RuntimeError("the servo thread is not running")

    def wait_windows(self, seen: int, timeout: float) -> int:
        """Blocks (without the GIL) until more than `seen` velocity windows arrived or `timeout` s passed."""
        return int(lib.sg_servo_wait_windows(self.c, seen, max(0, int(timeout * 1e6))))

    def stop(self) -> None:
        if self.running:
            lib.sg_servo_stop(self.c)
            self.running = False

    @staticmethod
    def now() -> float:
        return lib.sg_servo_monotonic_us() * 1e-6


def open_raw(path: str) -> int:
    """Opens a serial port (a USB CDC device or a pty) raw and non-blocking, as the servo reads it."""
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        tty.setraw(fd)
        attrs = termios.tcgetattr(fd)
        attrs[4] = attrs[5] = termios.B921600  # ignored by USB CDC and ptys, as pyserial's baudrate is
        termios.tcsetattr(fd, termios.TCSANOW, attrs)
    except termios.error:
        pass  # not a terminal (a socket pair in tests): raw bytes anyway
    return fd


class ServoLink:
    """The request/reply side of one serial link whose fd the servo owns: the API of SerialLink (send,
    request, latest, wait_for, counters, connected, reconnects), fed from the servo's frame ring.

    `pump` distributes the servo's frames to the links that registered with it; every waiting call pumps.
    When the link fails, `reconnect_period` s later and then at that period the same path is reopened and
    handed to the servo (a re-plugged cable), as SerialLink does on its own port: after the connect
    exchange of an open (link.connect_exchange), and a device of another protocol version or board kind is
    refused (the link stays down, the refusal in `reconnect_error`, raised by the next send)."""

    def __init__(self, pump: "ServoPump", link: int, port_name: str, timeout: float = 0.5,
                 reconnect_period: float = 0.1) -> None:
        self.pump, self.link, self.port_name = pump, link, port_name
        self.timeout, self.reconnect_period = timeout, reconnect_period
        self.reconnects = 0
        self.reconnect_error = None  # DeviceError: why the device on the reopened path was refused
        self.connect_dropped = 0  # streamed frames dropped by the connect exchange of a reopen (SerialLink's)
        self._seq = 0x8000  # the servo's own commands count from 1: requests from the other half
        self._replies: collections.deque[Message] = collections.deque(maxlen=256)
        self._latest: dict[str, tuple[float, Message]] = {}
        self._pending_latest: dict[str, tuple[float, object]] = {}
        self._listeners: list[Callable[[float, Message], None]] = []
        pump.links[link] = self

    # -- fed by the pump --------------------------------------------------------------------------------
    def _deliver(self, arrival: float, frame) -> None:
        name = Decoder.name_of(frame)
        if name in ("ack", "nack", "info", "pong", "config_value"):
            self._replies.append(Decoder.message(frame))
        elif self._listeners:
            msg = Decoder.message(frame)
            self._latest[name] = (arrival, msg)
            for fn in list(self._listeners):
                fn(arrival, msg)
        else:
            self._pending_latest[name] = (arrival, frame)  # decoded only when somebody asks

    def _latest_item(self, name: str) -> tuple[float, Message] | None:
        raw = self._pending_latest.pop(name, None)
        if raw is not None:
            self._latest[name] = (raw[0], Decoder.message(raw[1]))
        return self._latest.get(name)

    # -- the SerialLink API -----------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        s = self.pump.servo.snapshot()
        return bool(s.link_up[self.link] and s.link_open[self.link])

    @property
    def counters(self) -> dict[str, int]:
        d = self.pump.servo.snapshot().decoder[self.link]
        return {"frames": d.frames, "crc_errors": d.crc_errors, "cobs_errors": d.cobs_errors,
                "length_errors": d.length_errors, "oversize": d.oversize, "unknown_id": d.unknown_id}

    def add_listener(self, fn: Callable[[float, Message], None]) -> None:
        self._listeners.append(fn)

    def latest(self, name: str) -> Message | None:
        self.pump.pump()
        item = self._latest_item(name)
        return None if item is None else item[1]

    def wait_for(self, name: str, predicate: Callable[[Message], bool] = lambda m: True,
                 timeout: float | None = None) -> Message:
        start = self.pump.now()
        deadline = start + (self.timeout if timeout is None else timeout)
        while True:
            self.pump.pump()
            item = self._latest_item(name)
            if item is not None and item[0] >= start and predicate(item[1]):
                return item[1]
            if self.pump.now() > deadline:
                from slipgrip.devices.link import DeviceError
                raise DeviceError(f"{self.port_name}: no {name} matching the condition within {deadline - start:.2f} s")
            self.pump.wait(0.002)

    def send(self, name: str, **fields) -> int:
        self._seq = 0x8000 | ((self._seq + 1) & 0x7FFF)
        self.write_raw(encode(name, self._seq, **fields))
        return self._seq

    def write_raw(self, data: bytes) -> None:
        from slipgrip.devices.link import DeviceError, disconnected_error
        if not self.connected:
            raise disconnected_error(self.port_name, self.reconnect_period, self.reconnect_error)
        if not self.pump.servo.queue(self.link, data):
            raise DeviceError(f"{self.port_name}: the servo's queue towards the device is full")

    def request(self, name: str, expect: Iterable[str] = ("ack",), timeout: float | None = None, **fields) -> Message:
        from slipgrip.devices.link import DeviceError, take_reply
        from slipgrip.protocol import message_id
        expect = tuple(expect)
        self.pump.pump()
        self._replies.clear()
        seq, mid = self.send(name, **fields), message_id(name)
        limit = self.timeout if timeout is None else timeout
        deadline = self.pump.now() + limit
        while True:
            self.pump.pump()
            msg = take_reply(self._replies, self.port_name, name, seq, expect, acked_id=mid)
            if msg is not None:
                return msg
            if self.pump.now() > deadline:
                raise DeviceError(f"{self.port_name}: no answer to {name} within {limit:.2f} s")
            self.pump.wait(0.001)

    def close(self) -> None:
        self.pump.links.pop(self.link, None)


class ServoPump:
    """Distributes what the servo received to its ServoLinks, and reconnects failed links in real time.
    `wait(s)` lets the servo (real time: the wall clock; lockstep: the plant) move on by about s."""

    def __init__(self, servo: Servo, now: Callable[[], float], wait: Callable[[float], None]) -> None:
        self.servo = servo
        self.now = now
        self.wait = wait
        self.links: dict[int, ServoLink] = {}
        self._lock = threading.RLock()
        self._paths: dict[int, tuple[str, int | None]] = {}
        self._stop = threading.Event()
        self._reconnector: threading.Thread | None = None

    def pump(self) -> None:
        with self._lock:
            for link, arrival, frame in self.servo.frames():
                target = self.links.get(link)
                if target is not None:
                    target._deliver(arrival, frame)

    def watch(self, link: int, path: str, board_kind: int | None = None) -> None:
        """Reopens `path` for `link` whenever the servo reports the link failed (real time only), and hands
        it over once the device there answered HELLO with this host's protocol version (and `board_kind`)."""
        self._paths[link] = (path, board_kind)
        if self._reconnector is None:
            self._reconnector = threading.Thread(target=self._reconnect_loop, name="servo reconnect", daemon=True)
            self._reconnector.start()

    def _reconnect_loop(self) -> None:
        from slipgrip.devices.link import Decoder, DeviceError, connect_exchange
        period = min((lk.reconnect_period for lk in self.links.values()), default=0.1)
        while not self._stop.wait(period):
            snap = self.servo.snapshot()
            for link, (path, board_kind) in self._paths.items():
                if snap.link_up[link]:
                    continue
                try:
                    fd = open_raw(path)
                except OSError:
                    continue
                target = self.links.get(link)
                try:
                    conn = connect_exchange(fd, path, target.timeout if target else 0.5, Decoder(), board_kind)
                except (DeviceError, OSError) as e:
                    os.close(fd)
                    if isinstance(e, DeviceError) and target is not None:
                        target.reconnect_error = e
                    continue
                self.servo.set_fd(link, fd)
                if target is not None:
                    target.reconnect_error = None
                    target.reconnects += 1
                    # the backlog, and what came with the PONG (the servo reads the port from the next byte)
                    target.connect_dropped += conn.dropped + len(conn.after)
                time.sleep(period)  # the thread installs it at its next wake-up

    def close(self) -> None:
        self._stop.set()
        if self._reconnector is not None:
            self._reconnector.join()
