"""The paper's final demonstration as `slipgrip demo`, and what leaving a session does: on_exit hold or
release, also after an exception or Ctrl-C, with the log closed intact; bad command lines refused."""
import json
import math

import numpy as np
import pytest
from conftest import LAW_LATE, RT_MU_SPREAD, RT_R_SPREAD, check_contact_estimate

from slipgrip import recording
from slipgrip.cli import main
from slipgrip.control.linear_slip import LinearSlipConfig
from slipgrip.control.rotational_slip import RotationalSlipConfig
from slipgrip.demo import DEMO_OBJECT, DemoPlan, run_sequence, simulated_session
from slipgrip.experiments.paper_data import STEP_RESPONSE
from slipgrip.session import Gripper, SessionConfig

STAGES = ["grasp", "estimate", "lift", "slide", "hinge", "reorient", "rotate", "hold"]

# What the demo's stages must achieve in the plant's truth, from the paper and the controllers' own rules.
PLAN = DemoPlan()
#: the velocity sensors' displacement error on the paper's rig: ≈ 2 % linear over 100 mm, < 1 % angular
SENSOR_LINEAR, SENSOR_ANGULAR = 0.02, 0.01
#: one velocity window (the boards' 120 Hz), s; the plastic's 10–90 % force rise time (Tab. step response)
WINDOW, RISE = 1 / 120, STEP_RESPONSE[DEMO_OBJECT]["t_r"][0]
# Slide: the controller stops once its sensors say target − tolerance, so the truth is at least that less
# the sensors' 2 %: 30 − 1 − 0.6 = 28.4 mm. Above: the paper's own accuracy on the plastic (Tab. linear
# slippage, 20 and 40 mm in 2 s, interpolated to 30 mm: x − target 0.73 ± 1.30 mm, x − x̂ 1.01 ± 1.34 mm),
# mean + 3σ: 34.6 mm, and the truth at most 5.0 mm beyond what the sensors counted (the stick-slip burst the
# hand-over to slip-avoidance catches), at least 2 % (0.6 mm) short of it.
SLIDE_MIN = PLAN.slide_distance - LinearSlipConfig().tolerance - SENSOR_LINEAR * PLAN.slide_distance
SLIDE_MAX = PLAN.slide_distance + 0.73e-3 + 3 * 1.30e-3
SLIDE_UNCOUNTED = 1.01e-3 + 3 * 1.34e-3
# Rotation: stops once the sensors say 30° − 1° (RotationalSlipConfig.tolerance): at least 29° less their
# 1 %. It runs at most at the trapezoid's peak rate, 30°/(0.75 · 3 s) = 13.3°/s, so after the sensors' 29° it
# turns at most for one more window (the last one counted), the rise time of the force loop and the period
# until the servo's next tick applies the law's force (conftest.LAW_LATE): 13.3°/s · (8.3 + 22.4 + 2 ms) =
# 0.44°, plus the sensors' 1 % of 29°: 29.73° < 30°: it never passes its target.
ROT_TOL = RotationalSlipConfig().tolerance
ROT_PEAK = PLAN.rotate_angle / (0.75 * PLAN.rotate_time)
ROT_MIN = (PLAN.rotate_angle - ROT_TOL) * (1 - SENSOR_ANGULAR)
ROT_UNCOUNTED = ROT_PEAK * (WINDOW + RISE + LAW_LATE) + SENSOR_ANGULAR * PLAN.rotate_angle
#: held objects (lift, reorient) stay put: slip-avoidance keeps a margin of γ_s = 2 over the load, so only the
#: bristles deflect (m g/(2 σ0 f_n) ≈ 1 µm, μ_s/(σ0 r) = 0.03° at breakaway). A slip at gravity's acceleration
#: passes 0.1 mm in 4.5 ms; 0.1° is 3 times the bristles' torsional range.
HELD_SLIP, HELD_TURN = 1e-4, math.radians(0.1)


def _check_demo_against_truth(by: dict) -> None:
    """Every stage's result in the plant's truth (SI units), with the bounds derived above."""
    for name, key in (("lift", "true_slip_distance"), ("slide", "true_distance"),
                      ("hinge", "true_object_turn_in_world"), ("reorient", "true_turn_in_grasp"),
                      ("rotate", "true_angle")):
        assert by[name][key] is not None, f"{name}: no ground truth beside the sensors"
    assert abs(by["lift"]["true_slip_distance"]) < HELD_SLIP
    slide = by["slide"]
    assert SLIDE_MIN <= slide["true_distance"] <= SLIDE_MAX
    assert -SENSOR_LINEAR * PLAN.slide_distance <= slide["true_distance"] - slide["measured_distance"] <= \
        SLIDE_UNCOUNTED
    # the hinge: the object keeps hanging (within the demo's 15°) while the wrist turns 45°, i.e. it turns
    # in the grasp by the rest
    hinge = by["hinge"]
    assert abs(hinge["true_object_turn_in_world"]) < PLAN.hinge_tolerance
    assert abs(hinge["true_turn_in_grasp"]) > PLAN.hinge_angle - PLAN.hinge_tolerance
    assert abs(by["reorient"]["true_turn_in_grasp"]) < HELD_TURN
    rotate = by["rotate"]
    assert ROT_MIN <= rotate["true_angle"] <= PLAN.rotate_angle
    assert -SENSOR_ANGULAR * PLAN.rotate_angle <= rotate["true_angle"] - rotate["measured_angle"] <= ROT_UNCOUNTED


def test_demo_json_has_every_stage_in_si_units(tmp_path, capsys):
    path = tmp_path / "demo.json"
    assert main(["demo", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    result = json.loads(path.read_text())
    assert result["success"] is True
    assert [s["name"] for s in result["stages"]] == STAGES and all(s["ok"] for s in result["stages"])
    by = {s["name"]: s for s in result["stages"]}
    assert by["slide"]["target_distance"] == 0.030  # SI: metres
    _check_demo_against_truth(by)
    check_contact_estimate(by["estimate"]["mu_c"], by["estimate"]["r"], DEMO_OBJECT)
    assert by["hold"]["force"] > 1.0
    assert "SUCCESS: 8/8 stages ok" in out and "ok   rotate" in out


def test_a_failing_stage_ends_the_demo_with_its_reason():
    # a slide tolerance of 0 cannot be met: the slide stage fails and the sequence stops there
    with simulated_session() as g:
        result = run_sequence(g, DemoPlan(slide_tolerance=0.0))
    assert result["success"] is False
    assert [s["name"] for s in result["stages"]] == ["grasp", "estimate", "lift", "slide"]
    assert result["stages"][-1]["ok"] is False


def _grasped_and_lifted(on_exit: str, log_path):
    g = Gripper.simulated("case", SessionConfig(on_exit=on_exit), log_path=log_path)
    g.grasp(5.0)
    g.estimate_contact()
    g.lift(0.05, 0.5)
    return g


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, RuntimeError])
def test_leaving_by_an_exception_holds_the_object_and_closes_the_log(tmp_path, interrupt):
    path = tmp_path / "hold.mcap"
    g = _grasped_and_lifted("hold", path)
    with pytest.raises(interrupt):
        with g:
            g.hold(0.2)
            # on_exit "hold": the last safe force, the slip-avoidance's demand when the session is left
            f_safe = max(g.f_d, g.config.f_min)
            raise interrupt("stop")
    plant = g.rt.plant
    closed_at = plant.time_us * 1e-6
    plant.run(400_000)  # the host is gone: the firmware's watchdog hold keeps the voltage within hold_v_max
    app = plant.c.board.app
    assert app.state == 4 and app.flags & 32  # SG_GRIPPER_WATCHDOG, SG_GRIPPER_FLAG_WD_HOLD
    assert 0 > app.applied_voltage >= -3.0  # closing, limited to hold_v_max (3 V)
    # the plant's truth: the held voltage keeps the grasp force (within the paper's ±2 % settling band) and
    # the object does not move (held, only the bristles' µm; a slip at g passes 0.1 mm in 4.5 ms)
    assert plant.c.f_n == pytest.approx(f_safe, rel=0.02)
    x = plant.object_pose[0]
    plant.run(300_000)
    assert abs(plant.object_pose[0] - x) < 1e-4
    log = recording.read(path)
    assert any(interrupt.__name__ in e["text"] and "holding" in e["text"] for e in log["/events"])
    # every tick recorded: one per 2 ms period of the plant's clock, none missing, up to the close (closing the
    # lockstep runtime runs one more period to hand the last bytes to the link, after the session's end)
    t = np.array([row["t"] for row in log["/grasp"]])
    assert np.diff(t) == pytest.approx(0.002, abs=1e-9)
    assert t[-1] == pytest.approx(closed_at - 0.002, abs=1e-9)
    assert log["/grasp"][-1]["mode"] == "exit-hold"


def test_leaving_with_release_opens_and_disarms(tmp_path):
    g = _grasped_and_lifted("release", tmp_path / "release.mcap")
    with g:
        g.hold(0.2)
    plant = g.rt.plant
    plant.run(300_000)
    assert plant.c.board.app.state == 2  # SG_GRIPPER_IDLE: disarmed, no voltage
    assert plant.c.board.app.applied_voltage == 0.0
    # the plant's truth: the pads are off the object (no penetration, no normal force)
    assert plant.c.f_n == 0.0 and plant.c.c_p < plant.c.contact0
    assert recording.read(tmp_path / "release.mcap")["/events"][-1]["text"].endswith("released")


def test_session_config_is_checked():
    with pytest.raises(ValueError, match="period must be 0.002"):
        SessionConfig(period=0.003)
    with pytest.raises(ValueError, match="on_exit must be"):
        SessionConfig(on_exit="drop")


def test_one_kilohertz_loop_in_lockstep():
    g = Gripper.simulated("case", SessionConfig(period=0.001))
    g.grasp(5.0)
    app, plant = g.rt.plant.c.board.app, g.rt.plant
    seq0, t0 = int(app.last_command_seq), plant.time_us
    g.run(0.3)
    # counted on the device: one command per 1 ms of plant time (the link's latency is constant in lockstep,
    # so as many are in flight at both ends)
    assert (int(app.last_command_seq) - seq0) % 65536 == round((plant.time_us - t0) / 1000) == 300
    t = np.array([row[0] for row in g.state.log[-200:]])
    assert np.diff(t) == pytest.approx(0.001, abs=1e-9)
    # the plant's true normal force within the paper's ±2 % settling band
    assert plant.c.f_n == pytest.approx(5.0, rel=0.02)


@pytest.mark.parametrize("argv, message", [
    (["demo", "--gripper", "serial:///dev/null"], "also needs --ft URL,URL, --velsense URL,URL, --robot URL"),
    (["slide", "--ft", "netft://10.0.0.1"], "also needs --gripper URL"),
    (["grasp", "--gripper", "serial:///x", "--ft", "netft://a", "--velsense", "serial:///a,serial:///b"],
     "--ft needs 2 comma-separated URLs"),
    (["slide", "--distance", "150"], "--distance must be in (0, 100] mm"),
    (["rotate", "--angle", "0"], "--angle must be in (0, 180] degrees"),
    (["hold", "--object", "brick"], "unknown object 'brick'; objects: sponge"),
    (["demo", "--object", "brick"], "unknown object 'brick'"),
    (["calibrate", "velsense", "--velsense", "serial:///x", "--speeds", "10", "20"], "--speeds needs at least 3"),
    (["experiment", "velsense-rig", "--object", "case"], "velsense-rig runs on surfaces: use --surface"),
    (["experiment", "hinge", "--object", "sponge"], "objects for hinge: cardboard, case, plastic, wood"),
])
def test_bad_command_lines_fail_before_anything_moves(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_log_command_summarises_and_exports(tmp_path, capsys):
    path = tmp_path / "grasp.mcap"
    assert main(["grasp", "--object", "wood", "--log", str(path)]) == 0
    assert main(["log", str(path), "--csv", str(tmp_path / "csv")]) == 0
    out = capsys.readouterr().out
    assert "object: wood" in out and "/grasp" in out
    header = (tmp_path / "csv" / "grasp.grasp.csv").read_text().splitlines()[0]
    assert header.startswith("t,mode,f_d,f_n,voltage,f_bar[0]")


def _served_demo(tmp_path, attempt: int):
    from slipgrip.sim.virtual import ServedPlant

    path = tmp_path / f"demo{attempt}.json"
    with ServedPlant() as sp:
        rc = main(["demo", "--gripper", sp.gripper, "--ft", ",".join(sp.ft), "--velsense", ",".join(sp.velsense),
                   "--robot", sp.robot, "--json", str(path), "--log", str(tmp_path / f"demo{attempt}.mcap")])
    return rc, json.loads(path.read_text()), sp


def test_demo_on_device_urls_against_the_served_plant(tmp_path, capsys):
    """`slipgrip demo` with every hardware option, against `slipgrip sim serve plant` in another process:
    the gripper and both velocity sensors over ptys, both Net F/T boxes over UDP and a simulated UR arm over
    RTDE — the path a user's hardware takes, in real time, the served plant's truth beside the sensors. One
    run decides."""
    rc, result, sp = _served_demo(tmp_path, 1)
    assert rc == 0 and result["success"], [s for s in result["stages"] if not s["ok"]]
    by = {s["name"]: s for s in result["stages"]}
    _check_demo_against_truth(by)  # the served plant's truth, read over its truth endpoint
    check_contact_estimate(by["estimate"]["mu_c"], by["estimate"]["r"], DEMO_OBJECT, RT_MU_SPREAD, RT_R_SPREAD)
    meta = recording.metadata(tmp_path / "demo1.mcap")
    assert meta["runtime"] == "realtime" and meta["gripper"] == sp.gripper
