"""The UR driver over real RTDE and secondary-interface sockets, against the simulated controller (which runs the
follow program's URScript text as sent); the RTDE package codec as properties."""
import bisect
import dataclasses
import errno
import json
import math
import random
import re
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipgrip.control.trajectory import MinimumJerk
from slipgrip.devices import rtde_protocol as rp
from slipgrip.devices import ur_script
from slipgrip.devices.robot import SimulatedRobot, open_robot
from slipgrip.devices.rotation_vector import axis_rotation, rotation_matrix, rotation_vector
from slipgrip.devices.ur_rtde import (FIRST_CYCLE_FIELD, INPUT_FIELDS, MINJERK_PEAK_ACCELERATION, MINJERK_PEAK_SPEED,
                                      N_POSE_FIELDS, OUTPUT_FIELDS, RTDEClient, RTDEClientStats, RTDEError, URConfig,
                                      URRobot, URRobotError)
from slipgrip.sim.ur_controller import (CB3_VERSION, DEFAULT_TCP_POSE, E_SERIES_VERSION, STALL_FRAMES, ArmLimits,
                                       ControllerPorts, SimulatedURController, input_catalogue, output_catalogue)

POSE_NOISE = 2e-6  # the simulated controller's default noise on the reported pose, m and rad


# -- the package codec ------------------------------------------------------------------------------------
@given(packages=st.lists(st.tuples(st.integers(0, 255), st.binary(max_size=300)), max_size=12),
       cuts=st.lists(st.integers(0, 4000), max_size=8))
def test_framing_survives_any_split_of_the_stream(packages, cuts):
    stream = b"".join(rp.encode_package(k, p) for k, p in packages)
    reader, got, prev = rp.PackageReader(), [], 0
    for c in sorted(min(c, len(stream)) for c in cuts) + [len(stream)]:
        got += reader.feed(stream[prev:c])
        prev = c
    assert got == [(k, p) for k, p in packages] and reader.pending == 0


def _values(kind: str):
    ints = {t: st.integers(lo, hi) for t, (lo, hi) in rp.INTEGER_RANGES.items()}
    doubles = st.floats(allow_nan=False)
    return {"BOOL": st.booleans(), "DOUBLE": doubles, "VECTOR3D": st.lists(doubles, min_size=3, max_size=3),
            "VECTOR6D": st.lists(doubles, min_size=6, max_size=6),
            "VECTOR6INT32": st.lists(ints["INT32"], min_size=6, max_size=6),
            "VECTOR6UINT32": st.lists(ints["UINT32"], min_size=6, max_size=6), **ints}[kind]


@st.composite
def recipes_and_values(draw):
    types = draw(st.lists(st.sampled_from(sorted(rp.TYPE_FORMATS)), min_size=1, max_size=10))
    recipe = rp.Recipe(draw(st.integers(1, 255)), tuple(f"field_{i}" for i in range(len(types))), tuple(types))
    return recipe, {n: draw(_values(t)) for n, t in zip(recipe.names, recipe.types)}


@given(recipes_and_values())
def test_data_package_values_round_trip(rv):
    recipe, values = rv
    payload = recipe.pack(values)
    assert rp.data_recipe_id(payload) == recipe.id
    assert len(payload) == 1 + sum(struct.calcsize(">" + rp.TYPE_FORMATS[t]) for t in recipe.types)
    assert recipe.unpack(payload) == values
    # one byte short or long is a protocol error, not garbage values
    for bad in (payload[:-1], payload + b"\0"):
        with pytest.raises(rp.RTDEProtocolError, match="bytes"):
            recipe.unpack(bad)


@given(message=st.text(max_size=60), source=st.text(max_size=20), level=st.integers(0, 3))
def test_text_message_round_trips(message, source, level):
    assert rp.decode_text_message(rp.encode_text_message(message, source, level)) == \
        rp.TextPayload(message, source, level, trailing=0)


names = st.lists(st.text(st.sampled_from("abcdefghijklmnopqrstuvwxyz_0123456789"), min_size=1, max_size=30),
                 min_size=1, max_size=20)


@given(frequency=st.floats(1e-3, 500.0), names=names, rid=st.integers(0, 255))
def test_setup_packages_round_trip(frequency, names, rid):
    assert rp.decode_setup_outputs(rp.encode_setup_outputs(frequency, names)) == (frequency, tuple(names))
    assert rp.decode_setup_inputs(rp.encode_setup_inputs(names)) == tuple(names)
    types = ["DOUBLE"] * len(names)
    assert rp.decode_setup_reply(rp.encode_setup_reply(rid, types)) == (rid, tuple(types))
    version = (3, 15, 8, rid * 1000)
    assert rp.decode_urcontrol_version(rp.encode_urcontrol_version(version)) == version


def test_codec_refuses_bad_values_and_packages():
    r = rp.Recipe(3, ("i", "v", "b"), ("INT32", "VECTOR6D", "BOOL"))
    ok = {"i": 1, "v": [0.0] * 6, "b": True}
    for bad, what in (({**ok, "i": 1 << 31}, "INT32 must be in"), ({**ok, "v": [0.0] * 5}, "needs 6 numbers"),
                      ({**ok, "b": 2}, "BOOL"), ({"i": 1, "v": [0.0] * 6}, "missing .*b")):
        with pytest.raises(ValueError, match=what):
            r.pack(bad)
    with pytest.raises(rp.RTDEProtocolError, match="recipe 4"):
        r.unpack(bytes([4]) + r.pack(ok)[1:])
    with pytest.raises(rp.RTDEProtocolError, match="smaller than its 3-byte header"):
        rp.PackageReader().feed(b"\x00\x02U")
    with pytest.raises(ValueError, match="bad RTDE field name"):
        rp.encode_setup_inputs(["a,b"])
    with pytest.raises(ValueError, match="frequency"):
        rp.encode_setup_outputs(math.nan, ["timestamp"])
    with pytest.raises(rp.RTDEProtocolError, match="usable type.*x: NOT_FOUND"):
        rp.Recipe(1, ("x",), (rp.NOT_FOUND,))
    with pytest.raises(rp.RTDEProtocolError, match="truncated"):
        rp.decode_text_message(b"\x05ab")


@given(axis=st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda a: np.linalg.norm(a) > 1e-3),
       angle=st.one_of(st.floats(0, math.pi), st.floats(math.pi - 1e-3, math.pi)))
def test_rotation_vectors_round_trip_up_to_pi(axis, angle):
    r = axis_rotation(axis, angle)
    rv = rotation_vector(r)
    assert np.linalg.norm(rv) <= math.pi + 1e-9
    assert np.allclose(rotation_matrix(rv), r, atol=1e-9)


def test_follow_program_parameters_are_checked():
    with pytest.raises(ValueError, match="lookahead_time"):
        ur_script.FollowProgram(lookahead_time=0.5)
    with pytest.raises(ValueError, match="watchdog"):
        ur_script.FollowProgram(period=0.008, watchdog=0.01)
    with pytest.raises(ValueError, match="gain"):
        ur_script.FollowProgram(gain=50)
    with pytest.raises(ValueError, match="whole number of controller steps"):  # 100 Hz on a CB3
        ur_script.FollowProgram(period=0.01, steptime=ur_script.CB3_STEPTIME)
    assert ur_script.FollowProgram(period=0.008, steptime=ur_script.E_SERIES_STEPTIME).substeps == 4


# -- handshake against the simulated controller ----------------------------------------------------------------
@pytest.fixture
def controller():
    with SimulatedURController() as c:
        yield c


def _client(c: SimulatedURController) -> RTDEClient:
    client = RTDEClient("127.0.0.1", c.rtde_port, timeout=1.0)
    client.connect()
    return client


def test_handshake_recipes_and_data(controller):
    client = _client(controller)
    try:
        client.negotiate()
        assert client.protocol == 2
        assert client.controller_version() == controller.version and client.max_frequency == 125.0
        with pytest.raises(RTDEError, match="refused to start"):
            client.start()                           # no output recipe yet
        with pytest.raises(RTDEError, match="no_such_field: NOT_FOUND"):
            client.setup_outputs(["timestamp", "no_such_field"], 125.0)
        with pytest.raises(ValueError, match=r"\(0, 125\] Hz"):
            client.setup_outputs(["timestamp"], 500.0)  # a CB3 streams at most 125 Hz
        out = client.setup_outputs(OUTPUT_FIELDS, 125.0)
        assert out.types[:3] == ("DOUBLE", "VECTOR6D", "VECTOR6D") and out.id > 0
        inputs = client.setup_inputs(INPUT_FIELDS)
        assert inputs.types == ("DOUBLE",) * N_POSE_FIELDS + ("INT32", "INT32")
        client.start()
        s0 = client.wait_sample()
        s1 = client.wait_sample(after=s0.seq + 10)
        # 125 Hz on the controller's clock: timestamps are whole control periods apart, one per package
        # (more when the controller skipped packages it had no time for, as a real one may)
        cycles = (s1.values["timestamp"] - s0.values["timestamp"]) * 125.0
        assert cycles == pytest.approx(round(cycles), abs=1e-6) and round(cycles) >= s1.seq - s0.seq
        pose = s1.values["actual_TCP_pose"]
        assert np.allclose(pose[:3], DEFAULT_TCP_POSE[:3], atol=1e-4)
        # (a rotation of π has two rotation vectors: compare the rotations)
        assert np.allclose(rotation_matrix(pose[3:]), rotation_matrix(DEFAULT_TCP_POSE[3:]), atol=1e-4)
        assert s1.values["robot_mode"] == rp.ROBOT_MODE_RUNNING and s1.values["safety_mode"] == 1
        client.send(inputs, {**{n: 0.5 for n in INPUT_FIELDS[:N_POSE_FIELDS]}, INPUT_FIELDS[N_POSE_FIELDS]: 7,
                             FIRST_CYCLE_FIELD: 0})
        deadline = time.monotonic() + 1.0
        while controller.input_registers()[0][24] != 7 and time.monotonic() < deadline:
            time.sleep(0.005)
        ints, doubles = controller.input_registers()
        assert ints[24] == 7 and doubles[24:24 + N_POSE_FIELDS] == [0.5] * N_POSE_FIELDS
        # a second client cannot take registers the first one writes
        other = _client(controller)
        try:
            other.negotiate()
            with pytest.raises(RTDEError, match="input_int_register_24: IN_USE"):
                other.setup_inputs(["input_int_register_26", "input_int_register_24"])
            assert other.setup_inputs(["input_int_register_26"]).id > 0
        finally:
            other.close()
        client.pause()
    finally:
        client.close()


def _package(sock: socket.socket) -> tuple[int, bytes]:
    """One RTDE package off a raw socket: header uint16 size (header included), uint8 type; then the payload."""
    def exactly(n: int) -> bytes:
        data = b""
        while len(data) < n:
            chunk = sock.recv(n - len(data))
            assert chunk, "the controller closed the connection"
            data += chunk
        return data
    size, kind = struct.unpack(">HB", exactly(3))
    return kind, exactly(size - 3)


def test_a_recipe_ending_in_a_comma_is_accepted_as_real_controllers_do(controller):
    """ur_rtde's RTDEReceiveInterface writes every name followed by a comma ("timestamp,actual_TCP_pose,"),
    which real controllers accept. Hand-made bytes (RTDE guide: uint16 size, uint8 type; 'V' protocol
    request with uint16 version; 'O' setup outputs with double frequency and the names; 'I' setup inputs)."""
    with socket.create_connection(("127.0.0.1", controller.rtde_port), timeout=2.0) as sock:
        sock.sendall(b"\x00\x05V\x00\x02")
        assert _package(sock) == (ord("V"), b"\x01")
        outputs = b"\x40\x5f\x40\x00\x00\x00\x00\x00" + b"timestamp,actual_TCP_pose,"  # 125.0 Hz
        sock.sendall(struct.pack(">HB", 3 + len(outputs), ord("O")) + outputs)
        kind, reply = _package(sock)
        assert kind == ord("O") and reply[0] > 0 and reply[1:] == b"DOUBLE,VECTOR6D"
        inputs = b"input_int_register_26,"
        sock.sendall(struct.pack(">HB", 3 + len(inputs), ord("I")) + inputs)
        kind, reply = _package(sock)
        assert kind == ord("I") and reply[0] > 0 and reply[1:] == b"INT32"
        # an empty name inside the list is still no field
        inputs = b"input_int_register_27,,input_int_register_28"
        sock.sendall(struct.pack(">HB", 3 + len(inputs), ord("I")) + inputs)
        kind, reply = _package(sock)
        assert kind == ord("I") and reply[0] == 0 and reply[1:] == b"INT32,NOT_FOUND,INT32"


def test_protocol_version_refused_and_fieldbus_registers_in_use():
    with SimulatedURController(accepted_protocols=(1,)) as c:
        client = _client(c)
        with pytest.raises(RTDEError, match="refused RTDE protocol version 2"):
            client.negotiate()
        client.close()
    with SimulatedURController(fieldbus=True, version=(5, 11, 6, 1)) as c:
        client = _client(c)
        client.negotiate()
        client.controller_version()
        assert client.max_frequency == 500.0
        with pytest.raises(RTDEError, match="input_double_register_3: IN_USE.*fieldbus"):
            client.setup_inputs(["input_double_register_3"])
        assert client.setup_inputs(["input_double_register_24"]).id > 0
        client.close()


# -- the follow program, run by the controller from the text the driver sends --------------------------------
class _Host:
    """A bare RTDE client in the driver's place: it sends the follow program and answers samples with given
    setpoints, sampled (like URRobot) for the cycle that will read them and the three after."""

    def __init__(self, controller: SimulatedURController, program: ur_script.FollowProgram) -> None:
        self.c, self.program = controller, program
        self.client = _client(controller)
        self.client.negotiate()
        self.client.controller_version()
        self.client.setup_outputs(OUTPUT_FIELDS, 1.0 / program.period)
        self.inputs = self.client.setup_inputs(INPUT_FIELDS)
        self.client.start()
        self.sample = self.client.wait_sample()
        self.counter = 0
        self.last_send = math.nan

    def send_program(self) -> None:
        with socket.create_connection(("127.0.0.1", self.c.secondary_port)) as s:
            s.sendall(self.program.script().encode())

    def answer(self, pose_at) -> list[np.ndarray]:
        """Answers the next sample with pose_at(controller time) of the four program cycles after the one the
        sample reports (the program's: cycle c + 1 + n runs at the sample's timestamp + n periods)."""
        self.sample = self.client.wait_sample(after=self.sample.seq)
        period, ts = self.program.period, self.sample.values["timestamp"]
        first = int(self.sample.values[f"output_int_register_{ur_script.CYCLE_REGISTER}"]) + 1
        poses = [np.asarray(pose_at(ts + n * period), float) for n in range(ur_script.SETPOINTS)]
        self.counter += 1
        values = {n: float(v) for n, v in zip(INPUT_FIELDS[:N_POSE_FIELDS], np.concatenate(poses))}
        self.client.send(self.inputs, {**values, INPUT_FIELDS[N_POSE_FIELDS]: self.counter,
                                       FIRST_CYCLE_FIELD: first})
        self.last_send = time.monotonic()
        return poses

    def status(self) -> int:
        return self.c.output_register(ur_script.STATUS_REGISTER)

    def wait_status_leaves(self, statuses: tuple[int, ...], timeout: float = 1.0) -> int:
        deadline = time.monotonic() + timeout
        while self.status() in statuses and time.monotonic() < deadline:
            time.sleep(0.002)
        return self.status()

    def wait_program_end(self, timeout: float = 2.0) -> None:
        deadline = time.monotonic() + timeout
        while self.c.program_running and time.monotonic() < deadline:
            time.sleep(0.005)


def _arrival(c: SimulatedURController, counter: int):
    """The input package that carried watchdog counter `counter`."""
    return next(a for a in c.input_log if a.values[INPUT_FIELDS[N_POSE_FIELDS]] == counter)


def _status_write(c: SimulatedURController, status: int):
    """The program's first write of `status` to the status register."""
    return next(w for w in c.output_log if w.index == ur_script.STATUS_REGISTER and w.value == status)


def test_watchdog_stops_the_arm_when_the_host_goes_silent(controller):
    program = ur_script.FollowProgram()
    period, watchdog = program.period, program.watchdog
    host = _Host(controller, program)
    p0 = np.array(DEFAULT_TCP_POSE)
    speed = 0.05  # m/s along base x: the arm is moving when the host falls silent
    try:
        host.send_program()
        while host.status() != ur_script.STATUS_FOLLOWING:
            host.answer(lambda t: p0)
        t0 = host.sample.values["timestamp"]
        moving = lambda t: p0 + np.array([speed * max(0.0, t - t0), 0, 0, 0, 0, 0])  # noqa: E731
        answers = [host.answer(moving) for _ in range(75)]  # 0.6 s at 125 Hz
        last_counter = host.counter
        assert host.status() == ur_script.STATUS_FOLLOWING
        status = host.wait_status_leaves((ur_script.STATUS_FOLLOWING,))
        host.wait_program_end()  # stopl
    finally:
        host.client.close()
    assert status == ur_script.STATUS_WATCHDOG and controller.runtime_state == rp.RUNTIME_STOPPED
    assert controller.program_messages[-1][1] == "slipgrip_follow stopped, status 3"
    # The program reads the counter once per cycle, from the first cycle due after the package arrived, and
    # stops in the first cycle in which it has been unchanged for more than the watchdog time W: 1 + ⌊W/T⌋ + 1
    # cycles after the arrival (W/T = 12.5 here), i.e. in (W + T, W + 2T]. Counted in the program thread's
    # cycles: those the simulator itself ran late are not program time (its stalls must not look like a
    # silent host).
    arrival, trip = _arrival(controller, last_counter), _status_write(controller, ur_script.STATUS_WATCHDOG)
    cycles = trip.program_frames - arrival.program_frames
    print(f"\nwatchdog: stopped {cycles} program cycles ({cycles * period * 1e3:.0f} ms) after the last setpoint "
          f"arrived, {(controller.host_time(trip.timestamp) - host.last_send) * 1e3:.1f} ms after it was sent "
          f"(limit {watchdog * 1e3:.0f} ms); {controller.suspended_frames} frames the simulator ran late")
    assert watchdog + period < cycles * period <= watchdog + 2 * period + 1e-9
    # and in real time never before the watchdog time after the host's last setpoint: the cycle that read it
    # was due after it arrived (13 cycles = 104 ms before the stop, the send a few µs before the arrival)
    assert controller.host_time(trip.timestamp) - host.last_send > watchdog
    # while followed the arm moved at the setpoints' speed: servoj follows constant-velocity setpoints
    # speed·τ behind at their speed, so over [t0 + 0.3 s, the last answer] the arm's mean speed is the
    # setpoints' but for its position error at the two ends: at most one cycle's step each (an answer that
    # landed at a cycle's start is read a cycle late), 2·speed·T/Δt, and what is left of the start transient
    # (the lag speed·τ built up from rest, damped as e^(−ζω·t)/√(1 − ζ²), ζω = gain·τ/2: 2.8 % at 0.3 s)
    followed = [a for a in controller.arm_samples(since=controller.host_time(t0 + 0.3))
                if a.timestamp <= arrival.timestamp]
    span = followed[-1].timestamp - followed[0].timestamp
    mean_speed = (followed[-1].position[0] - followed[0].position[0]) / span
    print(f"mean speed while followed {mean_speed * 1e3:.3f} mm/s over {span:.2f} s (setpoints {speed * 1e3:g} mm/s)")
    tau, gain = program.lookahead_time, program.gain
    zeta = tau * math.sqrt(gain) / 2
    bound = speed * (2 * period + tau * math.exp(-0.3 * gain * tau / 2) / math.sqrt(1 - zeta**2)) / span
    assert mean_speed == pytest.approx(speed, abs=bound), _stalls(controller)
    # the program held the last target (the last pose of the last answer) and stopped there: at rest, the
    # arm that lagged speed·τ behind the moving target having swung past the held one by less than that lag
    # (servoj's damped response, ζ = 0.56: 21 % of it) plus the braking overshoot from `speed` at the arm's
    # acceleration limit, nothing off the x axis
    held = answers[-1][-1]
    end = controller.tcp_pose()
    assert np.linalg.norm(controller.tcp_speed()) == 0.0
    assert abs(end[0] - held[0]) <= speed * tau + speed**2 / (2 * ArmLimits().acceleration)
    assert end[1:3] == pytest.approx(p0[1:3], abs=1e-9)


@pytest.mark.parametrize("kind", ["position", "rotation"])
def test_a_setpoint_jump_stops_the_arm_where_it_is(controller, kind):
    program = ur_script.FollowProgram()
    host = _Host(controller, program)
    p0 = np.array(DEFAULT_TCP_POSE)
    if kind == "position":
        far = p0 + np.array([program.max_step_m + 0.001, 0, 0, 0, 0, 0])
    else:
        turned = axis_rotation((0, 0, 1), program.max_step_rad + 0.01) @ rotation_matrix(p0[3:])
        far = np.concatenate([p0[:3], rotation_vector(turned)])
    try:
        host.send_program()
        for _ in range(10):
            host.answer(lambda t: p0)
        assert host.status() == ur_script.STATUS_FOLLOWING
        jump = host.counter + 1
        for _ in range(3):
            host.answer(lambda t: far)
        status = host.wait_status_leaves((ur_script.STATUS_FOLLOWING,))
        time.sleep(0.05)
    finally:
        host.client.close()
    # stopped in the cycle that read the jump, before servoing towards it: the arm never left p0
    assert status == ur_script.STATUS_JUMP
    assert _status_write(controller, status).program_frames == _arrival(controller, jump).program_frames + 1
    for a in controller.arm_samples():
        assert a.position == pytest.approx(p0[:3], abs=1e-12)
        assert a.rotation == pytest.approx(rotation_matrix(p0[3:]), abs=1e-12)


@pytest.mark.parametrize("kind, step", [("position", 0.015), ("rotation", 0.1)])
def test_a_setpoint_too_far_from_the_arm_stops_it(controller, kind, step):
    program = ur_script.FollowProgram()
    limit = program.max_deviation_m if kind == "position" else program.max_deviation_rad
    assert step < min(limit, program.max_step_m if kind == "position" else program.max_step_rad)
    host = _Host(controller, program)
    p0 = np.array(DEFAULT_TCP_POSE)
    r0 = rotation_matrix(p0[3:])

    def away(k: int) -> np.ndarray:  # k steps along base x, or k steps turned about base z
        if kind == "position":
            return p0 + np.array([k * step, 0, 0, 0, 0, 0])
        return np.concatenate([p0[:3], rotation_vector(axis_rotation((0, 0, 1), k * step) @ r0)])

    try:
        host.send_program()
        while host.status() != ur_script.STATUS_FOLLOWING:
            host.answer(lambda t: away(0))
        for k in range(1, 5):  # each step below the jump limit, the arm falls behind: 2 or 3 steps are too far
            for _ in range(3):  # three answers each: a cycle that misses one answer still reads every step
                host.answer(lambda t, k=k: away(k))
        status = host.wait_status_leaves((ur_script.STATUS_FOLLOWING,))
        host.wait_program_end()
    finally:
        host.client.close()
    assert status == ur_script.STATUS_DEVIATION
    trip = _status_write(controller, status)
    read = [a for a in controller.input_log if a.program_frames < trip.program_frames][-1]
    arm = next(a for a in controller.arm_samples() if a.timestamp == trip.timestamp)
    target = np.array([read.values[n] for n in INPUT_FIELDS[:6]])
    # the setpoint read in the stopping cycle was further from the arm than the limit; the earlier ones were
    # followed (the arm had moved towards them)
    if kind == "position":
        assert np.linalg.norm(target[:3] - arm.position) > limit
        assert arm.position[0] - p0[0] > 0
    else:
        assert np.linalg.norm(rotation_vector(rotation_matrix(target[3:]) @ arm.rotation.T)) > limit
        assert rotation_vector(arm.rotation @ r0.T)[2] > 0
    # then stopl(stop_acceleration): the speed falls by exactly that per second (aRot = a when turning), to rest
    after = [a for a in controller.arm_samples() if a.timestamp >= trip.timestamp]
    speed = [np.linalg.norm(a.velocity if kind == "position" else a.angular_velocity) for a in after]
    assert speed[0] > 0 and speed[-1] == 0.0
    step = program.stop_acceleration * program.period
    assert speed[1:] == pytest.approx([max(0.0, s - step) for s in speed[:-1]], abs=1e-12)


def test_no_setpoint_after_the_start_ends_the_program(controller):
    program = ur_script.FollowProgram(start_timeout=0.203)  # 25.4 cycles: no rounding question at the limit
    host = _Host(controller, program)  # the host is connected but never writes a setpoint
    try:
        host.send_program()
        status = host.wait_status_leaves((0, ur_script.STATUS_WAITING))
        time.sleep(0.05)
    finally:
        host.client.close()
    assert status == ur_script.STATUS_NO_SETPOINT and controller.runtime_state == rp.RUNTIME_STOPPED
    # it waits one cycle (sleep(period)) at a time and gives up once the wait exceeds start_timeout
    cycles = (_status_write(controller, status).program_frames
              - _status_write(controller, ur_script.STATUS_WAITING).program_frames)
    assert program.start_timeout < cycles * program.period <= program.start_timeout + program.period
    assert not controller.servo_calls


def test_a_program_made_for_the_other_generation_stops_before_moving(controller):
    """A follow program made for e-Series steps (2 ms) on a CB3 (8 ms) would servo four times too slowly per
    cycle: it stops at the start, with its own status, and never calls servoj."""
    program = ur_script.FollowProgram(steptime=ur_script.E_SERIES_STEPTIME)
    host = _Host(controller, program)
    try:
        host.send_program()
        p0 = np.array(DEFAULT_TCP_POSE)
        deadline = time.monotonic() + 1.0
        while host.status() in (ur_script.STATUS_NOT_STARTED, ur_script.STATUS_WAITING) and time.monotonic() < deadline:
            host.answer(lambda t: p0)
        host.wait_program_end()
    finally:
        host.client.close()
    assert host.status() == ur_script.STATUS_STEPTIME
    assert controller.program_messages[-1][1] == f"slipgrip_follow stopped, status {ur_script.STATUS_STEPTIME}"
    assert not controller.servo_calls


# -- the arm through URRobot ---------------------------------------------------------------------------------
#: the driver places the controller's cycles on its clock by the fastest sample delivery it saw: it reads cycle
#: times that much late. The simulated controller sends a package after its cycle's work (interpreter, arm,
#: packing: 0.3–0.6 ms measured on a 2-core machine), loopback and the receive thread's wake-up add tens of
#: µs; 2 ms covers that on a machine 3× slower
LINK_LATENCY = 2e-3
SPEED_NOISE = 2e-4  # the simulated controller's default noise on the reported speed, m/s and rad/s


@pytest.fixture
def robot(controller):
    r = open_robot(controller.url)
    yield r
    # shown with a failure: what the controller did and how late this shared machine ran the threads
    print(f"controller events {controller.events}; host {r.stats}; control thread up to "
          f"{controller.max_lateness * 1e3:.1f} ms late, {controller.suspended_frames} of {controller.cycles} "
          f"frames without the program")
    r.close()


#: s after a move's plan ends until the arm has settled within 5e-5 m: servoj lags lookahead_time (0.05 s)
#: and its residual (up to 5 % of a short move) decays by e^(−ζω·t), ζω = gain·τ/2 = 12.5/s
SETTLE = 0.35


def _stalls(c: SimulatedURController) -> str:
    """Said with a tracking failure: how far the simulator itself fell behind real time."""
    return (f"the simulator ran {c.suspended_frames} of {c.cycles} frames without the program (stalls longer "
            f"than {STALL_FRAMES} frames), its control thread up to {c.max_lateness * 1e3:.0f} ms late")


def _record(robot: URRobot) -> list:
    rows: list = []
    robot.on_state = lambda sample, state: rows.append((sample, state))
    return rows


def test_driver_clock_reads_the_controller_cycles_at_most_the_link_latency_late(controller, robot):
    time.sleep(0.3)
    late = robot.clock_offset - controller.host_time(0.0)
    print(f"\ndriver's controller clock {late * 1e6:.0f} µs late")
    assert 0.0 <= late <= LINK_LATENCY


@dataclasses.dataclass(frozen=True)
class _Lag:
    delay: float               # s the arm follows the servoj targets behind (lead_time compensates that much)
    acceleration_gain: float   # |1/gain − τ²/2| (s²): the error per unit acceleration of the delayed plan


def _servoj_lag(cfg: URConfig) -> _Lag:
    """servoj's lag in the simulator's model for the driver's configuration: the arm follows the servoj
    targets lookahead_time behind, the driver's targets are its plan lead_time ahead."""
    tau = cfg.lookahead_time
    return _Lag(tau - cfg.lead, abs(1 / cfg.servo_gain - tau**2 / 2))


def _extrapolated_cycles(c: SimulatedURController, since: float, until: float) -> int:
    """The most cycles past the newest answer's last setpoint in which the program took a target between
    `since` and `until` (time.monotonic), from the controller's logs: each servoj's cycle is the cycle number
    the program wrote in its frame (or the last before it), the answer it read the newest input package
    applied before that frame, and the target is that answer's pose cycle − N (N its first cycle; a prompt
    host's answer is read as pose 1), past pose SETPOINTS − 1 extrapolated. 0: no cycle extrapolated;
    more than the program's `extrapolated`: it held a target (the host was later than HOST_LATENESS)."""
    writes = [w for w in list(c.output_log) if w.index == ur_script.CYCLE_REGISTER]
    inputs = list(c.input_log)
    write_frames, input_frames = [w.program_frames for w in writes], [a.program_frames for a in inputs]
    past = 0
    for s in list(c.servo_calls):
        if not since <= c.host_time(s.timestamp) <= until:
            continue
        w = bisect.bisect_right(write_frames, s.program_frames) - 1
        a = bisect.bisect_left(input_frames, s.program_frames) - 1
        assert w >= 0 and a >= 0, "the controller's logs do not reach back to this servoj"
        n = writes[w].value - int(inputs[a].values[FIRST_CYCLE_FIELD])
        past = max(past, n - (ur_script.SETPOINTS - 1))
    return past


def _suspension(c: SimulatedURController, since: float, until: float) -> float:
    """The longest the program was suspended between `since` and `until` (time.monotonic): the simulator's
    control thread woke more than STALL_FRAMES frames late (s, the gap between servoj calls beyond their t)."""
    calls = [s for s in list(c.servo_calls) if since <= c.host_time(s.timestamp) <= until]
    return max([b.timestamp - a.timestamp - a.t for a, b in zip(calls, calls[1:])] + [0.0])


def _check_program_timing(c: SimulatedURController, robot: URRobot, since: float, until: float) -> int:
    """The two conditions the tracking bounds are derived under, asserted: the program never held a target
    (the driver answered within HOST_LATENESS, which its extrapolation covers), and the simulator (the test's
    infrastructure, not the code under test) never suspended the program. Its control thread does that only
    when it wakes more than STALL_FRAMES frames (24 ms on a CB3) late, three times the wake-up bound
    HOST_LATENESS derives for a Python thread on a 2-core machine with one core busy (measured with
    `stress-ng --cpu 1`: up to 7 ms): no allowance is made for it, a suspension fails the test as a simulator
    stall. (On a CB3 the host may be 2 cycles late before the program extrapolates and 2 + 3 before it holds:
    16 and 40 ms.) Returns the most cycles the program extrapolated."""
    gap = _suspension(c, since, until)
    assert gap <= 1e-9, (f"simulator stall: the simulated controller suspended the program for {gap * 1e3:.0f} "
                         f"ms (its control thread more than {STALL_FRAMES} frames late); " + _stalls(c))
    past = _extrapolated_cycles(c, since, until)
    horizon = robot.program.extrapolated
    assert past <= horizon, (f"the program held a target: it took one {past} cycles past its newest answer's "
                             f"last setpoint, its extrapolation covers {horizon} "
                             f"({horizon * robot.config.period * 1e3:g} ms ≥ HOST_LATENESS "
                             f"{ur_script.HOST_LATENESS * 1e3:g} ms); host {robot.stats}")
    return past


def _servoj_l1_gain(cfg: URConfig) -> tuple[float, float]:
    """servoj's model x'' + gain·τ·x' + gain·x = gain·q as a filter of a target error e(t): the largest position
    error it makes per unit of max|e| (the L1 norm of its impulse response h, (1 + r)/(1 − r) with
    r = exp(−πζ/√(1 − ζ²)) the overshoot, ζ = τ·√gain/2: 1.27 at the defaults), and the largest speed error
    per unit of ∫|e| dt (max|h'| ≤ gain/√(1 − ζ²): 1.21·gain)."""
    zeta = cfg.lookahead_time * math.sqrt(cfg.servo_gain) / 2
    r = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    return (1 + r) / (1 - r), cfg.servo_gain / math.sqrt(1 - zeta**2)


def _extrapolation_error(program: ur_script.FollowProgram, a_peak: float) -> tuple[float, float]:
    """Bounds of what the program's extrapolation can put into its targets when the host's answers are late
    within HOST_LATENESS: k cycles of period T along the last step from the last setpoint are off the plan by
    |f(t + kT) − f(t) − k·(f(t) − f(t − T))| ≤ ½·a·(kT)² + k·½·a·T² = ½·a·T²·k(k + 1), k ≤ E = `extrapolated`
    (the largest target error, m), and the error summed over those cycles times T,
    Σ ½·a·T²·k(k + 1)·T = a·T³·E(E + 1)(E + 2)/6 (m·s, the ∫|e| dt that drives a speed error)."""
    e, t = program.extrapolated, program.period
    return a_peak * t**2 * e * (e + 1) / 2, a_peak * t**3 * e * (e + 1) * (e + 2) / 6


def _max_servo_deviation(c: SimulatedURController, since: float) -> float:
    """The largest distance between a servoj target of the program and the arm's true position in the frame
    that gave it (m), from the controller's logs after `since` (time.monotonic)."""
    arm = {a.timestamp: a for a in c.arm_samples(since=since)}
    return max(np.linalg.norm(np.asarray(s.q[:3]) - arm[s.timestamp].position)
               for s in list(c.servo_calls) if s.timestamp in arm)


def _max_servo_turn(c: SimulatedURController, since: float) -> float:
    """As `_max_servo_deviation` for the orientation: the largest rotation angle between target and arm, rad."""
    arm = {a.timestamp: a for a in c.arm_samples(since=since)}
    return max(np.linalg.norm(rotation_vector(rotation_matrix(s.q[3:]) @ arm[s.timestamp].rotation.T))
               for s in list(c.servo_calls) if s.timestamp in arm)


def _track_move_down(controller: SimulatedURController, robot: URRobot, d: float, T: float):
    """Moves the wrist d down in T and checks the arm's true z and speed against the minimum-jerk plan;
    returns the arm's samples, the driver's (sample, state) rows, the plan and the position tolerance."""
    cfg = robot.config
    rows = _record(robot)
    time.sleep(0.1)
    p0 = controller.tcp_pose()
    robot.move((0.0, 0.0, -d), T)
    start = robot.busy_until() - T
    time.sleep(T + 0.25)
    arm = controller.arm_samples(since=start - 0.05)
    t = np.array([controller.host_time(a.timestamp) for a in arm])
    z = np.array([a.position[2] for a in arm]) - p0[2]
    vz = np.array([a.velocity[2] for a in arm])
    prof = MinimumJerk(-d, T)
    tau, gain = cfg.lookahead_time, cfg.servo_gain
    lag = _servoj_lag(cfg)
    plan = np.array([prof(x - start - lag.delay) for x in t])
    v_peak, a_peak, j_peak = MINJERK_PEAK_SPEED * d / T, MINJERK_PEAK_ACCELERATION * d / T**2, 60 * d / T**3
    snap_peak = 360 * d / T**4
    # The arm's true z against the plan delayed by servoj's lag: servoj (the simulator's model of it) drives
    # the arm with gain·(target − z − τ·ż), so z follows the plan τ late (lead_time 0) off by the forced
    # response e ≈ z̈·(1/gain − τ²/2) − τ³/6·z⃛ (0.14 + 0.05 mm here); the driver reads cycle times up to
    # LINK_LATENCY late, so its setpoints are up to v·LINK_LATENCY ahead (0.094 mm).
    # A host up to HOST_LATENESS late makes the program extrapolate up to E cycles (`_extrapolation_error`):
    # targets off by ≤ ½·a·T²·E(E + 1) (0.069 mm), which servoj passes on at most its L1 gain (1.27) times
    # (0.088 mm). Asserted first: it never held a target, the simulator never suspended it.
    past = _check_program_timing(controller, robot, start, start + T)
    l1_gain, speed_gain = _servoj_l1_gain(cfg)
    e_max, e_integral = _extrapolation_error(robot.program, a_peak)
    tol = a_peak * lag.acceleration_gain + j_peak * tau**3 / 6 + v_peak * LINK_LATENCY + l1_gain * e_max
    err = np.abs(z - plan[:, 0])
    print(f"\n{d * 1e3:g} mm in {T:g} s: max |z - z_plan(t - {lag.delay * 1e3:g} ms)| {err.max() * 1e3:.3f} mm "
          f"(tolerance {tol * 1e3:.3f} mm; up to {past} cycles "
          f"extrapolated); peak speed {-vz.min() * 1e3:.2f} mm/s (plan {v_peak * 1e3:.2f}); {len(arm)} cycles")
    assert err.max() <= tol, _stalls(controller)
    # the speed is the delayed plan's but for the derivative of that error: ≤ max|jerk|·|1/gain − τ²/2|
    # + max|snap|·τ³/6 (1.8 + 0.4 mm/s), and the extrapolation's: ≤ max|h'|·∫|e| dt (0.56 mm/s)
    v_tol = j_peak * lag.acceleration_gain + snap_peak * tau**3 / 6 + speed_gain * e_integral
    assert -vz.min() == pytest.approx(v_peak, abs=v_tol), _stalls(controller)
    # straight down: x, y and the orientation stayed at the reference the driver took from the first sample
    # at connect, a reported pose (within 6σ of the noise on it)
    assert np.array([a.position[:2] for a in arm]) == pytest.approx(np.tile(p0[:2], (len(arm), 1)),
                                                                   abs=6 * POSE_NOISE)
    assert arm[-1].rotation == pytest.approx(rotation_matrix(p0[3:]), abs=6 * POSE_NOISE)
    # the arm went d down: the residual when the delayed plan ends, at most tol, decays by e^(−ζω·t) while it
    # rests (ζω = gain·τ/2)
    settle = math.exp(-(0.25 - lag.delay) * gain * tau / 2)
    assert controller.tcp_pose()[2] - p0[2] == pytest.approx(-d, abs=tol * settle)
    # the paper's limit: the follow program's target never more than max_deviation_m from the arm's pose
    deviation = _max_servo_deviation(controller, start - 0.05)
    print(f"max |servoj target - arm| {deviation * 1e3:.2f} mm (≈ v_peak·τ = {v_peak * tau * 1e3:.2f} mm; "
          f"limit {cfg.max_deviation_m * 1e3:g} mm)")
    assert deviation <= v_peak * (tau + LINK_LATENCY) + tol < cfg.max_deviation_m
    return arm, rows, (prof, start), tol


def test_move_down_20mm_in_0_8s_tracks_the_minimum_jerk_profile(controller, robot):
    d, T = 0.020, 0.8
    cfg = robot.config
    z_set0 = robot.setpoint().position[2]
    arm, rows, (prof, start), tol = _track_move_down(controller, robot, d, T)
    assert robot.setpoint().position[2] - z_set0 == pytest.approx(-d, abs=1e-12)
    # the driver reports what the arm did: at every sample its state is the arm's in that cycle, within the
    # reported noise (6σ; W z is base z)
    truth = {round(a.timestamp / cfg.period): a for a in arm}
    pairs = [(truth[round(s.values["timestamp"] / cfg.period)], w) for s, w in rows
             if round(s.values["timestamp"] / cfg.period) in truth]
    assert len(pairs) > 0.5 * len(arm)
    for a, w in pairs:
        assert w.position[2] == pytest.approx(a.position[2], abs=6 * POSE_NOISE)
        assert w.velocity[2] == pytest.approx(a.velocity[2], abs=6 * SPEED_NOISE)
    # acceleration is the low-passed (τ_f) difference of the reported speed: against the plan delayed by τ_f,
    # off by the differenced noise through the filter, σ = √2·σ_v/T·√(α/(2−α)) with α = T/(τ_f + T)
    # (0.014 m/s²), the half cycle the speed leads the plan (j·T/2, 0.009 m/s²), the filter's departure
    # from a pure delay (τ_f²·snap/2, 0.004 m/s²) and servoj's (snap·|1/gain − τ²/2|, 0.013 m/s², the plan
    # also delayed by servoj's lag); the median, so σ covers its noise
    tau_f = cfg.acceleration_filter
    lag = _servoj_lag(cfg)
    alpha = cfg.period / (tau_f + cfg.period)
    sigma_a = math.sqrt(2) * SPEED_NOISE / cfg.period * math.sqrt(alpha / (2 - alpha))
    snap = 360 * d / T**4
    a_tol = 60 * d / T**3 * cfg.period / 2 + tau_f**2 * snap / 2 + snap * lag.acceleration_gain + sigma_a
    ta = np.array([controller.host_time(a.timestamp) for a, _ in pairs])
    sel = (ta > start - 0.05) & (ta < start + T + 0.2)
    lagged = np.array([prof(x - start - tau_f - lag.delay)[2] for x in ta])
    a_err = np.median(np.abs(np.array([w.acceleration[2] for _, w in pairs]) - lagged)[sel])
    print(f"acceleration: median |a - a_plan| {a_err:.4f} m/s² (tolerance {a_tol:.4f})")
    assert a_err <= a_tol


def test_late_samples_are_answered_for_the_cycle_that_reads_them(controller, robot):
    """Every 4th sample reaches the host 1.5 cycles late (mid-cycle) and the next one is skipped: the driver
    samples its answer for the cycle that will read it (the next but one) and the program covers the cycles
    without a new answer with the later setpoints of the last one, so the arm tracks the plan as with prompt
    samples. (An answer that lands just at a cycle's start may miss it or not: no host can tell, since it
    knows the cycle times only as late as the controller sends its packages.)"""
    controller.delay_outputs = (4, 1.5 * robot.config.period)
    _track_move_down(controller, robot, 0.020, 0.8)
    assert robot.fault is None


def test_rotation_10deg_about_the_grasp_axis(controller, robot):
    theta, T = math.radians(10), 0.5
    cfg = robot.config
    rows = _record(robot)
    time.sleep(0.1)
    s0 = robot.state()
    p0 = controller.tcp_pose()
    r0 = rotation_matrix(p0[3:])
    grasp = r0[:, 1]  # TCP +y in the base frame
    robot.rotate(theta, T)
    start = robot.busy_until() - T
    time.sleep(T + 0.25)
    arm = controller.arm_samples(since=start - 0.05)
    t = np.array([controller.host_time(a.timestamp) for a in arm])
    ang = np.array([rotation_vector(a.rotation @ r0.T) @ grasp for a in arm])
    rate = np.array([a.angular_velocity @ grasp for a in arm])
    tau, gain = cfg.lookahead_time, cfg.servo_gain
    lag = _servoj_lag(cfg)
    plan = np.array([MinimumJerk(theta, T)(x - start - lag.delay)[0] for x in t])
    w_peak, alpha_peak, j_peak = (MINJERK_PEAK_SPEED * theta / T, MINJERK_PEAK_ACCELERATION * theta / T**2,
                                  60 * theta / T**3)
    snap_peak = 360 * theta / T**4
    # as for the linear move: the plan delayed by servoj's lag, off by ≤ max|α|·|1/gain − τ²/2| + max|jerk|·τ³/6,
    # setpoints ahead by ≤ ω·LINK_LATENCY
    # and the extrapolation of a host up to HOST_LATENESS late, through servoj (`_track_move_down`)
    _check_program_timing(controller, robot, start, start + T)
    l1_gain, speed_gain = _servoj_l1_gain(cfg)
    e_max, e_integral = _extrapolation_error(robot.program, alpha_peak)
    tol = alpha_peak * lag.acceleration_gain + j_peak * tau**3 / 6 + w_peak * LINK_LATENCY + l1_gain * e_max
    err = np.abs(ang - plan)
    print(f"\n10° in 0.5 s: max |φ - φ_plan(t - {lag.delay * 1e3:g} ms)| {math.degrees(err.max()):.3f}° (tolerance "
          f"{math.degrees(tol):.3f}°), peak rate {rate.max():.4f} rad/s (plan {w_peak:.4f})")
    assert err.max() <= tol, _stalls(controller)
    w_tol = j_peak * lag.acceleration_gain + snap_peak * tau**3 / 6 + speed_gain * e_integral
    assert rate.max() == pytest.approx(w_peak, abs=w_tol), _stalls(controller)
    turn = _max_servo_turn(controller, start - 0.05)
    print(f"max servoj target - arm {math.degrees(turn):.2f}° (limit {math.degrees(cfg.max_deviation_rad):g}°)")
    assert turn <= w_peak * (tau + LINK_LATENCY) + tol < cfg.max_deviation_rad
    # it turned about the TCP, the grasp centre, and about the grasp axis only (both at the reference the
    # driver took from a reported pose at connect: 6σ of its noise)
    assert np.array([a.position for a in arm]) == pytest.approx(np.tile(p0[:3], (len(arm), 1)), abs=6 * POSE_NOISE)
    r1 = rotation_matrix(controller.tcp_pose()[3:])
    assert r1[:, 1] == pytest.approx(grasp, abs=6 * POSE_NOISE)
    end_tol = tol * math.exp(-(0.25 - lag.delay) * gain * tau / 2)  # the residual decays while the arm rests
    assert math.acos(np.clip(r1[:, 2] @ r0[:, 2], -1, 1)) == pytest.approx(theta, abs=end_tol)
    # the driver's wrist angle and gravity direction follow the arm (pose noise 2e-6 rad, 6σ)
    g = robot.state().gravity_in_gripper()
    assert math.atan2(-g[1], g[0]) == pytest.approx(s0.angle + theta, abs=end_tol + 12 * POSE_NOISE)
    truth = {round(a.timestamp / cfg.period): a for a in arm}
    for s, w in rows:
        a = truth.get(round(s.values["timestamp"] / cfg.period))
        if a is not None:
            assert w.angle - s0.angle == pytest.approx(rotation_vector(a.rotation @ r0.T) @ grasp,
                                                        abs=12 * POSE_NOISE)


def test_moves_are_in_the_wrist_frame_whatever_the_arm_yaw():
    # grasp axis along base (cos 30°, sin 30°, 0), fingers down
    yaw = math.radians(30)
    r = axis_rotation((0, 0, 1), yaw) @ rotation_matrix(DEFAULT_TCP_POSE[3:])
    pose = tuple(DEFAULT_TCP_POSE[:3]) + tuple(rotation_vector(r))
    with SimulatedURController(tcp_pose=pose) as c, URRobot.connect(c.url) as robot:
        p0 = c.tcp_pose()[:3]
        robot.move((0.0, 0.01, 0.0), 0.3, wait=True)  # lateral, in the pad plane
        time.sleep(SETTLE)
        assert c.tcp_pose()[:3] - p0 == pytest.approx([-0.01 * math.sin(yaw), 0.01 * math.cos(yaw), 0.0], abs=5e-5)
        assert robot.state().angle == pytest.approx(0.0, abs=1e-4)


def test_lost_setpoints_stop_the_arm_and_the_driver_says_why(controller, robot):
    robot.move((0.0, 0.0, 0.01), 1.0)
    time.sleep(0.2)
    controller.drop_inputs = True  # setpoints vanish on the way to the controller
    time.sleep(0.3)
    with pytest.raises(URRobotError, match="no new setpoint from the host within the watchdog time"):
        robot.state()
    with pytest.raises(URRobotError, match="watchdog"):
        robot.move((0.0, 0.0, 0.001), 1.0)
    assert np.linalg.norm(controller.tcp_speed()) == 0.0


def test_bad_moves_are_refused_before_anything_is_sent(controller, robot):
    time.sleep(0.05)
    before_regs = controller.input_registers()[1][24:30]
    before_pose = controller.tcp_pose()
    busy = robot.busy_until()
    bad = [(lambda: robot.move((0.0, math.nan, 0.0), 1.0), "finite"),
           (lambda: robot.move((0.0, 0.0), 1.0), "3 finite numbers"),
           (lambda: robot.move((0.0, 0.0, -0.02), 0.0), "duration"),
           (lambda: robot.move((0.0, 0.0, -0.02), 0.05), "peak speed would be 0.75 m/s, the limit is 0.25"),
           (lambda: robot.move((0.0, 0.0, -0.01), 0.08), "peak acceleration would be 9.02 m/s²"),
           (lambda: robot.move((0.0, 0.0, -0.2), 5.0), "outside the workspace box"),
           (lambda: robot.rotate(math.radians(200), 10.0), "limit is ±180.0°"),
           (lambda: robot.rotate(math.radians(10), 0.05), "peak angular speed"),
           (lambda: robot.state(1.0), "cannot look up t")]
    for call, message in bad:
        with pytest.raises(ValueError, match=message):
            call()
    # a move that fits is accepted after refused ones, and moves later than queued ones fold in the box check
    robot.move((0.0, 0.0, -0.1), 5.0)
    with pytest.raises(ValueError, match="outside the workspace box"):
        robot.move((0.0, 0.0, -0.1), 5.0)
    assert robot.busy_until() == pytest.approx(max(busy, time.monotonic()) + 5.0, abs=0.05)
    # none of the refused moves reached the registers or the arm (the first fits is only just starting)
    regs = controller.input_registers()[1][24:30]
    assert np.allclose(regs[:2], before_regs[:2], atol=1e-12) and abs(regs[2] - before_regs[2]) < 1e-5
    assert np.allclose(controller.tcp_pose()[:3], before_pose[:3], atol=2e-5)


def test_lost_connection_is_reported(controller, robot):
    robot.state()
    controller.disconnect_clients()
    time.sleep(0.3)
    with pytest.raises(URRobotError, match="lost.*closed the connection"):
        robot.state()
    with pytest.raises(URRobotError, match="lost"):
        robot.move((0.0, 0.0, 0.001), 1.0)


@pytest.mark.parametrize("modes, message", [({"robot_mode": 5}, r"robot mode is IDLE \(5\), need RUNNING \(7\)"),
                                            ({"safety_mode": 6}, r"safety mode is SYSTEM_EMERGENCY_STOP \(6\)")])
def test_the_arm_must_be_running_in_normal_safety_mode(modes, message):
    with SimulatedURController(**modes) as c:
        with pytest.raises(URRobotError, match=message):
            open_robot(c.url)
        assert not c.programs  # nothing was sent to the arm


def test_protective_stop_while_following_is_reported(controller, robot):
    robot.move((0.0, 0.0, 0.005), 0.5)
    time.sleep(0.1)
    controller.protective_stop()
    time.sleep(0.1)
    with pytest.raises(URRobotError, match=r"safety mode is PROTECTIVE_STOP \(3\)"):
        robot.state()


def test_grasp_axis_must_be_horizontal():
    # the default tool turned 20° about base y: its +y (the configured grasp axis) tilts, its +x stays level
    tilted = axis_rotation((0, 1, 0), math.radians(20)) @ rotation_matrix(DEFAULT_TCP_POSE[3:])
    with SimulatedURController(tcp_pose=tuple(DEFAULT_TCP_POSE[:3]) + tuple(rotation_vector(tilted))) as c:
        with pytest.raises(ValueError, match=r"tilted 20\.0° from horizontal"):
            open_robot(c.url)
        # with TCP +x as the grasp axis the same pose is a wrist turned 20° about it (fingers off vertical)
        with open_robot(c.url + "&grasp_axis=+x") as robot:
            assert robot.state().angle == pytest.approx(math.radians(20), abs=1e-4)
            assert robot.state().gravity_in_gripper() == pytest.approx(
                [9.81 * math.cos(math.radians(20)), -9.81 * math.sin(math.radians(20)), 0.0], abs=1e-3)


def test_robot_urls_and_config_errors(controller):
    assert isinstance(open_robot("sim://robot"), SimulatedRobot)
    with pytest.raises(ValueError, match="valid: sim://robot .*; ur://HOST"):
        open_robot("kuka://10.0.0.1")
    with pytest.raises(ValueError, match="unknown ur:// option 'speed'; valid: rtde_port, secondary_port"):
        open_robot("ur://127.0.0.1?speed=3")
    with pytest.raises(ValueError, match="must be different TCP axes"):
        URConfig("10.0.0.2", grasp_axis="+z", finger_axis="-z")
    with pytest.raises(ValueError, match=r"frequency 500 Hz is above what controller 3\.15"):
        open_robot(controller.url + "&frequency=500")
    cfg = URConfig.from_url("ur://10.0.0.2:30005?frequency=500&grasp_axis=-y&workspace_min=0,0,0"
                            "&workspace_max=1,1,1&allow_reduced_mode=yes")
    assert (cfg.rtde_port, cfg.frequency, cfg.grasp_axis, cfg.workspace_max, cfg.allow_reduced_mode) == \
        (30005, 500.0, "-y", (1.0, 1.0, 1.0), True)


def test_paper_exploration_moves_run_on_the_arm(controller, robot):
    """The session's exploration sequence (hold t_1, 10 mm down in t_2, 10° and back) ends where it started
    in angle and 10 mm lower, when busy_until says."""
    s0 = robot.state()
    robot.linear_exploration(t_1=0.1, t_2=0.4)
    robot.rotational_exploration(t_theta=0.4)
    end = robot.busy_until()
    assert end - time.monotonic() == pytest.approx(1.3, abs=0.05)
    time.sleep(max(0.0, end - time.monotonic()) + 0.15)
    s1 = robot.state()
    assert s1.position[2] - s0.position[2] == pytest.approx(-0.010, abs=5e-5)
    assert s1.angle == pytest.approx(s0.angle, abs=1e-3)
    assert controller.output_register(ur_script.STATUS_REGISTER) == ur_script.STATUS_FOLLOWING


def test_paper_moves_stay_within_the_deviation_limit_under_servoj_lag(controller, robot):
    """servoj lags (`test_servoj_follows_a_moving_target_lookahead_time_behind`): the follow program's target
    runs ahead of the arm by about speed × lookahead_time. The paper's moves as the driver streams them (the
    exploration sequence with the paper's defaults, the 50 mm lift in 1 s, the 45° hinge turn in 2 s) and the
    fastest move and turn the driver's speed and acceleration limits allow stay inside the program's
    deviation stop (20 mm, 0.2 rad): the simulator's logs of every servoj target against the arm's true pose
    in that frame."""
    cfg = robot.config
    tau = cfg.lookahead_time
    # the fastest minimum-jerk moves the limits allow (2 % margin): v_peak = max_speed, a_peak = max_acceleration
    shape = MINJERK_PEAK_ACCELERATION / MINJERK_PEAK_SPEED
    t_fast = 1.02 * shape * cfg.max_speed / cfg.max_acceleration
    d_fast = cfg.max_speed * t_fast / (1.02 * MINJERK_PEAK_SPEED)
    t_turn = 1.02 * shape * cfg.max_angular_speed / cfg.max_angular_acceleration
    th_turn = cfg.max_angular_speed * t_turn / (1.02 * MINJERK_PEAK_SPEED)
    moves = [("linear exploration", lambda: robot.linear_exploration(), 0.010, 0.0, 0.8),
             ("rotational exploration", lambda: robot.rotational_exploration(), 0.0, math.radians(10), 0.5),
             ("lift 50 mm in 1 s", lambda: robot.move((0.0, 0.0, 0.05), 1.0), 0.05, 0.0, 1.0),
             ("hinge 45° in 2 s", lambda: robot.rotate(math.radians(45), 2.0), 0.0, math.radians(45), 2.0),
             (f"fastest move {d_fast * 1e3:.0f} mm in {t_fast:.2f} s", lambda: robot.move((0.0, 0.0, -d_fast), t_fast),
              d_fast, 0.0, t_fast),
             (f"fastest turn {math.degrees(th_turn):.0f}° in {t_turn:.2f} s",
              lambda: robot.rotate(-th_turn, t_turn), 0.0, th_turn, t_turn)]
    l1_gain, _ = _servoj_l1_gain(cfg)
    time.sleep(0.1)
    for name, move, distance, angle, duration in moves:
        since = time.monotonic()
        move()
        # until the lagging arm has settled (e^(−ζω·0.45 s) = 0.4 %), so the next move starts from rest
        time.sleep(max(0.0, robot.busy_until() - time.monotonic()) + 0.5)
        until = time.monotonic()
        dev, turn = _max_servo_deviation(controller, since), _max_servo_turn(controller, since)
        v_peak, w_peak = MINJERK_PEAK_SPEED * distance / duration, MINJERK_PEAK_SPEED * angle / duration
        a_peak = MINJERK_PEAK_ACCELERATION * distance / duration**2
        alpha_peak = MINJERK_PEAK_ACCELERATION * angle / duration**2
        print(f"\n{name}: max |target - arm| {dev * 1e3:.2f} mm, {math.degrees(turn):.2f}° (peak speed × τ: "
              f"{v_peak * tau * 1e3:.2f} mm, {math.degrees(w_peak * tau):.2f}°)")
        assert controller.output_register(ur_script.STATUS_REGISTER) == ur_script.STATUS_FOLLOWING, name
        assert dev < cfg.max_deviation_m and turn < cfg.max_deviation_rad, name
        # the lag is what the model says: the peak speed's worth of lookahead time (and of the host's link
        # latency), the transients within 15 % (ζ = 0.56), and one cycle's step (a frame's target moves the arm
        # from the next frame on); and the extrapolation of a host up to HOST_LATENESS late: a target off the
        # plan by ≤ e (`_extrapolation_error`), the arm pulled after it by ≤ its L1 gain × e, (1 + 1.27)·e in
        # all (≤ 1.3 mm on the fastest move). Asserted first: no target held, no simulator suspension.
        _check_program_timing(controller, robot, since, until)
        slack = 1.15 * (tau + LINK_LATENCY) + cfg.period
        dev_e, turn_e = (_extrapolation_error(robot.program, a)[0] for a in (a_peak, alpha_peak))
        assert dev <= v_peak * slack + (1 + l1_gain) * dev_e + 6 * POSE_NOISE + 1e-4, name
        assert turn <= w_peak * slack + (1 + l1_gain) * turn_e + 6 * POSE_NOISE + 1e-4, name
    assert robot.fault is None


def test_stale_rtde_data_is_refused_and_the_arm_stops(controller, robot):
    """RTDE data stops arriving while the connection stays up: the driver refuses to report or command once
    the newest sample is older than max_sample_age, sends nothing (it answers samples only), and the
    program's watchdog stops the arm."""
    robot.state()
    cfg = robot.config
    controller.drop_outputs = True
    t_off = time.monotonic()
    time.sleep(cfg.max_sample_age + 2 * cfg.period)
    with pytest.raises(URRobotError, match=r"no RTDE data from \S+ for \d+ ms \(limit 100 ms\)") as e:
        robot.state()
    assert int(re.search(r"for (\d+) ms", str(e.value)).group(1)) >= cfg.max_sample_age * 1e3
    with pytest.raises(URRobotError, match="no RTDE data"):
        robot.move((0.0, 0.0, 0.001), 1.0)
    time.sleep(cfg.watchdog + 0.1)
    # nothing reached the controller after the samples stopped (allowing answers to samples in flight)
    assert not [a for a in controller.input_log if a.t_host > t_off + cfg.max_sample_age]
    assert controller.output_register(ur_script.STATUS_REGISTER) == ur_script.STATUS_WATCHDOG
    assert np.linalg.norm(controller.tcp_speed()) == 0.0


def test_e_series_at_500_hz():
    with SimulatedURController(E_SERIES_VERSION) as c, open_robot(c.url + "&frequency=500") as robot:
        z0 = c.tcp_pose()[2]
        n0 = len(c.servo_calls)
        robot.move((0.0, 0.0, 0.005), 0.3, wait=True)
        time.sleep(SETTLE)
        assert c.tcp_pose()[2] - z0 == pytest.approx(0.005, abs=5e-5)
        # the driver asked for 500 samples a second and got every package the controller made for it (how many
        # it made is the machine's speed: a simulated control frame that runs late sends only its last one)
        (rate, made), = c.output_rates()
        assert rate == pytest.approx(500.0) and made - 2 <= robot.stats.samples <= made and made > 0
        # the program servos every 2 ms cycle, each servoj for one cycle
        calls = list(c.servo_calls)[n0:]
        assert {s.t for s in calls} == {0.002}
        assert all(b.program_frames - a.program_frames == 1 for a, b in zip(calls, calls[1:]))


@pytest.mark.parametrize("version, frequency", [(CB3_VERSION, 125.0), (CB3_VERSION, 62.5), (E_SERIES_VERSION, 125.0),
                                                (E_SERIES_VERSION, 250.0)],
                         ids=["CB3-125Hz", "CB3-62.5Hz", "e-Series-125Hz", "e-Series-250Hz"])
def test_servoj_time_is_the_controller_step_whatever_the_rtde_rate(version, frequency):
    """UR: servoj's t is the control step (0.008 s CB3, 0.002 s e-Series), a new setpoint in each step. The
    follow program calls servoj once per step, t = get_steptime(), also when the host's setpoint period (the
    RTDE rate) is longer: then along the straight line from the last setpoint to the new one."""
    steptime = ur_script.CB3_STEPTIME if version[0] < 5 else ur_script.E_SERIES_STEPTIME
    with SimulatedURController(version) as c, open_robot(c.url + f"&frequency={frequency:g}") as robot:
        assert robot.program.steptime == steptime and f"SG_STEPTIME = {steptime!r}" in c.programs[-1]
        z0 = c.tcp_pose()[2]
        n0 = len(c.servo_calls)
        robot.move((0.0, 0.0, 0.005), 0.3, wait=True)
        time.sleep(SETTLE)
        assert c.tcp_pose()[2] - z0 == pytest.approx(0.005, abs=5e-5)
        calls = list(c.servo_calls)[n0:]
        assert {s.t for s in calls} == {steptime}
        assert all(b.program_frames - a.program_frames == 1 for a, b in zip(calls, calls[1:])), _stalls(c)
        # within a setpoint period the targets step evenly (linear interpolation to the cycle's target): the
        # step changes at most once per period
        substeps = round(1.0 / frequency / steptime)
        steps = np.diff([s.q[2] for s in calls])
        moving = steps[np.abs(steps) > 1e-6]
        changes = int(np.sum(np.abs(np.diff(moving)) > 1e-9))
        print(f"\n{frequency:g} Hz: {len(calls)} servoj of t = {steptime} s, {substeps} per setpoint; the target's "
              f"step changed {changes} times in {len(moving)} steps")
        assert changes <= len(moving) / substeps + 1
        assert robot.fault is None


RAMP_SPEED = 0.1  # m/s along base x


def _run_ramp(c: SimulatedURController, lookahead: float, gain: float, seconds: float = 1.0) -> None:
    """Streams servoj targets moving RAMP_SPEED along base x, one per control frame (a program of our own,
    not the follow program), and waits for its end."""
    script = f"""def ramp():
  local p0 = get_actual_tcp_pose()
  local dt = get_steptime()
  local i = 0
  while i * dt < {seconds!r}:
    i = i + 1
    local x = p[p0[0] + {RAMP_SPEED!r} * i * dt, p0[1], p0[2], p0[3], p0[4], p0[5]]
    servoj(get_inverse_kin(x), t=dt, lookahead_time={lookahead!r}, gain={gain!r})
  end
end
"""
    with socket.create_connection(("127.0.0.1", c.secondary_port)) as s:
        s.sendall(script.encode())
    deadline = time.monotonic() + seconds + 2.0
    time.sleep(0.1)
    while c.program_running and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not c.program_running


@pytest.mark.parametrize("version, lookahead, gain", [(CB3_VERSION, 0.05, 500.0), (E_SERIES_VERSION, 0.05, 500.0),
                                                      (CB3_VERSION, 0.1, 300.0), (CB3_VERSION, 0.03, 1200.0)],
                         ids=["CB3", "e-Series", "CB3-0.1s-300", "CB3-0.03s-1200"])
def test_servoj_follows_a_moving_target_lookahead_time_behind(version, lookahead, gain):
    """servoj as UR describe it: the current position projected ahead by the current velocity over the
    lookahead time, servoed towards the target with proportional gain. A target moving at constant speed v
    is then followed v·lookahead_time behind whatever the gain (the delay of about the lookahead time that
    users measure on real arms), not closely as a feed-forward would."""
    with SimulatedURController(version) as c:
        _run_ramp(c, lookahead, gain)
        last = c.servo_calls[-1]
        arm = next(a for a in c.arm_log if a.timestamp == last.timestamp)
        lag = last.q[0] - arm.position[0]
        print(f"\nlookahead {lookahead} s, gain {gain:g}: lag {lag * 1e3:.3f} mm behind a target at "
              f"{RAMP_SPEED} m/s (model {RAMP_SPEED * lookahead * 1e3:.3f} mm), arm at {arm.velocity[0]:.4f} m/s")
        assert lag == pytest.approx(RAMP_SPEED * lookahead, rel=0.02), _stalls(c)
        assert arm.velocity[0] == pytest.approx(RAMP_SPEED, rel=0.02), _stalls(c)


# -- golden bytes: every package type, written by hand from UR's RTDE description (protocol version 2) --------
# header: uint16 size (big-endian, the 3 header bytes included), uint8 type; then the payload. Decoded with our
# codec and encoded by it: neither side of a comparison comes from the codec.
POSE_BYTES = (b"\x3f\xe0\x00\x00\x00\x00\x00\x00" b"\xbf\xd0\x00\x00\x00\x00\x00\x00"    # 0.5, -0.25
              b"\x3f\xf0\x00\x00\x00\x00\x00\x00" b"\x00\x00\x00\x00\x00\x00\x00\x00"    # 1.0, 0.0
              b"\x40\x00\x00\x00\x00\x00\x00\x00" b"\xbf\xf0\x00\x00\x00\x00\x00\x00")   # 2.0, -1.0
STATE_RECIPE = rp.Recipe(7, ("bits", "mode", "state", "joints", "acc", "flag", "n", "counts"),
                         ("UINT64", "INT32", "UINT32", "VECTOR6INT32", "VECTOR3D", "BOOL", "UINT8", "VECTOR6UINT32"))
GOLDEN = [
    # (what, package bytes, decode(payload), expected decoded value, encode(expected) -> payload)
    ("V request", b"\x00\x05V\x00\x02", rp.decode_protocol_request, 2, rp.encode_protocol_request),
    ("V accepted", b"\x00\x04V\x01", lambda p: rp.decode_accepted(p, "V"), True, rp.encode_accepted),
    ("V refused", b"\x00\x04V\x00", lambda p: rp.decode_accepted(p, "V"), False, rp.encode_accepted),
    ("v request", b"\x00\x03v", lambda p: p, b"", lambda v: v),
    ("v reply 3.15.8.106339", b"\x00\x13v" b"\x00\x00\x00\x03" b"\x00\x00\x00\x0f" b"\x00\x00\x00\x08"
     b"\x00\x01\x9f\x63", rp.decode_urcontrol_version, (3, 15, 8, 106339), rp.encode_urcontrol_version),
    ("M warning", b"\x00\x0cM" b"\x02hi" b"\x04RTDE" b"\x02", rp.decode_text_message,
     rp.TextPayload("hi", "RTDE", rp.MessageLevel.WARNING), lambda t: rp.encode_text_message(t.message, t.source,
                                                                                               t.level)),
    ("O request 125 Hz", b"\x00\x24O" b"\x40\x5f\x40\x00\x00\x00\x00\x00" b"timestamp,actual_TCP_pose",
     rp.decode_setup_outputs, (125.0, ("timestamp", "actual_TCP_pose")), lambda v: rp.encode_setup_outputs(*v)),
    ("O reply", b"\x00\x13O" b"\x01" b"DOUBLE,VECTOR6D", rp.decode_setup_reply, (1, ("DOUBLE", "VECTOR6D")),
     lambda v: rp.encode_setup_reply(*v)),
    ("O reply NOT_FOUND", b"\x00\x14O" b"\x00" b"DOUBLE,NOT_FOUND", rp.decode_setup_reply,
     (0, ("DOUBLE", "NOT_FOUND")), lambda v: rp.encode_setup_reply(*v)),
    ("I request", b"\x00\x18I" b"input_int_register_24", rp.decode_setup_inputs, ("input_int_register_24",),
     rp.encode_setup_inputs),
    ("I reply", b"\x00\x09I" b"\x02" b"INT32", rp.decode_setup_reply, (2, ("INT32",)),
     lambda v: rp.encode_setup_reply(*v)),
    ("I reply IN_USE", b"\x00\x0aI" b"\x00" b"IN_USE", rp.decode_setup_reply, (0, ("IN_USE",)),
     lambda v: rp.encode_setup_reply(*v)),
    ("S request", b"\x00\x03S", lambda p: p, b"", lambda v: v),
    ("S accepted", b"\x00\x04S\x01", lambda p: rp.decode_accepted(p, "S"), True, rp.encode_accepted),
    ("P request", b"\x00\x03P", lambda p: p, b"", lambda v: v),
    ("P accepted", b"\x00\x04P\x01", lambda p: rp.decode_accepted(p, "P"), True, rp.encode_accepted),
    ("U output timestamp + pose", b"\x00\x3cU" b"\x01" b"\x3f\xf8\x00\x00\x00\x00\x00\x00" + POSE_BYTES,
     rp.Recipe(1, ("timestamp", "actual_TCP_pose"), ("DOUBLE", "VECTOR6D")).unpack,
     {"timestamp": 1.5, "actual_TCP_pose": [0.5, -0.25, 1.0, 0.0, 2.0, -1.0]},
     rp.Recipe(1, ("timestamp", "actual_TCP_pose"), ("DOUBLE", "VECTOR6D")).pack),
    ("U input INT32", b"\x00\x08U" b"\x02" b"\xff\xff\xff\xfe", rp.Recipe(2, ("r",), ("INT32",)).unpack,
     {"r": -2}, rp.Recipe(2, ("r",), ("INT32",)).pack),
    ("U every other type", b"\x00\x5eU" b"\x07" b"\x01\x02\x03\x04\x05\x06\x07\x08" b"\x00\x00\x00\x07"
     b"\x00\x00\x00\x02" + b"\x00\x00\x00\xfd" * 6 + b"\x00" * 16 + b"\x40\x20\x00\x00\x00\x00\x00\x00"
     b"\x01" b"\x05" + b"\xff\xff\xff\xff" + b"\x00\x00\x00\x01" * 5, STATE_RECIPE.unpack,
     {"bits": 0x0102030405060708, "mode": 7, "state": 2, "joints": [253] * 6, "acc": [0.0, 0.0, 8.0],
      "flag": True, "n": 5, "counts": [0xFFFFFFFF] + [1] * 5}, STATE_RECIPE.pack),
]


@pytest.mark.parametrize("what, package, decode, value, encode", GOLDEN, ids=[g[0] for g in GOLDEN])
def test_golden_bytes_of_every_package_type(what, package, decode, value, encode):
    (kind, payload), = rp.PackageReader().feed(package)
    assert kind == package[2] and chr(kind) == what[0]
    assert decode(payload) == value
    assert rp.encode_package(kind, encode(value)) == package


# -- the driver survives what it can count ------------------------------------------------------------------------
def test_trailing_text_bytes_and_unknown_recipe_packages_are_counted_not_a_dropped_link(caplog):
    """A text message with bytes after its level byte, and data packages of a recipe this client did not set
    up, are counted (stats()) and logged; the link stays up and the next request is answered."""
    with socket.create_server(("127.0.0.1", 0)) as server:
        client = RTDEClient("127.0.0.1", server.getsockname()[1], timeout=1.0)
        client.connect()
        client.protocol = 2
        conn, _ = server.accept()
        with conn:
            conn.sendall(b"\x00\x0eM" b"\x02hi" b"\x04RTDE" b"\x02" b"\xab\xcd"     # 2 bytes after the level
                         + (b"\x00\x08U" b"\x09" b"\x00\x00\x00\x01") * 2           # recipe 9, never set up
                         + b"\x00\x0cM" b"\x02ok" b"\x04RTDE" b"\x03")
            deadline = time.monotonic() + 2.0
            while len(client.messages) < 2 and time.monotonic() < deadline:
                time.sleep(0.01)
            assert client.error is None
            assert [(m.message, m.level) for m in client.messages] == [("hi", 2), ("ok", 3)]
            assert client.stats() == RTDEClientStats(text_trailing=1, trailing_bytes=2, unknown_recipe=2)
            assert "2 bytes after its level byte: abcd" in caplog.text and "recipe 9" in caplog.text

            def answer() -> None:  # the link still works: the protocol request is answered
                assert conn.recv(5) == b"\x00\x05V\x00\x02"
                conn.sendall(b"\x00\x04V\x01")
            t = threading.Thread(target=answer)
            t.start()
            client.negotiate()
            t.join()
            assert client.protocol == 2 and client.error is None
        client.close()


# -- off-the-shelf clients: ur_rtde (pip ur-rtde) at a real controller's ports -------------------------------------
#: ur_rtde's clients, run in a child process: their C++ calls keep the interpreter lock while they wait for the
#: controller, which would stall a simulator in the same process. ur_rtde connects to 30004 (and 29999) always.
UR_RTDE_CLIENT = r"""
import json, sys
import dashboard_client, rtde_receive
host = sys.argv[1]
r = rtde_receive.RTDEReceiveInterface(host)  # the default recipe: every field ur_rtde knows for this version
out = {"pose": r.getActualTCPPose(), "speed": r.getActualTCPSpeed(), "timestamp": r.getTimestamp(),
       "robot_mode": r.getRobotMode(), "safety_mode": r.getSafetyMode(), "runtime_state": r.getRuntimeState(),
       "payload": r.getPayload(), "accelerometer": r.getActualToolAccelerometer(),
       "temperatures": r.getJointTemperatures(), "connected": r.isConnected()}
r.disconnect()
d = dashboard_client.DashboardClient(host)
d.connect()
out.update(polyscope=d.polyscopeVersion(), robotmode=d.robotmode(), remote=d.isInRemoteControl())
d.disconnect()
print(json.dumps(out))
"""

#: a pose that is not the default one, so the client cannot read it by chance
UR_RTDE_POSE = (0.31, -0.42, 0.27) + tuple(rotation_vector(axis_rotation((0, 0, 1), 0.4)
                                                           @ rotation_matrix(DEFAULT_TCP_POSE[3:])))


def _controller_at_standard_ports(**kw) -> SimulatedURController:
    """A simulated controller on a real one's ports, at a random loopback address (every 127.x.y.z has its own
    ports, so such tests still run side by side); another address when one is taken."""
    rng = random.Random()
    for _ in range(30):
        host = f"127.{rng.randint(1, 254)}.{rng.randint(0, 255)}.{rng.randint(1, 254)}"
        try:
            return SimulatedURController(host=host, ports=ControllerPorts.standard(), **kw).start()
        except OSError as e:
            if e.errno != errno.EADDRINUSE:
                raise
    raise AssertionError("no loopback address with the standard UR ports free")


@pytest.mark.parametrize("version", [CB3_VERSION, E_SERIES_VERSION], ids=["CB3", "e-Series"])
def test_ur_rtde_receive_interface_reads_the_tcp_pose(version):
    pytest.importorskip("rtde_receive")
    c = _controller_at_standard_ports(version=version, tcp_pose=UR_RTDE_POSE)
    try:
        run = subprocess.run([sys.executable, "-c", UR_RTDE_CLIENT, c.host], capture_output=True, text=True,
                             timeout=30)
        assert run.returncode == 0, run.stderr
        got = json.loads(run.stdout)
        truth = c.tcp_pose()
    finally:
        c.close()
    pose = np.array(got["pose"])
    assert np.allclose(pose[:3], truth[:3], atol=10 * POSE_NOISE)
    assert np.allclose(rotation_matrix(pose[3:]), rotation_matrix(truth[3:]), atol=10 * POSE_NOISE)
    assert np.allclose(got["speed"], 0.0, atol=10 * SPEED_NOISE)  # the arm stands still
    assert got["timestamp"] > 0 and got["connected"]
    assert (got["robot_mode"], got["safety_mode"], got["runtime_state"]) == (rp.ROBOT_MODE_RUNNING,
                                                                             rp.SAFETY_MODE_NORMAL, rp.RUNTIME_STOPPED)
    assert got["payload"] > 0 and len(got["temperatures"]) == 6
    # gravity in the tool frame: the tool's z points down, so it reads -g along it
    assert np.allclose(got["accelerometer"], [0.0, 0.0, -9.81], atol=1e-9)
    assert got["polyscope"] == ".".join(map(str, version)) and got["robotmode"] == "Robotmode: RUNNING"
    assert got["remote"] == (version[0] >= 5)  # ur_rtde asks from 5.6 on; before, it says False


@pytest.mark.parametrize("version", [CB3_VERSION, E_SERIES_VERSION], ids=["CB3", "e-Series"])
def test_every_output_ur_rtde_asks_for_is_typed_as_in_the_rtde_guide(version):
    """ur_rtde reads the values by its own types, not the ones the controller answers: a wrong type would
    shift every later field. Its default recipe (1.6.5) for these versions, with the RTDE guide's types."""
    expected = {"timestamp": "DOUBLE", "actual_digital_input_bits": "UINT64", "actual_digital_output_bits": "UINT64",
                "robot_mode": "INT32", "safety_mode": "INT32", "joint_mode": "VECTOR6INT32",
                "runtime_state": "UINT32", "robot_status_bits": "UINT32", "safety_status_bits": "UINT32",
                "actual_tool_accelerometer": "VECTOR3D", "payload_cog": "VECTOR3D", "payload": "DOUBLE",
                "actual_execution_time": "DOUBLE", "speed_scaling": "DOUBLE", "target_speed_fraction": "DOUBLE",
                "actual_momentum": "DOUBLE", "actual_main_voltage": "DOUBLE", "actual_robot_voltage": "DOUBLE",
                "actual_robot_current": "DOUBLE", "standard_analog_input0": "DOUBLE",
                "standard_analog_input1": "DOUBLE", "standard_analog_output0": "DOUBLE",
                "standard_analog_output1": "DOUBLE", "output_int_register_2": "INT32",
                **{n: "VECTOR6D" for n in ("target_q", "target_qd", "target_qdd", "target_current", "target_moment",
                                           "actual_q", "actual_qd", "actual_current", "joint_control_output",
                                           "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force",
                                           "target_TCP_pose", "target_TCP_speed", "joint_temperatures",
                                           "actual_joint_voltage", "payload_inertia")},
                **{f"output_int_register_{k}": "INT32" for k in range(12, 20)},
                **{f"output_double_register_{k}": "DOUBLE" for k in range(12, 20)}}
    if version[0] >= 5:
        expected["ft_raw_wrench"] = "VECTOR6D"
    catalogue = output_catalogue(version)
    assert {n: catalogue.get(n) for n in expected} == expected
    assert "ft_raw_wrench" not in output_catalogue(CB3_VERSION)  # e-Series only
    # and the inputs ur_rtde's control and I/O interfaces set up
    inputs = input_catalogue(version)
    for name in ("standard_digital_output_mask", "standard_digital_output", "tool_digital_output_mask",
                 "tool_digital_output", "speed_slider_mask", "speed_slider_fraction", "standard_analog_output_mask",
                 "standard_analog_output_type", "standard_analog_output_0", "standard_analog_output_1",
                 "configurable_digital_output_mask", "configurable_digital_output", "input_int_register_47",
                 "input_double_register_47", "input_bit_register_64", "external_force_torque"):
        assert name in inputs, name


#: ur_rtde's I/O interface after a receive interface: it sends its input packages under the recipe ids 1, 2, ...
#: of the order it set them up in (per connection), and never starts synchronization
UR_RTDE_IO = r"""
import sys
import rtde_io, rtde_receive
r = rtde_receive.RTDEReceiveInterface(sys.argv[1])
io = rtde_io.RTDEIOInterface(sys.argv[1])
assert io.setInputIntRegister(18, 42) and io.setInputDoubleRegister(19, 2.5)
r.disconnect()
io.disconnect()
"""


def test_ur_rtde_io_interface_writes_input_registers():
    pytest.importorskip("rtde_io")
    c = _controller_at_standard_ports(version=E_SERIES_VERSION)
    try:
        run = subprocess.run([sys.executable, "-c", UR_RTDE_IO, c.host], capture_output=True, text=True, timeout=30)
        assert run.returncode == 0, run.stderr
        deadline = time.monotonic() + 1.0
        while c.input_registers()[1][19] != 2.5 and time.monotonic() < deadline:
            time.sleep(0.005)
        ints, doubles = c.input_registers()
        assert (ints[18], doubles[19]) == (42, 2.5)
    finally:
        c.close()

UR_RTDE_CONTROL = r"""
import sys
import rtde_control
try:
    rtde_control.RTDEControlInterface(sys.argv[1])
    print("started")
except RuntimeError as e:
    print(e)
"""


def test_ur_rtde_control_script_parses_past_its_header_up_to_its_threads():
    """ur_rtde's RTDEControlInterface sends its control script (to the real-time port) and waits for it to
    run. The simulator's interpreter reads its header as a controller does (a global's value on the next
    line after a comment, `test_urscript`) and refuses it where it starts a thread, which the simulator does
    not run: so ur_rtde reports a script that did not start (its 5 s timeout), and the controller says why."""
    pytest.importorskip("rtde_control")
    c = _controller_at_standard_ports(version=E_SERIES_VERSION)
    try:
        run = subprocess.run([sys.executable, "-c", UR_RTDE_CONTROL, c.host], capture_output=True, text=True,
                             timeout=40)
        events = [e for _, e in c.events]
    finally:
        c.close()
    assert run.returncode == 0, run.stderr
    assert "Failed to start control script" in run.stdout
    assert c.programs and c.programs[0].startswith("def rtde_control():")
    refusals = [e for e in events if e.startswith("program refused")]
    assert refusals and re.search(r"line \d+: 'thread' .* not supported", refusals[0]), events
    line = int(re.search(r"line (\d+)", refusals[0]).group(1))
    assert c.programs[0].split("\n")[line - 1].strip().startswith("thread ")


def test_a_taken_port_is_a_clear_error_and_leaves_nothing_open():
    c = _controller_at_standard_ports()
    try:
        with pytest.raises(OSError, match=rf"cannot serve its RTDE on {re.escape(c.host)}:30004: Address already"):
            SimulatedURController(host=c.host, ports=ControllerPorts(rtde=30004)).start()
        # the dashboard port is taken too: the RTDE socket opened before it is closed again
        free = ControllerPorts(rtde=0, dashboard=29999)
        with pytest.raises(OSError, match="cannot serve its dashboard server"):
            SimulatedURController(host=c.host, ports=free).start()
    finally:
        c.close()
    with SimulatedURController(host=c.host, ports=ControllerPorts.standard()) as again:  # all free again
        assert again.served_ports() == {"RTDE": 30004, "dashboard": 29999, "secondary": 30002, "primary": 30001,
                                        "real-time": 30003}
        # the primary and real-time interfaces take URScript as the secondary does (ur_rtde sends to 30003)
        for n, (port, text) in enumerate(((30003, "hello"), (30001, "again")), 1):
            with socket.create_connection((c.host, port), timeout=2.0) as sock:
                sock.sendall(f'textmsg("{text}")\n'.encode())
            deadline = time.monotonic() + 2.0
            while len(again.program_messages) < n and time.monotonic() < deadline:
                time.sleep(0.01)
        assert [m for _, m in again.program_messages] == ["hello", "again"]

# -- Local / Remote control, REDUCED safety mode ----------------------------------------------------------------------
def test_an_e_series_arm_in_local_mode_is_refused_with_remote_control_named():
    with SimulatedURController(E_SERIES_VERSION, remote_control=False) as c:
        with socket.create_connection(("127.0.0.1", c.dashboard_port), timeout=2.0) as sock:
            lines = sock.makefile("rwb")
            assert lines.readline() == b"Connected: Universal Robots Dashboard Server\n"
            lines.write(b"is in remote control\n")
            lines.flush()
            assert lines.readline() == b"false\n"
        with pytest.raises(URRobotError, match=r"is in Local control.*Remote Control on the teach pendant"):
            open_robot(c.url)
        assert not c.programs  # refused before anything was set up or sent
        # a program sent all the same does not run, as on a real arm in Local mode
        with socket.create_connection(("127.0.0.1", c.secondary_port)) as s:
            s.sendall(b"textmsg(\"hello\")\n")
        deadline = time.monotonic() + 2.0
        while not c.programs and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.05)
        assert any("refused: the robot is in Local control" in e for _, e in c.events) and not c.program_messages
    # in Remote Control it follows (the same check passes)
    with SimulatedURController(E_SERIES_VERSION) as c, open_robot(c.url + "&frequency=500") as robot:
        robot.move((0.0, 0.0, 0.002), 0.2, wait=True)


def test_a_program_starts_in_reduced_safety_mode_as_on_a_real_arm():
    with SimulatedURController(safety_mode=rp.SAFETY_MODE_REDUCED) as c:
        with pytest.raises(URRobotError, match=r"safety mode is REDUCED \(2\)"):
            open_robot(c.url)  # the driver refuses REDUCED unless allowed
        z0 = c.tcp_pose()[2]
        with open_robot(c.url + "&allow_reduced_mode=true") as robot:
            robot.move((0.0, 0.0, 0.003), 0.3, wait=True)
            time.sleep(SETTLE)
            assert c.tcp_pose()[2] - z0 == pytest.approx(0.003, abs=5e-5)
        assert any("started" in e for _, e in c.events)
        assert not any("refused" in e for _, e in c.events)

@pytest.mark.parametrize("generation, software", [("cb3", "3.15.8.106339, CB3"),
                                                  ("e-series", "5.11.6.108249, e-Series")])
def test_sim_serve_plant_serves_the_arm_at_the_ports_asked_for(generation, software):
    """The issue's acceptance: ur_rtde's RTDEReceiveInterface with its default variables reads the TCP pose from
    `slipgrip sim serve plant` on the real controller's ports, for both generations the simulator offers."""
    pytest.importorskip("rtde_receive")
    c = _controller_at_standard_ports()  # finds a loopback address with the ports free, then frees them
    host = c.host
    c.close()
    serve = subprocess.Popen([sys.executable, "-m", "slipgrip.cli", "sim", "serve", "plant", "--seconds", "20",
                              "--ur-host", host, "--ur-standard-ports", "--ur-version", generation],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = []
        while not any(line.startswith("virtual arm interfaces:") for line in lines):
            line = serve.stdout.readline()
            assert line, serve.stderr.read()
            lines.append(line)
        assert f"virtual arm interfaces: {host} RTDE 30004, dashboard 29999, secondary 30002, primary 30001, " \
               f"real-time 30003 (software {software})" in lines[-1]
        run = subprocess.run([sys.executable, "-c", UR_RTDE_CLIENT, host], capture_output=True, text=True, timeout=30)
        assert run.returncode == 0, run.stderr
        got = json.loads(run.stdout)
        assert got["robot_mode"] == rp.ROBOT_MODE_RUNNING
        # the served arm stands at its starting pose: the reported one within the simulator's pose noise
        assert got["pose"] == pytest.approx(list(DEFAULT_TCP_POSE), abs=1e-5)
        # a second one cannot have the same ports, and says why
        again = subprocess.run([sys.executable, "-m", "slipgrip.cli", "sim", "serve", "plant", "--seconds", "1",
                                "--ur-host", host, "--rtde-port", "30004"], capture_output=True, text=True,
                               timeout=60)
        assert again.returncode == 2
        assert f"cannot serve its RTDE on {host}:30004: Address already in use" in again.stderr
    finally:
        serve.terminate()
        serve.wait(timeout=10)


def test_a_host_late_past_its_setpoints_is_covered_along_the_last_step_then_held(controller, robot):
    """The host's answers stop mid-move (lost, for fewer cycles than the watchdog): the program takes the
    cycles its newest answer planned (N … N + 3), then goes on along that answer's last step for
    `FollowProgram.extrapolated` cycles, then holds. Holding at once made servoj brake the arm at gain × lookahead
    × v (25 m/s² per m/s): a jerk a held object slips under."""
    from slipgrip.devices import ur_script

    period = robot.config.period
    robot.move((0.0, 0.0, -0.06), 2.0)
    time.sleep(1.0)  # mid-move: the plan runs at its peak speed, 56 mm/s
    controller.drop_inputs = True
    t_drop = controller.host_time(controller.cycles * period)
    time.sleep(10 * period)  # < the 100 ms watchdog
    controller.drop_inputs = False
    calls = [s for s in list(controller.servo_calls) if controller.host_time(s.timestamp) >= t_drop - 2 * period]
    z = np.array([s.q[2] for s in calls])
    steps = np.diff(z)
    moving = steps < -1e-6  # the plan goes down
    # from the drop on: the answered cycles and the extrapolated ones advance (each by the last step), then
    # the target stands until answers come again
    first_hold = int(np.argmin(moving[2:])) + 2
    assert not moving[first_hold], "the target never stopped while no answer came"
    advanced = first_hold - 2  # cycles after the drop that still moved
    covered = ur_script.SETPOINTS - 1 + robot.program.extrapolated  # N + 1 … N + 3, then the extrapolated cycles
    assert covered - 1 <= advanced <= covered + 1  # the drop falls somewhere in a cycle
    last = steps[first_hold - robot.program.extrapolated - 1:first_hold]
    assert last == pytest.approx(np.full(len(last), last[0]), rel=1e-6)  # along one step
    # and the tracking tests' check of that from the logs sees it: 10 cycles (or more: the sleep may be
    # late) without an answer go past the horizon (a prompt answer is read as pose 1: 10 + 1 − 3 = 8 > 3)
    past = _extrapolated_cycles(controller, t_drop - 2 * period, controller.host_time(calls[-1].timestamp))
    assert past > robot.program.extrapolated
    with pytest.raises(AssertionError, match="the program held a target"):
        _check_program_timing(controller, robot, t_drop - 2 * period, controller.host_time(calls[-1].timestamp))
    assert robot.fault is None and controller.program_running


def test_by_default_the_targets_lead_the_plan_by_servojs_lag():
    """servoj follows a moving target lookahead_time behind (the model above, and users' measurements): by
    default the driver takes each cycle's target that far ahead in its plan, so the arm moves on the plan's
    time (the tracking tests then compare the arm with the undelayed plan); an explicit lead_time wins."""
    cfg = URConfig(host="127.0.0.1")
    assert cfg.lead_time is None and cfg.lead == cfg.lookahead_time and _servoj_lag(cfg).delay == 0.0
    assert URConfig(host="127.0.0.1", lookahead_time=0.1).lead == 0.1
    assert URConfig.from_url("ur://127.0.0.1?lead_time=0").lead == 0.0
    with pytest.raises(ValueError, match=r"lead_time must be in \[0, 0.2\] s \(or None: lookahead_time\)"):
        URConfig(host="127.0.0.1", lead_time=0.5)
