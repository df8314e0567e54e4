"""Acceptance tests of the whole system in real time: homing and opening range, sine tracking, the velocity
sensor on a rig stroke, the contact estimation and the slip controllers (virtual devices by default)."""
import math
import threading
import time

import numpy as np
import pytest

from conftest import need
from slipgrip.demo import run_sequence
from slipgrip.devices import open_device
from slipgrip.metrics import sine_fit
from slipgrip.session import Gripper, SessionConfig
from slipgrip.experiments.paper_data import ESTIMATION


def test_homing_finds_the_opening_range(hardware, measure):
    """Both end stops at low voltage; the range found must be the gripper's stroke (2 × 27.5 mm per motor
    revolution, ≈ 80 mm fully open)."""
    if hardware["virtual"] is not None:
        from slipgrip.sim.virtual import VirtualDevice  # the plant's fingers hold the object: use empty ones

        board = VirtualDevice("gripper")
        url = f"serial://{board.port}"
    elif not hardware["homing"]:
        pytest.skip("needs --homing (the fingers empty and free to run end stop to end stop)")
    else:
        board, url = None, hardware["gripper"]
    try:
        with open_device(url, "gripper") as g:
            g.wait_state("idle", timeout=6.0)
            t0 = time.monotonic()
            g.home()
            g.wait_state("homing", timeout=1.0)
            done = g.wait_state("idle", timeout=30.0)
            seconds = time.monotonic() - t0
            opening_range = g.get("homed_range")
            measure(homing_s=round(seconds, 2), range_mm=round(opening_range * 1e3, 2), detail=int(done.detail))
            assert done.flags & 2 and not done.flags & 128  # HOMED, not HOMING_FAILED
            assert 0.06 <= opening_range <= 0.10
            assert done.opening == pytest.approx(0.0, abs=0.002)  # homing ends closed, the opening zeroed there
    finally:
        if board is not None:
            board.close()


def test_sine_tracking(hardware, measure):
    """A 4 Hz, ±5 N sinusoid around 15 N in real time at 500 Hz (the host servo's C loop; the reference set
    from Python every ~2 ms and logged per tick as the servo used it): gain and phase from a least-squares
    fit of f_n against that reference."""
    need(hardware, "ft", 2)
    freq = 4.0
    with Gripper.open(hardware["gripper"], hardware["ft"], config=SessionConfig(on_exit="release")) as g:
        g.rt.gripper.wait_state("idle", timeout=6.0)
        g.command_force(15.0)
        g.run(1.5)
        t_start = g.rt.now()
        first = len(g.state.log)
        while (now := g.rt.now()) - t_start < 2.25:
            g.command_force(15.0 + 5.0 * math.sin(2 * math.pi * freq * (now - t_start)))
            g.run(0.002)
        rows = [r for r in g.state.log[first:] if r[0] - t_start > 0.25]  # past the transient
    t = np.array([r[0] for r in rows]) - t_start
    f_d_log, f_log = np.array([r[2] for r in rows]), np.array([r[3] for r in rows])
    whole = int((t[-1] - t[0]) * freq) / freq
    keep = t <= t[0] + whole
    ref = sine_fit(t[keep], f_d_log[keep], freq)
    out = sine_fit(t[keep], f_log[keep], freq)
    gain_db = 20 * math.log10(out.amplitude / ref.amplitude)
    lag = math.degrees((ref.phase - out.phase + math.pi) % (2 * math.pi) - math.pi)
    measure(frequency_hz=freq, gain_db=round(gain_db, 2), phase_lag_deg=round(lag, 1), rms_N=round(out.rms, 3),
            ref_amplitude_N=round(ref.amplitude, 3))
    assert ref.amplitude == pytest.approx(5.0, rel=0.05)  # the reference reached the servo as sent
    assert abs(gain_db) < 3.0 and 0 <= lag < 60  # the lockstep Bode plot: ≈ +1 dB, −3° at 4 Hz


def test_velocity_sensor_against_a_rig_stroke(hardware, measure):
    """A 100 mm stroke along x in 2 s (minimum jerk): the integrated sensor velocity within 3 % of it."""
    if hardware["virtual"] is None:
        pytest.skip("needs a test rig; there is no rig driver here (`slipgrip experiment velsense-rig` "
                    "simulates the paper's rig)")
    from slipgrip._core import lib
    from slipgrip.control.trajectory import MinimumJerk
    from slipgrip.sim.virtual import VirtualDevice

    profile, stop = MinimumJerk(0.100, 2.0), threading.Event()
    with VirtualDevice("velsense") as rig:
        dev = open_device(f"serial://{rig.port}", "velsense")
        samples: list = []
        dev.link.add_listener(lambda t, m: samples.append(m) if m.name == "velsense_telemetry" else None)
        time.sleep(0.3)

        def move() -> None:
            t0 = time.monotonic()
            while not stop.wait(0.002):
                v = profile(time.monotonic() - t0)[1]
                rig.run_locked(lambda board: lib.sg_sim_velsense_set_velocity(board.c, v, 0.0, 0.0))

        mover = threading.Thread(target=move, daemon=True)
        first = len(samples)
        mover.start()
        time.sleep(2.5)
        stop.set()
        mover.join()
        dev.close()
    window = samples[first:]
    x = sum(m.v[0] * m.dt for m in window)
    measure(stroke_mm=100.0, integrated_mm=round(x * 1e3, 2), windows=len(window))
    assert x == pytest.approx(0.100, rel=0.03)
    assert all(m.valid_mask == 7 for m in window)


def _session(hardware) -> Gripper:
    need(hardware, "ft", 2)
    need(hardware, "velsense", 2)
    need(hardware, "robot")
    # an acceptance test ends with the object released (a failed run must not leave it squeezed for the next)
    g = Gripper.open(hardware["gripper"], hardware["ft"], hardware["velsense"], robot=hardware["robot"],
                     config=SessionConfig(on_exit="release"))
    if hardware["virtual"] is not None:
        g.rt.plant = hardware["virtual"].plant  # ground truth beside the sensors (the demo reports both)
    return g


def test_estimation_is_plausible(hardware, measure):
    """The paper's exploration on the object standing under the gripper: μ_c and r in a plausible range
    (and, on the virtual plant's case, within 15 % of the paper's mean μ_c)."""
    if hardware["virtual"] is not None:
        hardware["virtual"].place_object()  # earlier tests slid it through the grasp
    with _session(hardware) as g:
        g.bias_ft()
        g.grasp(5.0)
        c = g.estimate_contact()
        g.release()
    measure(mu_c=round(c.mu_c, 3), r_mm=round(c.r * 1e3, 2))
    assert 0.1 < c.mu_c < 1.2 and 0.001 < c.r < 0.015
    if hardware["virtual"] is not None:
        paper = np.mean([ESTIMATION["case"][k]["mean"][1] for k in (1, 2)])
        assert c.mu_c == pytest.approx(paper, rel=0.15)


def _demo_run(hardware) -> tuple[dict, list[str]]:
    if hardware["virtual"] is not None:
        hardware["virtual"].place_object()
    with _session(hardware) as g:
        result = run_sequence(g)
    return result, [e.text for e in g.state.events if e.kind == "fallback"]


def test_slide_and_rotation(hardware, measure):
    """The paper's demonstration in real time: lift, slide 30 mm, hinge, reorient, rotate 30°, hold. One run
    decides, on the virtual devices as on hardware (their boards and boxes run in C on their own clocks)."""
    result, fallbacks = _demo_run(hardware)
    stages = {s["name"]: s for s in result["stages"]}
    measure(stages=" ".join(f"{s['name']}:{'ok' if s['ok'] else 'FAIL'}" for s in result["stages"]),
            slide_measured_mm=round(stages.get("slide", {}).get("measured_distance", float("nan")) * 1e3, 1),
            slide_true_mm=round((stages.get("slide", {}).get("true_distance") or float("nan")) * 1e3, 1),
            rotate_measured_deg=round(math.degrees(stages.get("rotate", {}).get("measured_angle", float("nan"))), 1))
    assert result["success"], ([s for s in result["stages"] if not s["ok"]], fallbacks)
