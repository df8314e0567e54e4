"""The paper's final demonstration as `slipgrip demo`, and what leaving a session does: on_exit hold or
release, also after an exception or Ctrl-C, with the log closed intact; bad command lines refused."""
import json

import numpy as np
import pytest
from conftest import RT_MU_SPREAD, RT_R_SPREAD, check_contact_estimate
from demo_bounds import DemoBounds

from slipgrip import recording
from slipgrip.cli import main
from slipgrip.demo import DEMO_OBJECT, DemoPlan, run_sequence, simulated_session
from slipgrip.session import Gripper, SessionConfig

STAGES = ["grasp", "estimate", "lift", "slide", "hinge", "reorient", "rotate", "hold"]

#: the bounds (demo_bounds.py) for the demo's object
BOUNDS = DemoBounds.for_object(DEMO_OBJECT)


def test_demo_json_has_every_stage_in_si_units(tmp_path, capsys):
    path = tmp_path / "demo.json"
    assert main(["demo", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    result = json.loads(path.read_text())
    assert result["success"] is True
    assert [s["name"] for s in result["stages"]] == STAGES and all(s["ok"] for s in result["stages"])
    by = {s["name"]: s for s in result["stages"]}
    assert by["slide"]["target_distance"] == 0.030  # SI: metres
    BOUNDS.check(by)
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
    BOUNDS.check(by)  # the served plant's truth, read over its truth endpoint
    check_contact_estimate(by["estimate"]["mu_c"], by["estimate"]["r"], DEMO_OBJECT, RT_MU_SPREAD, RT_R_SPREAD)
    meta = recording.metadata(tmp_path / "demo1.mcap")
    assert meta["runtime"] == "realtime" and meta["gripper"] == sp.gripper
