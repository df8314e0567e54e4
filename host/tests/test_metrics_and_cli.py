"""Step metrics against the analytic first-order response, and the CLI entry points."""
import json
import math
import re

import numpy as np
import pytest
from conftest import check_finger_mu_c
from hypothesis import given
from hypothesis import strategies as st

from slipgrip.cli import main
from slipgrip.metrics import step_metrics


@given(st.floats(0.002, 0.2), st.floats(1.0, 30.0))
def test_first_order_step_has_analytic_metrics(tau, y0):
    t = np.linspace(0.0, 12 * tau, 20001)
    y1 = y0 + 20.0
    y = y1 + (y0 - y1) * np.exp(-t / tau)
    m = step_metrics(t, y, y0, y1)
    dt = t[1]
    assert m.t_r == pytest.approx(tau * math.log(9.0), abs=2 * dt)
    assert m.t_50 == pytest.approx(tau * math.log(2.0), abs=2 * dt)
    assert m.m_p == 0.0
    # leaves the ±2 % band of y1 for the last time when |y − y1| = 0.02 y1
    assert m.t_s == pytest.approx(tau * math.log(20.0 / (0.02 * y1)), abs=2 * dt)


def test_overshoot_and_never_settling():
    t = np.linspace(0, 1, 1001)
    y = 25 + 2.0 * np.exp(-5 * t) * np.sin(40 * t) - 20 * np.exp(-40 * t)
    assert step_metrics(t, y, 5.0, 25.0).m_p > 0.5
    assert math.isnan(step_metrics(t, np.full_like(t, 5.0), 5.0, 25.0).t_s)
    with pytest.raises(ValueError, match="same length"):
        step_metrics(t, y[:-1], 5.0, 25.0)


#: "budget NAME: VALUE <= LIMIT OK" / "goal NAME: VALUE >= LIMIT MISSED (...)", as the bench prints them
VERDICT = re.compile(r"^(budget|goal) (\S+): (-?[0-9.]+) (<=|>=) ([0-9.]+) (OK|EXCEEDED|MISSED)\b")


def test_bench_quick_writes_flat_json_and_fails_exactly_on_an_exceeded_budget(tmp_path, capsys):
    """The bench's exit status is its budgets' verdict and nothing else: 1 exactly when a budget line says
    EXCEEDED (speed goals are the bench's business, so their numbers are not asserted here; whether the bench
    reports them truthfully is). Every verdict agrees with the value written to the JSON and its limit."""
    path = tmp_path / "bench.json"
    rc = main(["bench", "--quick", "--no-instructions", "--json", str(path)])
    out = capsys.readouterr().out
    data = json.loads(path.read_text())
    verdicts = [m.groups() for m in map(VERDICT.match, out.splitlines()) if m]
    budgets = {name for kind, name, *_ in verdicts if kind == "budget"}
    # the three budgets of a run without instruction counts, each once; the loop jitter goals at both rates
    assert sorted(budgets) == ["fw.velsense.period_error_p99_ms", "sim.closed_loop_realtime_factor",
                               "sim.plant_realtime_factor"], out
    assert len([v for v in verdicts if v[0] == "budget"]) == 3
    assert {name for kind, name, *_ in verdicts if kind == "goal"} >= {"loop.jitter_p99_us_500hz",
                                                                      "loop.jitter_p99_us_1khz"}, out
    for kind, name, printed, op, limit, verdict in verdicts:
        value = data[name]
        decimals = len(printed.partition(".")[2])
        assert abs(value - float(printed)) <= 0.5 * 10.0 ** -decimals, (name, value, printed)  # as printed
        within = value <= float(limit) if op == "<=" else value >= float(limit)
        assert verdict == ("OK" if within else "EXCEEDED" if kind == "budget" else "MISSED"), (name, value, verdict)
    exceeded = [name for kind, name, *_, verdict in verdicts if kind == "budget" and verdict == "EXCEEDED"]
    assert rc == (1 if exceeded else 0), (rc, exceeded, out)
    assert data["fw.velsense.period_error_p99_ms"] >= data["fw.velsense.period_error_median_ms"] >= 0
    for key in ["core.force_pi.ns_cffi", "core.force_pi.ns_c", "core.fusion.ns_cffi", "core.fusion.ns_c",
                "core.foc.ns_c", "core.foc.ns_cffi"]:
        assert isinstance(data[key], float) and data[key] > 0
    assert all(isinstance(v, (int, float)) for v in data.values())
    for rate in ("500hz", "1khz"):  # the real-time loop against the virtual plant in another process
        assert data[f"loop.jitter_max_us_{rate}"] >= data[f"loop.jitter_p99_us_{rate}"] >= \
            data[f"loop.jitter_p50_us_{rate}"] >= 0
    # the binding costs more than the C it calls
    assert data["core.force_pi.ns_cffi"] > data["core.force_pi.ns_c"]


@pytest.mark.parametrize("verdicts, rc", [((True, True, True), 0), ((True, False, True), 1), ((False, True, True), 1)])
def test_bench_exit_status_is_its_budgets_verdict(monkeypatch, tmp_path, capsys, verdicts, rc):
    """run_benchmarks with its parts replaced by fixed results: 1 when any budget failed, else 0."""
    from slipgrip import bench

    def part(name: str, ok: bool):
        return lambda *a, **k: ({name: 1.0}, [f"budget {name}: 1.0 <= 2.0 {'OK' if ok else 'EXCEEDED'}"], ok)
    monkeypatch.setattr(bench, "time_core", lambda quick: {"core.force_pi.ns_cffi": 2.0, "core.force_pi.ns_c": 1.0})
    monkeypatch.setattr(bench, "velsense_period", part("a", verdicts[0]))
    monkeypatch.setattr(bench, "simulation_speed", part("b", verdicts[1]))
    monkeypatch.setattr(bench, "loop_jitter", part("c", verdicts[2]))
    assert bench.run_benchmarks(str(tmp_path / "b.json"), quick=True, instructions=False) == rc
    assert json.loads((tmp_path / "b.json").read_text())["core.force_pi.cffi_overhead_ratio"] == 2.0


def test_unknown_command_is_refused(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_slide_command_on_the_simulator(capsys):
    """A condition of the paper's Tab. "Linear slippage" (plastic, 20 mm in 2 s: travelled 20.40 ± 0.92 mm,
    x − x̂ = 0.27 ± 1.05 mm over 10 trials): one trial of ours is one of the paper's within 3σ."""
    from slipgrip.experiments.paper_data import LINEAR_SLIP

    assert main(["slide", "--object", "plastic", "--distance", "20", "--duration", "2"]) == 0
    out = capsys.readouterr().out
    moved = float(out.split("object moved ")[1].split(" mm")[0]) * 1e-3  # the plant's truth
    sensed = float(out.split("velocity sensors ")[1].split(" mm")[0]) * 1e-3
    paper = LINEAR_SLIP["plastic"][(0.020, 2.0)]
    assert abs(moved - paper["x"][0]) <= 3 * paper["x"][1], moved
    assert abs(moved - sensed - paper["x_err"][0]) <= 3 * paper["x_err"][1], (moved, sensed)


@pytest.mark.parametrize("argv, words", [
    (["slide", "--distance", "-3"], "--distance must be in (0, 100] mm"),
    (["hold", "--object", "anvil"], "unknown object 'anvil'"),
    (["grasp", "--force", "80"], "--force must be in (0, 45] N"),
    (["rotate", "--angle", "400"], "--angle must be in (0, 180] degrees"),
])
def test_manipulation_commands_refuse_bad_input_before_moving(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_estimation_experiment_json(tmp_path, capsys):
    path = tmp_path / "est.json"
    assert main(["experiment", "estimation", "--object", "case", "--trials", "2", "--json", str(path)]) == 0
    data = json.loads(path.read_text())
    e = data["summary"]["case"]
    assert e["failed"] == 0
    check_finger_mu_c(e["finger1"]["mu_c"]["mean"], "case")  # against the plant's μ_c, not a number seen once
    assert e["finger1"]["mu_c"]["paper_mean"] == 0.511
    assert main(["experiment", "estimation", "--object", "sponge"]) == 2  # no estimate in the paper
