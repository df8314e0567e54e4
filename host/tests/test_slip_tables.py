"""The slip experiments (linear-slip, rotational-slip, limits) in closed loop on the plant, one object and
condition each, through the Gripper session: achieved motion, the sensors' estimate, fall-outs, the tables,
logs and plots."""
import math

import numpy as np
import pytest

from slipgrip.experiments import EXPERIMENTS, limits, linear_slip, load, paper_data, rotational_slip
from slipgrip.experiments.slip_trials import TrialSetup, paper_contact
from slipgrip.experiments.step_response import AlignedPlants
from slipgrip.recording import read
from slipgrip.sim.surface import LIFT_OFF, CurvedSurface


@pytest.fixture(scope="module")
def plants():
    return AlignedPlants()


@pytest.fixture(scope="module")
def wood_slide(plants, tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    return linear_slip.run(["wood"], trials=1, conditions=((0.020, 2.0),), plants=plants, log_dir=logs), logs


def test_linear_slide_reaches_the_target_and_the_sensors_agree(wood_slide):
    result, _ = wood_slide
    (trial,) = result["trials"]
    assert trial["ok"], trial["reason"]
    # The controller hands over 1 mm short of the target (its tolerance) and the last stick-slip step may
    # overshoot by a few mm: the paper's own means for 20 mm lie in 19.4…23.5 mm. ±3 mm keeps that band.
    assert trial["x"] == pytest.approx(0.020, abs=0.003)
    # The velocity sensors integrate the same slip; the paper's |x − x̂| means are ≤ 1.3 mm except the case.
    assert abs(trial["x_err"]) < 0.002
    entry = result["summary"]["wood"]["20 mm in 2 s"]
    assert entry["x"]["paper_mean"] == pytest.approx(20.19e-3)
    assert entry["failed"] == 0 and entry["x"]["n"] == 1


def test_linear_table_is_markdown_beside_the_paper(wood_slide):
    text = linear_slip.format_table(wood_slide[0])
    lines = text.splitlines()
    assert lines[0].startswith("| object (target) |") and set(lines[1]) <= set("|-: ")
    row = next(line for line in lines if line.startswith("| wood (20 mm)"))
    assert "20.19 ± 0.71" in row and "0.42 ± 0.65" in row   # the paper's cells for 2 s
    assert row.rstrip().endswith("0/1 |")


def test_each_trial_writes_a_log_with_the_session_and_the_truth(wood_slide):
    result, logs = wood_slide
    (trial,) = result["trials"]
    data = read(trial["log"])
    assert {"/grasp", "/truth", "/experiment"} <= set(data)
    phases = [m["phase"] for m in data["/experiment"]]
    assert phases == ["slide", "hold"]
    t_slide = data["/experiment"][0]["t"]
    modes = {m["mode"] for m in data["/grasp"] if m["t"] > t_slide}
    assert {"slide", "hold"} <= modes
    truth = data["/truth"]
    start = next(m for m in truth if m["t"] >= t_slide)
    moved = math.hypot(truth[-1]["x"] - start["x"], truth[-1]["y"] - start["y"])
    assert moved == pytest.approx(trial["x"], abs=2e-4)   # the log's truth is the table's x


def test_plots_are_written(wood_slide, tmp_path):
    paths = linear_slip.plot(wood_slide[0], tmp_path)
    assert [p.name for p in paths] == ["linear_slip_wood.png"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trace = wood_slide[0]["traces"][0]
    assert trace["reference"][-1] == pytest.approx(0.020)
    # the sensors' integral over the whole trace (slide, then the hold) against the plant's truth at its end
    assert trace["estimate"][-1] == pytest.approx(trace["truth"][-1], abs=1e-3)


def test_a_fall_out_is_a_failed_trial_with_its_reason(plants):
    # 80 mm is beyond the plastic object's half-length (70 mm): the pads leave its footprint and it drops
    result = linear_slip.run(["plastic"], trials=1, conditions=((0.080, 2.0),), plants=plants)
    (trial,) = result["trials"]
    assert not trial["ok"]
    assert "fell out of the grasp" in trial["reason"]
    assert math.isnan(trial["x"])
    entry = result["summary"]["plastic"]["80 mm in 2 s"]
    assert entry["failed"] == 1 and entry["x"]["n"] == 0 and entry["reasons"] == [trial["reason"]]
    text = linear_slip.format_table(result)
    assert "1/1" in text and "Failures: fell out of the grasp" in text


def test_rotation_turns_the_commanded_angle_from_the_stated_start(plants):
    result = rotational_slip.run(["case"], trials=1, conditions=((15.0, 45.0, 2.0),), plants=plants)
    (trial,) = result["trials"]
    assert trial["ok"], trial["reason"]
    # the wrist tilt sets the start: slip-avoidance holds the object while the arm turns
    assert math.degrees(trial["start_off_vertical"]) == pytest.approx(15.0, abs=1.0)
    # hand-over within 1° of the target by the sensors; the object can still turn a little during the hold
    # and sensor/truth differ by the chips' error. The paper's means are 48.7…58.9° (its sensors left the
    # object, which ours do not): ±6° is the band of a controller that reaches its target.
    assert math.degrees(trial["theta"]) == pytest.approx(45.0, abs=6.0)
    assert abs(math.degrees(trial["theta_err"])) < 3.0
    text = rotational_slip.format_table(result)
    row = next(line for line in text.splitlines() if line.startswith("| case (45° from 15°)"))
    assert "50.0 ± 6.4" in row and "3.7 ± 6.2" in row


def test_the_fastest_slide_takes_longer_than_commanded(plants):
    result = limits.run(["plastic"], trials=1, durations=(0.1,), radii=(), plants=plants)
    (trial,) = result["trials"]
    assert trial["ok"], trial["reason"]
    # 20 mm in 0.1 s asks for 10.7 m/s², more than gravity gives: the object lags, the controller stops the
    # overshooting velocity, releases again and finishes after the trajectory time (paper: 0.17 s). More than
    # one velocity window (8.3 ms) past T, so a controller that merely gives up at T does not pass.
    assert trial["t_slide"] > 0.12
    assert trial["x"] == pytest.approx(0.020, abs=0.003)
    entry = result["summary"]["plastic"]["duration"]["0.1 s"]
    assert entry["t"]["paper"] == 0.17
    text = limits.format_table(result)
    assert "| 0.1 s |" in text and "curved surfaces" not in text   # no radii run: no empty half-table


def test_a_curved_surface_lifts_the_off_axis_chips_and_is_logged_as_a_condition(plants, tmp_path):
    result = limits.run(["plastic"], trials=1, durations=(), radii=(0.050,), plants=plants, log_dir=tmp_path)
    (trial,) = result["trials"]
    assert trial["condition"] == "R = 50 mm" and trial["log"].endswith("limits_plastic_R50mm_0.mcap")
    entry = result["summary"]["plastic"]["radius"]["50 mm"]
    assert entry["fail_rate"]["paper"] == 1.0
    # two chips of each sensor lose the surface (0.76 mm > 0.6 mm): the estimate is low, so the object
    # travels farther than the sensors say
    assert trial["ok"] and trial["x"] > trial["x_hat"] + 0.003
    assert CurvedSurface(0.05).gap(0.010 * math.sin(math.radians(60))) > LIFT_OFF > CurvedSurface(0.1).gap(0.00866)


def test_bad_input_names_what_is_allowed():
    with pytest.raises(ValueError, match="cardboard, case, plastic, wood"):
        linear_slip.run(["sponge"], trials=1)
    with pytest.raises(ValueError, match="cardboard, case, plastic"):
        rotational_slip.run(["wood"], trials=1)
    with pytest.raises(ValueError, match="plastic only"):
        limits.run(["case"], trials=1)
    with pytest.raises(ValueError, match="trials must be an integer ≥ 1"):
        linear_slip.run(["wood"], trials=0)
    with pytest.raises(ValueError, match="radius"):
        CurvedSurface(-0.1)
    with pytest.raises(ValueError, match="axis"):
        CurvedSurface(0.1, axis=2)
    with pytest.raises(ValueError, match="contact"):
        TrialSetup(contact="guess")
    with pytest.raises(ValueError, match="unknown object"):
        paper_contact("brick")


def test_registered_with_the_paper_tables():
    for name, module in (("linear-slip", linear_slip), ("rotational-slip", rotational_slip), ("limits", limits)):
        assert name in EXPERIMENTS and load(name) is module
        assert module.ITEM_KIND == "object" and set(module.QUICK["items"]) <= set(module.ITEMS)
    assert set(paper_data.LINEAR_SLIP) == set(linear_slip.ITEMS)
    assert all(set(v) == set(linear_slip.CONDITIONS) for v in paper_data.LINEAR_SLIP.values())
    assert all(set(v) == set(rotational_slip.CONDITIONS) for v in paper_data.ROTATIONAL_SLIP.values())
    assert set(paper_data.LIMITS["duration"]) == set(limits.DURATIONS)
    assert set(paper_data.LIMITS["radius"]) == set(limits.RADII)
    # the paper's controllers used Tab. object_est_last, averaged over the two sensors
    c = paper_contact("case")
    assert (c.mu_c, c.r) == pytest.approx((np.mean([0.538, 0.467]), np.mean([5.72e-3, 3.41e-3])))
