"""Acceptance tests of the whole system in real time: homing and opening range, sine tracking, the velocity
sensor on a rig stroke, the contact estimation and the slip controllers (virtual devices by default)."""
import math
import pathlib
import sys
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

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "host" / "tests"))
from contact_bounds import RT_MU_SPREAD, RT_R_SPREAD, check_contact_estimate  # noqa: E402 - shared bands
from demo_bounds import DemoBounds  # noqa: E402 - the demo's truth bounds, shared with the host tests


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


def _force_loop_response(freq: float, drive, grasp, tau_cmd: float, tau_ft: float, friction: bool = True,
                         amplitude: float = 5.0) -> tuple[float, float]:
    """Phase lag (deg, > 0: the force lags) and gain (dB) of the measured grasp force against the desired one
    at `freq` Hz, from the linearised loop (η = 1: the error of a ±5 N sine, ≈ 0.7 N, changes by ≈ 0.035 N
    per 2 ms sample, plus 0.03 N of F/T noise, so γΔe² ≈ 0.01):

      C(z) = k_P + k_I·T·z/(z − 1)               force PI, paper gains k_P 2, k_I 100, T = 2 ms, with the
      f_c = f_d + C·(f_d − f_meas)              feed-forward of f_d (paper Eq. of f_c), V = −f_c/k_f
      M ẍ_m = k_f V − c ẋ_m − F_l                the drive per finger: M = J/(2 r_eff²), c = (k_t k_e/R + b)/(2 r_eff²),
      F_l = Z_l (x_m − x_p),  m2 ẍ_p = F_l − f_n    k_e = k_t/1.5 (amplitude-invariant dq), r_eff = 27.5 mm/2π;
      f_n = Z_o x_p                              finger flexion Z_l = k1 + s d1, object Z_o = k2 + s d2 (two-mass model)
      f_meas = e^{−s τ_ft} f_n, command delayed by e^{−s τ_cmd}

    and the drive's Coulomb torque through its describing function (the damping that dissipates the same energy
    per cycle: c_eq = 4F_c/(π ω X_m), F_c = coulomb/(2 r_eff), X_m the drive's amplitude), iterated to a fixed
    point. `drive` is an sg_sim_motor_config_t, `grasp` a GraspPlantConfig."""
    w = 2 * math.pi * freq
    s, T = 1j * w, 0.002
    z = np.exp(s * T)
    r_eff = drive.travel_per_rev / (2 * math.pi)
    k_e = drive.torque_constant / 1.5
    m_drive = drive.inertia / (2 * r_eff**2)
    c_drive = (drive.torque_constant * k_e / drive.resistance + drive.viscous) / (2 * r_eff**2)
    z_l, z_o = grasp.k1 + s * grasp.d1, grasp.k2 + s * grasp.d2
    pad = z_l / (grasp.m2 * s**2 + z_l + z_o)  # x_p / x_m
    pi = 2.0 + 100.0 * T * z / (z - 1)
    meas = np.exp(-s * tau_ft)

    def closed(c_eq: float):
        plant = z_o * pad / (m_drive * s**2 + (c_drive + c_eq) * s + z_l * (1 - pad)) * np.exp(-s * tau_cmd)
        f_n = plant * (1 + pi) / (1 + plant * pi * meas)  # true force per desired force
        return f_n, meas * f_n

    c_eq = 0.0
    for _ in range(100 if friction else 0):
        f_n, _ = closed(c_eq)
        x_m = abs(amplitude * f_n / (z_o * pad))
        c_eq = 4 * (drive.coulomb / (2 * r_eff)) / (math.pi * w * x_m)
    response = closed(c_eq)[1]
    return -math.degrees(np.angle(response)), 20 * math.log10(abs(response))


def test_sine_tracking(hardware, measure):
    """A 4 Hz, ±5 N sinusoid around 15 N on the case in real time at 500 Hz (the host servo's C loop computes
    the reference at every tick's deadline and logs it as used): gain and phase from a least-squares fit of f_n
    against that reference, bounded by the loop's linearised model. (A reference set from Python every 2 ms
    was a staircase whenever Python ran late: holds of 20–126 ms were seen on a loaded machine, and the
    force PI's η = γΔe² + 1 answers a staircase differently from a sine.)"""
    need(hardware, "ft", 2)
    freq = 4.0
    with Gripper.open(hardware["gripper"], hardware["ft"], config=SessionConfig(on_exit="release")) as g:
        g.rt.gripper.wait_state("idle", timeout=6.0)
        g.command_force(15.0)
        g.run(1.5)
        first = len(g.state.log)
        t_start = g.command_force(15.0, amplitude=5.0, frequency=freq)
        g.run(2.25)
        rows = [r for r in g.state.log[first:] if r[0] - t_start > 0.25]  # past the transient
        ft_age = np.array(g.tick_ft_age[first:])
    t = np.array([r[0] for r in rows]) - t_start
    f_d_log, f_log = np.array([r[2] for r in rows]), np.array([r[3] for r in rows])
    whole = int((t[-1] - t[0]) * freq) / freq
    keep = t <= t[0] + whole
    ref = sine_fit(t[keep], f_d_log[keep], freq)
    out = sine_fit(t[keep], f_log[keep], freq)
    gain_db = 20 * math.log10(out.amplitude / ref.amplitude)
    lag = math.degrees((ref.phase - out.phase + math.pi) % (2 * math.pi) - math.pi)
    # The expected response (see _force_loop_response) for the drive and the case's grasp stiffness: the
    # virtual plant's own (its truth), on hardware the identified ones of docs/plant_calibration.md.
    from slipgrip._core import ffi, lib
    from slipgrip.sim.objects import GRASP_OBJECTS
    from slipgrip.sim.plant import DRIVE, STALL_TORQUE_PER_VOLT

    vp = hardware["virtual"]
    if vp is not None:
        drive, grasp = vp.plant.c.board.motor.cfg, vp.plant.config
    else:
        drive, grasp = ffi.new("sg_sim_motor_config_t *"), GRASP_OBJECTS["case"]
        lib.sg_sim_motor_default_config(drive)
        for key, value in DRIVE.items():
            setattr(drive, key, value)
        drive.torque_constant = STALL_TORQUE_PER_VOLT * DRIVE["resistance"]
    # Delays. Command: each command is held for the 2 ms period (mean delay T/2 = 1 ms), then transport ≥ 0;
    # at most one USB full-speed frame (1 ms) + 0.1 ms jitter on the virtual ptys + one 50 µs firmware loop, or
    # the 1.659 ms identified on the paper's setup, whichever is longer, + one period for a tick running late
    # (the servo counts a tick late only beyond that). Measurement: the newest record at a tick is 0…1 ms old
    # (1 kHz record grid) + the box's latency (0.754 ms identified) + 0.1 ms of UDP on loopback.
    t_min = (0.001, 0.0)
    t_max = (0.001 + max(0.00115, 0.001659) + 0.002, 0.001 + 0.000754 + 0.0001)
    # Lower bound: no Coulomb friction (its describing function only adds damping, i.e. lag and gain) and the
    # shortest delays. Upper: friction and the longest delays, plus the friction's modelled share once more for
    # what a describing function leaves out (the drive sticking at each reversal). The fit: F/T noise 0.03 N per
    # sensor (0.021 N for their mean) over ≈ 1000 ticks: phase σ = 0.021/(5·√500) rad = 0.011°, gain σ 0.0016 dB;
    # the margins are ≥ 3σ.
    lag_lo, gain_lo = _force_loop_response(freq, drive, grasp, *t_min, friction=False)
    lag_fr, gain_fr = _force_loop_response(freq, drive, grasp, *t_min)
    lag_hi, gain_hi = _force_loop_response(freq, drive, grasp, *t_max)
    lag_hi, gain_hi = lag_hi + (lag_fr - lag_lo), gain_hi + (gain_fr - gain_lo)
    measure(frequency_hz=freq, gain_db=round(gain_db, 2), phase_lag_deg=round(lag, 2), rms_N=round(out.rms, 3),
            mean_N=round(out.offset, 2),
            ft_age_ms=(round(float(ft_age.mean()) * 1e3, 2), round(float(ft_age.max()) * 1e3, 2)),
            ref_amplitude_N=round(ref.amplitude, 3), expected_lag_deg=(round(lag_lo, 2), round(lag_hi, 2)),
            expected_gain_db=(round(gain_lo, 2), round(gain_hi, 2)))
    assert ref.amplitude == pytest.approx(5.0, rel=1e-3)  # the servo's reference, as asked
    assert lag_lo - 0.05 <= lag <= lag_hi + 0.05
    assert gain_lo - 0.01 <= gain_db <= gain_hi + 0.01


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
    """The paper's exploration on the object standing under the gripper. On the virtual devices the estimate
    is judged against the plant's contact of the case with the host tests' real-time bands (contact_bounds.py:
    each within 4 spreads of the estimation's known biases); on hardware, with no truth beside it, only a
    plausible range (μ_c 0.1–1.2 and r 1–15 mm; the paper measured 0.36–0.54 and 3.9–7.9 mm) and the
    paper's mean μ_c of the case within 15 %."""
    if hardware["virtual"] is not None:
        hardware["virtual"].place_object()  # earlier tests slid it through the grasp
    with _session(hardware) as g:
        g.bias_ft()
        g.grasp(5.0)
        c = g.estimate_contact()
        g.release()
    measure(mu_c=round(c.mu_c, 3), r_mm=round(c.r * 1e3, 2))
    if hardware["virtual"] is not None:
        check_contact_estimate(c.mu_c, c.r, "case", RT_MU_SPREAD, RT_R_SPREAD)
    else:
        assert 0.1 < c.mu_c < 1.2 and 0.001 < c.r < 0.015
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
    decides, on the virtual devices as on hardware (their boards and boxes run in C on their own clocks). On the
    virtual devices every stage is judged by the plant's truth with the bounds the host tests derive
    (demo_bounds.py, for the case the virtual plant holds); on hardware there is no truth beside the sensors,
    so only the demo's own checks decide (its sensors against its targets): measure the object there."""
    result, fallbacks = _demo_run(hardware)
    stages = {s["name"]: s for s in result["stages"]}
    measure(stages=" ".join(f"{s['name']}:{'ok' if s['ok'] else 'FAIL'}" for s in result["stages"]),
            slide_measured_mm=round(stages.get("slide", {}).get("measured_distance", float("nan")) * 1e3, 1),
            slide_true_mm=round((stages.get("slide", {}).get("true_distance") or float("nan")) * 1e3, 1),
            rotate_measured_deg=round(math.degrees(stages.get("rotate", {}).get("measured_angle", float("nan"))), 1))
    assert result["success"], ([s for s in result["stages"] if not s["ok"]], fallbacks)
    if hardware["virtual"] is not None:
        DemoBounds.for_object("case").check(stages)
