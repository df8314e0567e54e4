"""Slip-avoidance under disturbances (paper Sec. "Slip-Avoidance", Figs. "Disturbances to test the
slip-avoidance controller" and "Forces and tangential velocity from the slip-avoidance controller"): grasp
the object on the table at 5 N, estimate its contact (Alg. 1, 2), lift it 50 mm and hold it with
slip-avoidance (Tab. "Slip-aware control parameters"), then, in the paper's order:

1. the 141 g weight placed on top, 2.–3. on either side of the top face (a torque disturbance),
4. the 727 g weight on top, 5. on the corner, 6. a manual push (a half-sine force pulse on the object),
7. the 141 g weight dropped onto the top from `drop_height` (an inelastic impact at √(2 g h)).

Placed weights stay `hold_s` and are lifted off again (`rest_s` to recover); the dropped one stays. Each
disturbance is scored from the session's log (measured grasp force, the velocity sensors' slip) and the
plant's truth (PlantProbe): peak and held grasp force, the object's displacement x along the fingers and its
rotation θ over the disturbance, and whether it stayed in the grasp. The paper shows traces only, so its
statements are stored as data (`paper_data.SLIP_AVOIDANCE`) and checked here as booleans with thresholds of
ours (`claims`). The same sequence with the grasp force frozen at the holding force of the lift
(`fixed_force=True`) is the open-loop comparison.

Geometry (object frame {O}, x_O along the fingers, away from the palm, i.e. down while the wrist is level):
the top face is at x_O = −h/2; a weight "on the side" or "on the corner" sits `edge_inset` in from the end
of the top face, y_O = ±(w/2 − edge_inset). The plant is planar (the pad plane), so the corner's offset
along the grasp axis (across d) is not represented: in the plant the corner is the side at full lever.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from dataclasses import dataclass, field

import numpy as np

from slipgrip.devices.robot import G
from slipgrip.experiments import check_run, paper_data
from slipgrip.experiments.plant_probe import Push, PlantProbe
from slipgrip.experiments.step_response import AlignedPlants
from slipgrip.experiments.trial_log import write_trial_log

ITEMS = ("cardboard", "case", "plastic", "wood")
ITEM_KIND = "object"
QUICK = {"trials": 2, "items": ["case", "wood"]}

#: The sequence stops (later disturbances are not applied) once the object has left the grasp or moved this
#: far from where it was held after the lift: its weights would land elsewhere. m, rad.
DISLODGED_X = 0.020
DISLODGED_THETA = math.radians(45.0)

#: The disturbances in the paper's order: key → (label, kind, which weight, where).
DISTURBANCES: dict[str, tuple[str, str, str, str]] = {
    "light_top": ("141 g on top", "place", "light", "top"),
    "light_left": ("141 g on the left side", "place", "light", "left"),
    "light_right": ("141 g on the right side", "place", "light", "right"),
    "heavy_top": ("727 g on top", "place", "heavy", "top"),
    "heavy_corner": ("727 g on the corner", "place", "heavy", "corner"),
    "push": ("manual push", "push", "", ""),
    "light_drop": ("141 g dropped on top", "drop", "light", "top"),
}


@dataclass(frozen=True)
class DisturbanceConfig:
    """The sequence. Masses in kg, lengths in m, times in s, forces in N.

    The paper gives the masses and the order; the timing, the push and the drop height are ours."""

    grasp_force: float = 5.0      # Tab. "Contact exploration parameters" f_g
    lift_height: float = 0.05
    lift_s: float = 1.0
    settle_s: float = 1.0         # slip-avoidance after the lift before the first disturbance
    hold_s: float = 2.0           # each disturbance acts this long (a placed weight is then lifted off)
    rest_s: float = 1.5           # after lifting a weight off, before the next one
    light_mass: float = field(default_factory=lambda: paper_data.SLIP_AVOIDANCE["weights_kg"]["light"])
    heavy_mass: float = field(default_factory=lambda: paper_data.SLIP_AVOIDANCE["weights_kg"]["heavy"])
    edge_inset: float = 0.015     # a weight's centre from the end of the top face
    push_peak: float = 3.0        # N, along +y_M (horizontal while the wrist is level)
    push_s: float = 0.5
    push_below: float = 0.5       # the push acts this fraction of h/2 below the grasp point
    drop_height: float = 0.05     # impact at √(2 g h) ≈ 0.99 m/s
    final_window_s: float = 0.2   # the held force is the mean measured force over the window's last 0.2 s
    disturbances: tuple[str, ...] = tuple(DISTURBANCES)

    def __post_init__(self) -> None:
        problems = []
        for name in ("grasp_force", "lift_height", "lift_s", "settle_s", "hold_s", "rest_s", "light_mass",
                     "heavy_mass", "push_s", "drop_height", "final_window_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                problems.append(f"{name} = {value!r} (must be finite and > 0)")
        if not 0 < self.grasp_force <= 40:
            problems.append(f"grasp_force = {self.grasp_force!r} (must be in (0, 40] N)")
        if not (math.isfinite(self.edge_inset) and self.edge_inset >= 0):
            problems.append(f"edge_inset = {self.edge_inset!r} (must be ≥ 0 m)")
        if not math.isfinite(self.push_peak):
            problems.append(f"push_peak = {self.push_peak!r} (must be finite, N)")
        if not (math.isfinite(self.push_below) and -1 <= self.push_below <= 1):
            problems.append(f"push_below = {self.push_below!r} (must be in [−1, 1], a fraction of h/2)")
        if self.final_window_s > self.hold_s:
            problems.append(f"final_window_s = {self.final_window_s!r} (must not exceed hold_s = {self.hold_s!r})")
        unknown = [d for d in self.disturbances if d not in DISTURBANCES]
        if unknown or not self.disturbances:
            problems.append(f"disturbances = {self.disturbances!r} (a non-empty selection of "
                            f"{', '.join(DISTURBANCES)})")
        elif list(self.disturbances) != [d for d in DISTURBANCES if d in self.disturbances]:
            problems.append(f"disturbances = {self.disturbances!r} (must keep the paper's order: "
                            f"{', '.join(DISTURBANCES)})")
        if problems:
            raise ValueError("DisturbanceConfig: " + "; ".join(problems))

    @property
    def drop_speed(self) -> float:
        """Impact speed of the dropped weight, m/s."""
        return math.sqrt(2.0 * G * self.drop_height)


@dataclass(frozen=True)
class PhaseResult:
    """One disturbance. Forces in N, displacements in m, rotations in rad, times in s (plant clock)."""

    key: str
    label: str
    applied: bool          # False when the object was lost or dislodged (DISLODGED_X/_THETA) before it
    t_start: float
    t_end: float
    force_before: float    # mean measured grasp force over the 0.2 s before
    peak_force: float      # largest measured grasp force while it acted
    final_force: float     # mean measured grasp force over its last final_window_s
    dx_truth: float        # object displacement along x_M (down the fingers), plant truth
    dtheta_truth: float    # object rotation about the grasp axis, plant truth
    dx_sensor: float       # the same from the velocity sensors (∫ v̄_x dt)
    dtheta_sensor: float   # ∫ ω̄ dt
    slip_speed_end: float  # ‖(v̄_x, v̄_y)‖ at its end, m/s
    in_grasp: bool         # the pads are still on the object and the session reported no drop


@dataclass(frozen=True)
class SlipTrial:
    object: str
    seed: int
    fixed_force: bool
    ok: bool
    reason: str
    mu_c: float            # the contact estimate the controller used
    r: float               # m
    baseline_force: float  # held force after the lift, N
    phases: tuple[PhaseResult, ...]
    claims: dict
    sim_seconds: float


@dataclass
class _Trace:
    t: np.ndarray
    f_n: np.ndarray
    f_d: np.ndarray
    x_truth: np.ndarray
    theta_truth: np.ndarray
    x_sensor: np.ndarray
    theta_sensor: np.ndarray


def _points(h: float, w: float, centre: tuple[float, float], inset: float) -> dict[str, tuple[float, float]]:
    top = centre[0] - 0.5 * h
    lever = max(0.5 * w - inset, 0.0)
    return {"top": (top, centre[1]), "left": (top, centre[1] - lever), "right": (top, centre[1] + lever),
            "corner": (top, centre[1] + lever)}


def run_trial(plants: AlignedPlants, name: str, seed: int, config: DisturbanceConfig | None = None,
              fixed_force: bool = False, log_path: str | pathlib.Path | None = None) -> tuple[SlipTrial, _Trace | None]:
    """One trial of the sequence on `name`; with `fixed_force` the grasp force stays at the lift's holding
    force instead of slip-avoidance. A trial that cannot grasp or estimate is returned with ok False."""
    from slipgrip.estimation import EstimationError
    from slipgrip.session import Gripper

    config = config or DisturbanceConfig()
    g = Gripper.simulated(name, plants=plants, seed=seed)
    probe = PlantProbe.install(g)
    t_begin = g.rt.now()
    markers: list[dict] = []

    def metadata(contact) -> dict:
        return {"experiment": "slip-avoidance", "object": name, "seed": seed, "fixed_force": fixed_force,
                "mu_c": contact.mu_c if contact else math.nan, "r_m": contact.r if contact else math.nan,
                **{f"config.{k}": v for k, v in dataclasses.asdict(config).items()}}

    def failed(reason: str) -> tuple[SlipTrial, None]:
        if log_path is not None:
            write_trial_log(log_path, g, probe, {**metadata(None), "ok": False, "reason": reason}, markers)
        return SlipTrial(name, seed, fixed_force, False, reason, math.nan, math.nan, math.nan, (), {},
                         g.rt.now() - t_begin), None

    try:
        g.bias_ft()
        g.grasp(config.grasp_force)
        contact = g.estimate_contact()
        g.lift(config.lift_height, config.lift_s)
        g.hold(config.settle_s)
    except (TimeoutError, EstimationError, ValueError) as err:
        return failed(f"grasp/estimate/lift: {err}")
    log = g.state.log
    window = max(1, int(round(0.2 / g.config.period)))
    baseline = float(np.mean([row[3] for row in log[-window:]]))
    if fixed_force:
        g.command_force(g.f_d)  # the fixed-force comparison: no slip controller, the force loop keeps f_d
    cfg = probe.plant.c.object.cfg
    h, w = float(cfg.size[0]), float(cfg.size[1])
    points = _points(h, w, (float(cfg.centre[0]), float(cfg.centre[1])), config.edge_inset)
    masses = {"light": config.light_mass, "heavy": config.heavy_mass}
    phases: list[PhaseResult] = []
    pose0 = probe.truth(len(probe) - 1)[0]
    lost = False
    for key in config.disturbances:
        label, kind, weight, where = DISTURBANCES[key]
        t0 = g.rt.now()
        if lost:
            phases.append(PhaseResult(key, label, False, t0, t0, *(math.nan,) * 8, in_grasp=False))
            continue
        i0 = len(log)
        force_before = float(np.mean([row[3] for row in log[-window:]]))
        if kind == "place":
            probe.attach_weight(masses[weight], points[where])
        elif kind == "drop":
            probe.attach_weight(masses[weight], points[where], velocity=(config.drop_speed, 0.0))
        else:
            probe.push(Push(t0, config.push_s, (0.0, config.push_peak),
                            (float(cfg.centre[0]) + config.push_below * 0.5 * h, float(cfg.centre[1]))))
        g.run(config.hold_s)
        i1 = len(log)
        t1 = g.rt.now()
        phases.append(_score(key, label, g, probe, i0, i1, force_before, config))
        markers.append({"t": t0, "phase": key, "label": label, "edge": "start"})
        markers.append({"t": t1, "phase": key, "label": label, "edge": "end"})
        now = probe.truth(len(probe) - 1)[0]
        if not phases[-1].in_grasp or (abs(now[1] - pose0[1]) > DISLODGED_X
                                       or abs(now[3] - pose0[3]) > DISLODGED_THETA):
            lost = True  # the rest of the sequence would load a different object pose
            continue
        if kind == "place":
            probe.attach_weight(-masses[weight], points[where])
        elif kind == "push":
            probe.push(None)
        if key != config.disturbances[-1]:
            g.run(config.rest_s)
    if len(probe) != len(log):
        raise RuntimeError(f"plant truth ({len(probe)} ticks) and session log ({len(log)} rows) are out of step")
    trial = SlipTrial(name, seed, fixed_force, True, "", contact.mu_c, contact.r, baseline, tuple(phases),
                      claims({p.key: p for p in phases}, baseline), g.rt.now() - t_begin)
    trace = _trace(g, probe)
    if log_path is not None:
        write_trial_log(log_path, g, probe, {**metadata(contact), "ok": True, "drop_speed_m_s": config.drop_speed},
                        markers)
    return trial, trace


def _score(key: str, label: str, g, probe: PlantProbe, i0: int, i1: int, force_before: float,
           config: DisturbanceConfig) -> PhaseResult:
    rows = g.state.log[i0:i1]
    truth = probe.truth(i0, i1)
    before = probe.truth(i0 - 1, i0)[0]
    f_n = np.array([r[3] for r in rows])
    dt = g.config.period
    last = max(1, int(round(config.final_window_s / dt)))
    vx = np.array([r[8] for r in rows])
    vy = np.array([r[9] for r in rows])
    om = np.array([r[10] for r in rows])
    dropped = any(e.kind == "dropped" and rows[0][0] <= e.time <= rows[-1][0] + dt for e in g.state.events)
    in_grasp = bool(truth[:, 6].all()) and not dropped
    return PhaseResult(key, label, True, float(rows[0][0]), float(rows[-1][0] + dt), force_before,
                       float(f_n.max()), float(f_n[-last:].mean()), float(truth[-1, 1] - before[1]),
                       float(truth[-1, 3] - before[3]), float(vx.sum() * dt), float(om.sum() * dt),
                       float(math.hypot(vx[-1], vy[-1])), in_grasp)


def _trace(g, probe: PlantProbe, every: int = 4) -> _Trace:
    log = g.state.log
    truth = probe.truth()
    dt = g.config.period
    vx = np.array([r[8] for r in log])
    om = np.array([r[10] for r in log])
    x_sensor, th_sensor = np.cumsum(vx) * dt, np.cumsum(om) * dt
    sel = slice(None, None, every)
    return _Trace(truth[sel, 0], np.array([r[3] for r in log])[sel], np.array([r[2] for r in log])[sel],
                  truth[sel, 1] - truth[0, 1], truth[sel, 3] - truth[0, 3], x_sensor[sel], th_sensor[sel])


#: Our thresholds for the paper's words: a force "rises" when it is 10 % higher; a "spike" is 1.5× the
#: force before the impact and decays to 80 % of its peak; the object has "decelerated" below 5 mm/s;
#: slippage is "prevented" when every disturbance but the drop (which is there "to enforce slippage") moves
#: the object by less than 5 mm and 10° and it stays in the grasp throughout.
RISE = 1.10
SPIKE = 1.5
SPIKE_DECAY = 0.8
STILL_SPEED = 0.005
SLIP_LIMIT_X = 0.005
SLIP_LIMIT_THETA = math.radians(10.0)


def claims(phases: dict[str, PhaseResult], baseline: float) -> dict[str, bool | None]:
    """The paper's statements (paper_data.SLIP_AVOIDANCE["claims"]) on one trial: True/False, or None when
    the disturbances a statement needs were not run or not applied (object lost before)."""
    def ok(*keys: str) -> bool:
        return all(k in phases and phases[k].applied for k in keys)

    out: dict[str, bool | None] = {}
    p = phases
    out["light_raises_force"] = (p["light_top"].final_force > RISE * baseline) if ok("light_top") else None
    out["side_raises_force"] = (all(p[k].final_force > RISE * p["light_top"].final_force
                                    for k in ("light_left", "light_right"))
                                if ok("light_top", "light_left", "light_right") else None)
    out["heavy_raises_force"] = (p["heavy_top"].final_force > RISE * p["light_top"].final_force
                                 if ok("light_top", "heavy_top") else None)
    placed = [k for k, d in DISTURBANCES.items() if d[1] in ("place", "push") and ok(k)]
    # at the corner the session's max_force (the gripper's limit) is reached: others may reach it too
    tie = 0.5  # N
    out["corner_maximum"] = (all(p["heavy_corner"].final_force >= p[k].final_force - tie for k in phases if ok(k))
                             and all(p["heavy_corner"].peak_force >= p[k].peak_force - tie for k in placed)
                             if ok("heavy_corner") and len(placed) > 1 else None)
    if ok("light_drop"):
        d = p["light_drop"]
        out["drop_spike"] = bool(d.peak_force > SPIKE * d.force_before and d.final_force < SPIKE_DECAY * d.peak_force
                                 and d.slip_speed_end < STILL_SPEED)
    else:
        out["drop_spike"] = None
    out["slip_prevented"] = (all(ph.in_grasp for ph in phases.values())
                             and all(abs(ph.dx_truth) < SLIP_LIMIT_X and abs(ph.dtheta_truth) < SLIP_LIMIT_THETA
                                     for k, ph in phases.items() if DISTURBANCES[k][1] != "drop")
                             if phases else None)
    return out


def _stats(values: list[float]) -> dict[str, float]:
    a = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if len(a) == 0:
        return {"mean": math.nan, "std": math.nan}
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if len(a) > 1 else 0.0}


def _trial_dict(t: SlipTrial, i: int) -> dict:
    d = dataclasses.asdict(t)
    d["trial"] = i
    d["phases"] = [dataclasses.asdict(p) for p in t.phases]
    return d


def run(items: list[str] | tuple[str, ...] = ITEMS, trials: int = 10, seed: int = 0, progress=None,
        log_dir: str | pathlib.Path | None = None, config: DisturbanceConfig | None = None,
        baseline: bool = True) -> dict:
    """All trials per object (the sensor noise seed changes between trials), plus with `baseline` one trial
    per object with the grasp force fixed at the lift's holding force. Result: {"config", "trials",
    "fixed" (the baselines), "summary": {object: {"phases": {key: {metric: {"mean", "std"}, "in_grasp": n}},
    "claims": {id: n true}, "contact": ours beside paper_data.CONTACT_USED}}, "traces", "paper"}."""
    check_run(items, ITEMS, trials)
    config = config or DisturbanceConfig()
    plants = AlignedPlants()
    out: dict = {"config": {**dataclasses.asdict(config), "drop_speed": config.drop_speed}, "trials": [],
                 "fixed": [], "summary": {}, "traces": {}, "paper": paper_data.SLIP_AVOIDANCE,
                 "contact_used": paper_data.CONTACT_USED}
    for name in items:
        good: list[SlipTrial] = []
        for i in range(trials):
            trial_seed = seed * 1000 + i + 1
            path = None if log_dir is None else pathlib.Path(log_dir) / f"slip-avoidance_{name}_{i:02d}.mcap"
            trial, trace = run_trial(plants, name, trial_seed, config, log_path=path)
            out["trials"].append(_trial_dict(trial, i))
            if trial.ok:
                good.append(trial)
            if trace is not None and name not in out["traces"]:
                out["traces"][name] = {"phases": [[p.key, p.t_start, p.t_end] for p in trial.phases if p.applied],
                                       **{k: np.round(v, 7).tolist() for k, v in dataclasses.asdict(trace).items()}}
            if progress:
                progress(name, i + 1, trials)
        if baseline:
            path = None if log_dir is None else pathlib.Path(log_dir) / f"slip-avoidance_{name}_fixed.mcap"
            fixed, _ = run_trial(plants, name, seed * 1000 + 1, config, fixed_force=True, log_path=path)
            out["fixed"].append(_trial_dict(fixed, 0))
        entry: dict = {"trials": trials, "failed": trials - len(good),
                       "failed_reasons": [t["reason"] for t in out["trials"] if t["object"] == name and not t["ok"]],
                       "baseline_force": _stats([t.baseline_force for t in good]),
                       "contact": {"mu_c": _stats([t.mu_c for t in good]), "r": _stats([t.r for t in good]),
                                   "paper": paper_data.CONTACT_USED[name]},
                       "phases": {}, "claims": {}}
        for key in config.disturbances:
            ph = [p for t in good for p in t.phases if p.key == key and p.applied]
            entry["phases"][key] = {
                "label": DISTURBANCES[key][0], "applied": len(ph), "in_grasp": sum(p.in_grasp for p in ph),
                **{m: _stats([getattr(p, m) for p in ph]) for m in ("peak_force", "final_force", "dx_truth",
                                                                    "dtheta_truth", "dx_sensor", "dtheta_sensor")}}
        for cid in paper_data.SLIP_AVOIDANCE["claims"]:
            values = [t.claims.get(cid) for t in good]
            entry["claims"][cid] = {"true": sum(v is True for v in values),
                                    "checked": sum(v is not None for v in values)}
        out["summary"][name] = entry
    return out


def _num(stats: dict, scale: float = 1.0, digits: int = 1) -> str:
    m, s = stats["mean"], stats["std"]
    return "—" if not math.isfinite(m) else f"{m * scale:.{digits}f} ± {s * scale:.{digits}f}"


def format_table(result: dict) -> str:
    """Markdown: per object and disturbance, mean ± σ over the trials; the fixed-force baseline beside it;
    then the paper's statements checked per object (trials where it holds / trials where it was checked)."""
    cfg = result["config"]
    lines = [f"Slip-avoidance under the paper's disturbance sequence ({cfg['light_mass'] * 1e3:.0f} g, "
             f"{cfg['heavy_mass'] * 1e3:.0f} g weights; push {cfg['push_peak']:g} N for {cfg['push_s']:g} s; "
             f"drop from {cfg['drop_height'] * 1e3:.0f} mm = {cfg['drop_speed']:.2f} m/s). Forces in N "
             f"(measured, F/T), x in mm (down the fingers), θ in deg; truth = plant, sensors = ∫ velocity "
             f"sensors. \"fixed\": one trial with the grasp force frozen at the lift's holding force.", ""]
    fixed = {t["object"]: t for t in result.get("fixed", [])}
    for name, e in result["summary"].items():
        c = e["contact"]
        paper_c = c["paper"]
        lines += [f"**{name}** — {e['trials'] - e['failed']}/{e['trials']} trials ran; holding force after the lift "
                  f"{_num(e['baseline_force'], digits=2)} N; contact used μ_c {_num(c['mu_c'], digits=3)}, "
                  f"r {_num(c['r'], 1e3, 2)} mm (paper, sensors 1/2: μ_c {paper_c[1][0]:.3f}/{paper_c[2][0]:.3f}, "
                  f"r {paper_c[1][1] * 1e3:.2f}/{paper_c[2][1] * 1e3:.2f} mm)", ""]
        if e["failed_reasons"]:
            lines += [f"failed: {'; '.join(e['failed_reasons'])}", ""]
        lines += ["| disturbance | peak f_n | held f_n | x truth | x sensors | θ truth | θ sensors | in grasp "
                  "| fixed: x truth | fixed: θ truth | fixed: in grasp |",
                  "|---|---:|---:|---:|---:|---:|---:|:---:|---:|---:|:---:|"]
        fphases = {p["key"]: p for p in fixed[name]["phases"]} if name in fixed and fixed[name]["ok"] else {}
        for key, p in e["phases"].items():
            fp = fphases.get(key)
            if fp is None:
                fcells = "— | — | —"
            elif not fp["applied"]:
                fcells = "— | — | (not applied: lost or dislodged before)"
            elif not fp["in_grasp"]:
                fcells = "lost | lost | **no**"
            else:
                fcells = f"{fp['dx_truth'] * 1e3:.1f} | {math.degrees(fp['dtheta_truth']):.1f} | yes"
            lines.append(f"| {p['label']} | {_num(p['peak_force'])} | {_num(p['final_force'])} | "
                         f"{_num(p['dx_truth'], 1e3, 2)} | {_num(p['dx_sensor'], 1e3, 2)} | "
                         f"{_num(p['dtheta_truth'], 180 / math.pi, 2)} | "
                         f"{_num(p['dtheta_sensor'], 180 / math.pi, 2)} | "
                         f"{p['in_grasp']}/{p['applied']} | {fcells} |")
        lines.append("")
    paper = result["paper"]["claims"]
    names = list(result["summary"])
    lines += ["**The paper's statements** (trials where it holds / trials checked)", "",
              "| statement | " + " | ".join(names) + " |", "|---|" + ":---:|" * len(names)]
    for cid, claim in paper.items():
        cells = []
        for name in names:
            c = result["summary"][name]["claims"][cid]
            cells.append("—" if c["checked"] == 0 else (f"{c['true']}/{c['checked']}" if c["true"] == c["checked"]
                                                        else f"**{c['true']}/{c['checked']}**"))
        lines.append(f"| {cid}: *{claim['text']}* | " + " | ".join(cells) + " |")
    lines += ["", f"Thresholds (ours): a force rises when it is > {RISE:.2f}× the compared one; corner maximum = "
              f"highest held force of all disturbances and highest peak of the placed loads and the push; spike = "
              f"peak > {SPIKE:g}× the force before the drop, held force < {SPIKE_DECAY:g}× the peak and slip "
              f"< {STILL_SPEED * 1e3:g} mm/s at the end; slip prevented = in the grasp (pads on the object, no drop "
              f"reported) throughout and every disturbance but the drop moves it < {SLIP_LIMIT_X * 1e3:g} mm and "
              f"< {math.degrees(SLIP_LIMIT_THETA):g}°. The paper's objects are not named for this test."]
    return "\n".join(lines)


def plot(result: dict, out_dir: str | pathlib.Path) -> list[pathlib.Path]:
    """slip_avoidance_<object>.png: grasp force (measured, desired), displacement x and rotation θ (plant and
    velocity sensors) of the first trial, with the disturbances shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, tr in (result.get("traces") or {}).items():
        t = np.array(tr["t"])
        t0 = tr["phases"][0][1] - 1.0 if tr["phases"] else t[0]
        fig, (ax_f, ax_x, ax_t) = plt.subplots(3, 1, sharex=True, figsize=(9.0, 7.0))
        ax_f.plot(t - t0, tr["f_d"], color="0.4", lw=0.8, label="desired $f_d$")
        ax_f.plot(t - t0, tr["f_n"], lw=0.8, label="measured $f_n$")
        ax_x.plot(t - t0, np.array(tr["x_truth"]) * 1e3, lw=0.9, label="plant")
        ax_x.plot(t - t0, np.array(tr["x_sensor"]) * 1e3, lw=0.9, ls="--", label="velocity sensors")
        ax_t.plot(t - t0, np.degrees(tr["theta_truth"]), lw=0.9, label="plant")
        ax_t.plot(t - t0, np.degrees(tr["theta_sensor"]), lw=0.9, ls="--", label="velocity sensors")
        for k, (key, a, b) in enumerate(tr["phases"]):
            for ax in (ax_f, ax_x, ax_t):
                ax.axvspan(a - t0, b - t0, color=f"C{k % 10}", alpha=0.12, lw=0)
            ax_f.text(0.5 * (a + b) - t0, 1.0, str(k + 1), transform=ax_f.get_xaxis_transform(), ha="center",
                      va="bottom", fontsize=8)
        ax_f.set_ylabel("grasp force [N]")
        ax_x.set_ylabel("x [mm]")
        ax_t.set_ylabel("θ [deg]")
        ax_t.set_xlabel("time [s]")
        for ax in (ax_f, ax_x, ax_t):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, loc="upper left")
        keys = " ".join(f"{k + 1}: {DISTURBANCES[key][0]}," for k, (key, _, _) in enumerate(tr["phases"]))
        fig.suptitle(f"Slip-avoidance, {name}\n{keys.rstrip(',')}", fontsize=8)
        fig.tight_layout()
        path = out / f"slip_avoidance_{name}.png"
        fig.savefig(path, dpi=150)
        plt.close(fig)
        written.append(path)
    return written
