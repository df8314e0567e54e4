"""Virtual devices over real pseudo-terminals, opened by pyserial exactly like USB ports, in real time."""
import math
import os
import threading
import time

import numpy as np
import pytest
from conftest import RT_MU_SPREAD, RT_R_SPREAD, check_contact_estimate, window_gap
from demo_bounds import LAW_LATE

from slipgrip._core import lib
from slipgrip.devices import DeviceError, GripperDevice, SerialLink, VelSenseDevice, open_device
from slipgrip.sim.virtual import VirtualDevice


@pytest.fixture
def gripper():
    dev = open_device("sim://gripper", "gripper")
    yield dev
    dev.close()


def test_gripper_over_pty_handshake_drive_watchdog_and_rearm(gripper):
    assert gripper.info.build == "sim" and gripper.info.fw_version == [0, 1, 0]
    assert os.path.realpath(gripper.link.port_name).startswith("/dev/pts/")  # a stable link to the pty
    gripper.wait_state("idle", timeout=5.0)
    gripper.set("telemetry_hz", 1000)
    gripper.arm()
    t_end = time.monotonic() + 0.4
    while time.monotonic() < t_end:
        gripper.command(1.5)
        time.sleep(0.005)
    tel = gripper.telemetry()
    assert tel.state == lib.SG_GRIPPER_ARMED and tel.voltage == pytest.approx(1.5)
    # last command, then a ping in the same burst: the pong's device time is when the command arrived
    gripper.command(1.5)
    sent = gripper.ping().device_time_us
    tripped = gripper.wait_state("watchdog", timeout=1.0)
    assert tripped.time_us - sent <= 50_000 + 2_000 + 1_000  # trip ≤ timeout + 2 ms; 1 ms telemetry grid
    # the ping may land one USB frame after the command (the virtual link: 1 ms frames + ≤ 0.1 ms jitter),
    # and the firmware's 50 µs loop takes each up at its next pass
    assert tripped.time_us - sent >= 50_000 - (1_000 + 100 + 50)
    assert tripped.flags & lib.SG_GRIPPER_FLAG_WD_HOLD and tripped.watchdog_trips == 1
    with pytest.raises(DeviceError, match="not armed|bad_state"):
        gripper.link.request("gripper_command", voltage=1.0, timeout=0.2)
    gripper.arm()
    gripper.command(-1.0)
    assert gripper.link.wait_for("gripper_telemetry", lambda m: m.voltage == -1.0, timeout=0.5).state == \
        lib.SG_GRIPPER_ARMED


def test_garbage_on_the_pty_is_counted_and_the_link_recovers(gripper):
    gripper.wait_state("idle", timeout=5.0)
    rng = np.random.default_rng(3)
    gripper.link.write_raw(bytes(rng.integers(0, 256, 3000, dtype=np.uint8)))
    info = gripper.hello()  # the next valid frame is answered
    assert info.board_kind == lib.SG_BOARD_GRIPPER
    assert gripper.telemetry().rx_errors > 0


def test_velsense_over_pty_calibration_roundtrip_and_120hz_period(tmp_path):
    with VirtualDevice("velsense", storage_dir=tmp_path) as vd:
        dev = VelSenseDevice(SerialLink(vd.port))
        try:
            assert dev.info.board_kind == lib.SG_BOARD_VELSENSE
            vd.run_locked(lambda b: lib.sg_sim_velsense_set_velocity(b.c, 0.01, 0.0, 0.0))
            arrivals, vx = [], []

            def collect(t: float, m) -> None:
                if m.name == "velsense_telemetry":
                    arrivals.append(t)
                    vx.append(m.v[0])
            dev.link.add_listener(collect)
            time.sleep(2.0)
            periods = np.diff(arrivals[5:])
            assert len(periods) > 200
            err = np.abs(periods - 1 / 120)
            print(f"velsense host-side period error: median {np.median(err) * 1e3:.3f} ms, "
                  f"p99 {np.percentile(err, 99) * 1e3:.3f} ms over {len(periods)} periods")
            # the p99 ≤ 1 ms goal depends on the machine's load: `slipgrip bench` measures and checks it
            # (fw.velsense.period_error_p99_ms); here: no drift and typical periods on time
            assert np.median(err) < 0.5e-3
            assert np.mean(periods) == pytest.approx(1 / 120, rel=0.01)
            # the surface moves at 10 mm/s under the chips (the simulation's truth). One count is 7.9 µm of surface
            # (the chips' 1600 CPI through the optics' 2x magnification: the firmware's cpi 3200), i.e. 0.95 mm/s
            # in one 8.3 ms window: a window reads within a count of the truth; the chips keep the fractions,
            # so over n windows the mean is within one count per n windows, plus the board's crystal (±100 ppm)
            # that times the windows
            v = np.array(vx[5:])
            count = 25.4e-3 / 3200 * 120
            assert np.all(np.abs(v - 0.01) <= count)
            assert np.mean(v) == pytest.approx(0.01, abs=count / len(v) + 0.01 * 100e-6)
            dev.set_calibration({"cal_a1y": -0.25, "cal_b1y": 1.04, "d": 0.0102})
        finally:
            dev.close()
        vd.run_locked(lambda b: b.reset())  # power cycle: the values must come from flash
        dev = VelSenseDevice(SerialLink(vd.port))
        try:
            cal = dev.calibration()
            assert cal["cal_a1y"] == pytest.approx(-0.25) and cal["cal_b1y"] == pytest.approx(1.04)
            assert cal["d"] == pytest.approx(0.0102)
            assert cal["angle2"] == pytest.approx(math.radians(90))
            with pytest.raises(DeviceError, match="out_of_range"):
                dev.set("cal_b0x", 0.0)
        finally:
            dev.close()


def test_open_device_refuses_bad_urls_and_wrong_boards():
    with pytest.raises(ValueError, match="unsupported device URL"):
        open_device("tcp://x", "gripper")
    with pytest.raises(ValueError, match="unknown board kind"):
        open_device("sim://gripper", "arm")
    with VirtualDevice("velsense") as vd:
        with pytest.raises(DeviceError, match="velsense board, not a gripper"):
            open_device(f"serial://{vd.port}", "gripper")
        # the refused board's link is closed: no reader left reopening the path (it would take the port of
        # whatever device is there next)
        assert not [t for t in threading.enumerate() if t.name == f"link {vd.port}"]


def test_real_time_plant_closes_the_force_loop_over_pty_and_netft():
    """The grasp plant in real time: gripper over its pty, both F/T sensors over RDT/UDP, the core_c force
    PI on the host at 500 Hz — the path a user's own code takes with hardware."""
    from slipgrip.control.force_loop import ForceLoop, grasp_force
    from slipgrip.devices import NetFTClient
    from slipgrip.sim.virtual import VirtualPlant

    with VirtualPlant() as vp:
        g = GripperDevice(SerialLink(vp.gripper.port))
        fts = [NetFTClient(u) for u in vp.ft_urls]
        try:
            for f in fts:
                f.start()
            g.wait_state("idle", timeout=6.0)
            g.arm()
            loop = ForceLoop()
            true_f_n = []
            t_next = time.monotonic()
            for k in range(1000):  # 2 s: close on the object, hold 8 N
                f_n = float(grasp_force(np.array([f.latest(max_age=0.25).wrench for f in fts])))
                g.command(loop.step(8.0, f_n))
                if k >= 900 and k % 10 == 0:  # the plant's true normal force over the last 0.2 s
                    true_f_n.append(vp.gripper.run_locked(lambda plant: float(plant.c.f_n)))
                t_next += 0.002
                time.sleep(max(0.0, t_next - time.monotonic()))
            # held within the paper's settling band, ±2 % of the target (Tab. step response: settled after
            # 0.07–0.1 s; this loop has had 1.8 s)
            assert np.mean(true_f_n) == pytest.approx(8.0, rel=0.02)
            # each finger's velocity sensor answers over its own pty, from the same physics
            for port in vp.velsense_ports:
                vs = VelSenseDevice(SerialLink(port))
                try:
                    t = vs.telemetry(timeout=1.0)
                    # held: no slip, so not one count (0.95 mm/s in a window) on any chip
                    assert t.valid_mask == 7 and t.v[0] == 0.0 and t.v[1] == 0.0 and t.v[2] == 0.0
                finally:
                    vs.close()
            assert all(f.stats().lost <= 0.01 * f.stats().records for f in fts)  # loopback UDP, loaded machine
        finally:
            g.close()
            for f in fts:
                f.close()


def test_gripper_session_in_real_time_against_the_virtual_plant():
    """The same Gripper session, on devices: the virtual plant's gripper pty, its two Net F/T boxes, both
    velocity-sensor ptys and its wall-clock arm, at 500 Hz of wall-clock time: grasp, the exploration,
    lift, hold and a slide, each against the plant's truth."""
    from slipgrip.control.linear_slip import LinearSlipConfig
    from slipgrip.session import Gripper
    from slipgrip.sim.virtual import VirtualPlant

    with VirtualPlant(obj="case") as vp:
        with Gripper.open(f"serial://{vp.gripper.port}", vp.ft_urls, [f"serial://{p}" for p in vp.velsense_ports],
                          robot=vp.robot) as g:
            g.bias_ft()
            g.grasp(5.0)
            # the plant's true normal force within the paper's ±2 % settling band (0.08 s on the case; 0.2 s)
            assert vp.gripper.run_locked(lambda plant: float(plant.c.f_n)) == pytest.approx(5.0, rel=0.02)
            contact = g.estimate_contact()
            check_contact_estimate(contact.mu_c, contact.r, "case", RT_MU_SPREAD, RT_R_SPREAD)
            g.lift(0.05, 1.0)
            x0 = vp.plant.object_pose[0]
            g.hold(0.5)
            # held: slip-avoidance's margin γ_s = 2 leaves only the bristles' 1.7 µm; a slip at gravity's
            # acceleration passes 0.1 mm in 4.5 ms
            assert abs(vp.plant.object_pose[0] - x0) < 1e-4
            # the two boards run on their own crystals, their windows out of phase: sample when each arrived
            gap = window_gap(g, samples=40)
            pairs0, t0 = g.pairs, g.rt.now()
            distance, k = 0.015, LinearSlipConfig()
            measured = g.slide(distance, 1.5)
            steps, periods = g.pairs - pairs0, (g.rt.now() - t0) * 120.0
            slid = vp.plant.object_pose[0] - x0
            print(f"real time: μ_c {contact.mu_c:.3f}, r {contact.r * 1e3:.2f} mm, slide 15 mm → {slid * 1e3:.1f} mm "
                  f"(sensors {measured * 1e3:.1f} mm); windows {gap * 1e3:.1f} ms apart, {steps} controller steps "
                  f"in {periods:.0f} window periods")
            assert gap >= 0.001  # out of phase (a controller stepped per window of either board ran 2x fast)
            # once per pair of windows, in the servo thread as each pair completes, whatever the host's load:
            # as many steps as window periods (per window of either board would be 2x)
            assert steps == pytest.approx(periods, rel=0.05)
            assert vp.wrist_error is None and vp.wrist_updates > 1000, (vp.wrist_error, vp.wrist_updates)
            # the controller hands over once its sensors say distance − tolerance; what it had not counted yet
            # is at most the stick-slip burst (≤ 0.15 m/s on the case, see test_session) over one window and the
            # period until the servo's next tick applies the law's force (demo_bounds.LAW_LATE, 2 ms), during which
            # the burst goes on accelerating (at most at g − 2 μ_c f_n,min/m = 3.4 m/s²): 0.15 m/s · 10.3 ms +
            # 3.4/2 · (2 ms)² = 1.6 mm; the truth is the sensors' count within their 2 % (the paper's rig) and that
            uncounted = 0.15 * (1 / 120 + LAW_LATE) + 0.5 * 3.4 * LAW_LATE**2
            assert distance - k.tolerance <= measured <= distance - k.tolerance + uncounted
            assert -0.02 * distance <= slid - measured <= 0.02 * distance + uncounted, \
                (g.state.events, g.state.log[-1])
            assert not [e for e in g.state.events if e.kind not in ("info", "exit")], g.state.events
        snap = g.servo.snapshot()  # leaving the session stopped the servo thread, which closed the device fds
        assert not g.servo.running and not snap.running and not any(snap.link_open)


def test_one_kilohertz_loop_in_real_time():
    """The grasp-force loop at 1 kHz against the virtual plant: it grasps and holds, and the gripper receives
    its commands at 1 kHz (counted on the device, over the plant's time)."""
    from slipgrip.session import Gripper, SessionConfig
    from slipgrip.sim.virtual import VirtualPlant

    with VirtualPlant(obj="wood") as vp:
        def device() -> tuple[int, float, float]:
            """(sequence number of the last command the firmware took, plant time s, true normal force N)"""
            return vp.gripper.run_locked(lambda plant: (int(plant.c.board.app.last_command_seq),
                                                        plant.time_us * 1e-6, float(plant.c.f_n)))
        with Gripper.open(f"serial://{vp.gripper.port}", vp.ft_urls, config=SessionConfig(period=0.001,
                                                                                          on_exit="release")) as g:
            g.grasp(8.0)
            seq0, t0, _ = device()
            first = len(g.state.log)
            g.run(1.0)
            seq1, t1, f_n = device()
            ticks = np.array([row[0] for row in g.state.log[first:]])  # the C servo's own tick stamps
            # the plant's true force within the paper's ±2 % settling band after 0.2 + 1 s of holding
            assert f_n == pytest.approx(8.0, rel=0.02)
        # one command per tick, numbered in sequence: the device never receives more than one per period
        # (+ 2 that the 1 ms USB frames may hold at either end of the span), and at least the 90 % of the
        # periods the servo must tick at all (it skips, and counts, periods it fell behind by more than one)
        commands, span = (seq1 - seq0) % 65536, t1 - t0
        assert 0.9 * span / 0.001 <= commands <= span / 0.001 + 2
        # the period's median is the configured one (the tail depends on the machine: `slipgrip bench`)
        assert np.median(np.diff(ticks)) == pytest.approx(0.001, abs=5e-5)
        assert len(ticks) >= 900
