"""The slip-avoidance disturbance experiment and the hinge experiment on the simulated plant (lockstep
firmware, friction and sensors): the closed loop against a frozen grasp force, the hinge against a rigid
grasp, a fall-out kept as a failed trial, the result/table/plot/log contract and bad input."""
import json
import math

import pytest

from slipgrip import recording
from slipgrip.experiments import hinge, load, paper_data, slip_avoidance
from slipgrip.experiments.step_response import AlignedPlants


@pytest.fixture(scope="module")
def plants():
    return AlignedPlants()


@pytest.mark.parametrize("disturbance", ["light_left", "light_drop"])
def test_slip_avoidance_moves_the_object_less_than_a_fixed_grasp_force(plants, disturbance):
    config = slip_avoidance.DisturbanceConfig(disturbances=(disturbance,), hold_s=1.5)
    closed, _ = slip_avoidance.run_trial(plants, "wood", 7, config)
    fixed, _ = slip_avoidance.run_trial(plants, "wood", 7, config, fixed_force=True)
    c, f = closed.phases[0], fixed.phases[0]
    print(f"{disturbance}: slip-avoidance x {c.dx_truth * 1e3:.2f} mm θ {math.degrees(c.dtheta_truth):.2f}° peak "
          f"{c.peak_force:.1f} N; fixed {f.force_before:.1f} N: x {f.dx_truth * 1e3:.1f} mm θ "
          f"{math.degrees(f.dtheta_truth):.1f}° in grasp {f.in_grasp}")
    assert closed.ok and fixed.ok and c.in_grasp
    assert c.peak_force > 2 * f.peak_force  # the closed loop squeezed harder, the fixed grasp did not
    moved = lambda p: abs(p.dx_truth) / 0.005 + abs(p.dtheta_truth) / math.radians(10)  # noqa: E731
    assert moved(c) < 0.5 * moved(f) or not f.in_grasp
    assert moved(c) < 2.0  # within 10 mm / 20°: still where it was held
    # the velocity sensors see the same slide as the plant
    assert c.dx_sensor == pytest.approx(c.dx_truth, abs=0.3 * abs(c.dx_truth) + 5e-4)


def test_run_checks_the_papers_statements_and_writes_table_plot_and_logs(tmp_path):
    quicker = slip_avoidance.DisturbanceConfig(settle_s=0.5, hold_s=1.2, rest_s=1.0)
    result = slip_avoidance.run(["wood"], trials=1, seed=3, log_dir=tmp_path, config=quicker)
    json.dumps(result)
    summary = result["summary"]["wood"]
    assert summary["failed"] == 0
    assert set(summary["claims"]) == set(paper_data.SLIP_AVOIDANCE["claims"])
    assert all(c["checked"] == 1 for c in summary["claims"].values())
    assert [k for k, c in summary["claims"].items() if c["true"] != 1] == []
    assert result["fixed"][0]["fixed_force"] and result["fixed"][0]["claims"]["slip_prevented"] is False
    table = slip_avoidance.format_table(result)
    assert "| disturbance | peak f_n |" in table and "727 g on the corner" in table
    assert paper_data.SLIP_AVOIDANCE["claims"]["corner_maximum"]["text"] in table
    pngs = slip_avoidance.plot(result, tmp_path / "plots")
    assert [p.name for p in pngs] == ["slip_avoidance_wood.png"] and pngs[0].stat().st_size > 10_000
    log = recording.read(tmp_path / "slip-avoidance_wood_00.mcap")
    assert {"/grasp", "/truth", "/events", "/experiment"} <= set(log)
    assert len(log["/grasp"]) == len(log["/truth"])
    assert [m["phase"] for m in log["/experiment"] if m["edge"] == "start"] == list(slip_avoidance.DISTURBANCES)
    assert recording.metadata(tmp_path / "slip-avoidance_wood_00.mcap")["object"] == "wood"
    assert (tmp_path / "slip-avoidance_wood_fixed.mcap").exists()


def test_hinge_keeps_the_object_hanging_a_rigid_grasp_turns_it_with_the_wrist(plants, tmp_path):
    paper = paper_data.HINGE["objects"]["wood"]
    result = hinge.run(["wood"], trials=1, seed=1)
    (trial,) = result["trials"]
    trace = result["traces"]["wood"]
    rigid, _ = hinge.run_trial(plants, "wood", 1002, hinge.HingeTrialConfig(mode="hold"))
    print(f"hinge: change {math.degrees(trial['change']):+.2f}°, slip {trial['slip'] * 1e3:.1f} mm; "
          f"slip-avoidance {math.degrees(rigid.change):+.2f}°")
    assert trial["ok"] and rigid.ok
    assert abs(trial["start_angle"]) < math.radians(0.5)  # hung vertically before the rotation
    assert abs(trace["wrist"][-1] - trace["wrist"][0]) == pytest.approx(math.radians(60), abs=1e-3)
    assert abs(trial["change"]) <= paper["mean"] + 2 * paper["std"]
    assert hinge.within_paper_range(result["summary"]["wood"])
    assert abs(rigid.change) > math.radians(50)
    table = hinge.format_table(result)
    assert table.splitlines()[2].startswith("| object | CoG below grasp, mm | change ours, deg | change paper, deg")
    assert "| wood | 60.0 |" in table and "| 4.8 ± 1.5 |" in table
    assert [p.name for p in hinge.plot(result, tmp_path)] == ["hinge.png"]


def test_a_fall_out_is_a_failed_trial_with_its_reason(monkeypatch, tmp_path):
    import slipgrip.session as session

    class LettingGo(session.Hinge):
        """A hinge law that asks for almost no force (0.1 N whatever the load): the object slides out."""

        def __init__(self, contact, config=None, initial=0.0):
            super().__init__(contact, session.HingeConfig(gamma_h=1e-6, k_p_h=0.0, f_n_min=0.1, alpha=0.0), 0.1)

    monkeypatch.setattr(session, "Hinge", LettingGo)
    result = hinge.run(["case"], trials=1, log_dir=tmp_path)
    (trial,) = result["trials"]
    assert not trial["ok"] and "fell out of the grasp" in trial["reason"] and "hinge mode" in trial["reason"]
    entry = result["summary"]["case"]
    assert entry["failed"] == 1 and entry["failed_reasons"] == [trial["reason"]]
    assert math.isnan(entry["change"]["mean"])
    table = hinge.format_table(result)
    assert "Failed trials:" in table and trial["reason"] in table
    assert (tmp_path / "hinge_case_00.mcap").exists()
    json.dumps(result)


def test_registered_with_the_experiment_contract():
    for name, module in (("slip-avoidance", slip_avoidance), ("hinge", hinge)):
        m = load(name)
        assert m is module and m.ITEM_KIND == "object" and set(m.QUICK["items"]) <= set(m.ITEMS)
        assert m.ITEMS == tuple(paper_data.CONTACT_USED)


def test_bad_input_is_refused_with_what_is_allowed():
    with pytest.raises(ValueError, match=r"hold_s = -1.0 \(must be finite and > 0\)"):
        slip_avoidance.DisturbanceConfig(hold_s=-1.0)
    with pytest.raises(ValueError, match="paper's order"):
        slip_avoidance.DisturbanceConfig(disturbances=("push", "light_top"))
    with pytest.raises(ValueError, match="selection of light_top"):
        slip_avoidance.DisturbanceConfig(disturbances=("shake",))
    with pytest.raises(ValueError, match="unknown object.*'sponge'.*objects: cardboard, case, plastic, wood"):
        slip_avoidance.run(["sponge"], trials=1)
    with pytest.raises(ValueError, match="trials must be an integer"):
        hinge.run(["wood"], trials=0)
    with pytest.raises(ValueError, match=r"mode = 'spin' \(must be one of hinge, hold\)"):
        hinge.HingeTrialConfig(mode="spin")
    with pytest.raises(ValueError, match=r"rotation = 4.0 \(must be in \(0, π\] rad\)"):
        hinge.HingeTrialConfig(rotation=4.0)
