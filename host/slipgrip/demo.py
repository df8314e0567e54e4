"""`slipgrip demo`: the paper's in-hand manipulation demonstration (Sec. "In-Hand Manipulation
Demonstration"), on the simulated plant by default and on hardware with device URLs.

The sequence: grasp the object standing on the table → estimate its contact properties (the paper's
exploration) → lift it with slip-avoidance → slide it 30 mm down in 3 s (linear slip) → hinge: turn the
wrist while the object keeps hanging vertically → turn wrist and object back together with slip-avoidance
(the object is now tilted, its centre of gravity beside the grasp) → let gravity rotate it 30° in 3 s
(rotational slip) → hold. Every stage reports what it measured (SI units) and whether it met its
tolerance; in simulation the plant's ground truth stands beside the sensors' estimates.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable


from slipgrip.session import Gripper


@dataclass(frozen=True)
class DemoPlan:
    """The paper's demonstration; lengths in m, angles in rad, times in s, force in N."""

    grasp_force: float = 5.0
    lift_height: float = 0.05
    lift_time: float = 1.0
    slide_distance: float = 0.030
    slide_time: float = 3.0
    hinge_angle: float = math.radians(45)
    hinge_time: float = 2.0
    reorient_time: float = 2.0
    rotate_angle: float = math.radians(30)
    rotate_time: float = 3.0
    final_hold: float = 1.0
    # tolerances of the stages' checks
    slide_tolerance: float = 0.008
    hinge_tolerance: float = math.radians(15)
    reorient_tolerance: float = math.radians(8)
    rotate_tolerance: float = math.radians(12)


def _truth(g: Gripper):
    """(x, θ of the object in the grasp, wrist angle φ) when a simulated plant is behind the session."""
    pose = g.true_pose()
    if pose is None:
        return None
    return float(pose[0]), float(pose[2]), float(g.rt.robot.state().angle)


def _dropped(g: Gripper) -> bool:
    return any(e.kind == "dropped" for e in g.state.events)


def run_sequence(g: Gripper, plan: DemoPlan | None = None,
                 report: Callable[[dict], None] | None = None) -> dict:
    """Runs the demonstration on an open session; returns {"success", "stages": [...]} and calls
    `report(stage)` as each stage ends. A stage that raises ends the sequence as failed, with the reason;
    the session's on_exit policy then applies when the caller closes it."""
    plan = plan or DemoPlan()
    stages: list[dict] = []

    def stage(name: str, ok: bool, **values) -> bool:
        entry = {"name": name, "ok": bool(ok and not _dropped(g)), **values}
        if _dropped(g):
            entry["reason"] = "the object left the grasp"
        stages.append(entry)
        if report:
            report(entry)
        return entry["ok"]

    try:
        g.bias_ft()
        g.grasp(plan.grasp_force)
        if not stage("grasp", abs(g.force - plan.grasp_force) < 0.1 * plan.grasp_force + 0.2,
                     force=g.force, target_force=plan.grasp_force):
            return _result(stages)
        c = g.estimate_contact()
        if not stage("estimate", 0.05 < c.mu_c < 1.5 and 0.001 < c.r < 0.02, mu_c=c.mu_c, r=c.r):
            return _result(stages)

        g.lift(plan.lift_height, plan.lift_time)
        before = _truth(g)
        g.hold(0.5)
        after = _truth(g)
        moved = None if before is None else after[0] - before[0]
        if not stage("lift", moved is None or abs(moved) < 0.002, height=plan.lift_height, force=g.f_d,
                     true_slip_distance=moved):
            return _result(stages)

        x0 = _truth(g)
        measured = g.slide(plan.slide_distance, plan.slide_time)
        g.hold(0.3)
        slid = None if x0 is None else _truth(g)[0] - x0[0]
        achieved = slid if slid is not None else measured
        if not stage("slide", abs(achieved - plan.slide_distance) < plan.slide_tolerance,
                     target_distance=plan.slide_distance, measured_distance=measured, true_distance=slid,
                     force=g.f_d):
            return _result(stages)

        # hinge: the wrist turns, the object keeps hanging: its angle in the world stays put
        h0 = _truth(g)
        g.hinge(plan.hinge_angle, plan.hinge_time)
        h1 = _truth(g)
        world_turn = None if h0 is None else (h1[1] + h1[2]) - (h0[1] + h0[2])
        if not stage("hinge", world_turn is None or abs(world_turn) < plan.hinge_tolerance,
                     wrist_angle=plan.hinge_angle, true_object_turn_in_world=world_turn,
                     true_turn_in_grasp=None if h0 is None else h1[1] - h0[1]):
            return _result(stages)

        # slip-avoidance holds while the wrist turns back: object and gripper turn together
        r0 = _truth(g)
        g.rt.robot.rotate(-plan.hinge_angle, plan.reorient_time)
        g.hold(plan.reorient_time + 0.3)
        r1 = _truth(g)
        in_grasp = None if r0 is None else r1[1] - r0[1]
        if not stage("reorient", in_grasp is None or abs(in_grasp) < plan.reorient_tolerance,
                     wrist_angle=-plan.hinge_angle, true_turn_in_grasp=in_grasp, force=g.f_d):
            return _result(stages)

        t0 = _truth(g)
        measured = g.rotate(plan.rotate_angle, plan.rotate_time)
        g.hold(0.3)
        turned = None if t0 is None else abs(_truth(g)[1] - t0[1])
        achieved = turned if turned is not None else abs(measured)
        if not stage("rotate", abs(achieved - plan.rotate_angle) < plan.rotate_tolerance,
                     target_angle=plan.rotate_angle, measured_angle=abs(measured), true_angle=turned, force=g.f_d):
            return _result(stages)

        g.hold(plan.final_hold)
        stage("hold", g.force > 0.5 * g.config.f_min, force=g.force, seconds=plan.final_hold)
    except (RuntimeError, TimeoutError, ValueError) as e:
        stage(f"after {stages[-1]['name']}" if stages else "start", False,
              reason=f"{type(e).__name__}: {e}")
    return _result(stages)


def _result(stages: list[dict]) -> dict:
    return {"success": bool(stages) and stages[-1]["name"] == "hold" and all(s["ok"] for s in stages),
            "stages": stages}


def _format_value(key: str, value) -> str:
    if value is None:
        return f"{key} n/a"
    if not isinstance(value, float):
        return f"{key} {value}"
    if "angle" in key or "turn" in key:
        return f"{key} {math.degrees(value):.1f}°"
    if "distance" in key or key in ("r", "height"):
        return f"{key} {value * 1e3:.1f} mm"
    if "force" in key:
        return f"{key} {value:.2f} N"
    return f"{key} {value:.3f}"


def format_stage(stage: dict) -> str:
    """One line per stage for people: lengths in mm, angles in degrees."""
    values = [_format_value(k, v) for k, v in stage.items() if k not in ("name", "ok", "reason")]
    line = f"{'ok  ' if stage['ok'] else 'FAIL'} {stage['name']:9} " + ", ".join(values)
    return line + (f"  — {stage['reason']}" if "reason" in stage else "")


#: The paper's demonstration object, grasped in a known pose: 30 mm above its centre (the slide then
#: brings the grasp 60 mm above it, which gives gravity the lever the hinge and the rotation need).
DEMO_OBJECT = "plastic"
DEMO_GRASP_OFFSET = 0.030


def simulated_session(obj: str = DEMO_OBJECT, seed: int = 1, plants=None, log_path=None) -> Gripper:
    """The demonstration's session on the simulated plant: `obj` grasped DEMO_GRASP_OFFSET above its centre."""
    offset = (DEMO_GRASP_OFFSET, 0.0)
    return Gripper.simulated(obj, plants=plants, seed=seed, overrides={"cog": offset, "centre": offset},
                             log_path=log_path)


def run_demo(session: Gripper | None = None, json_path=None, obj: str = DEMO_OBJECT, seed: int = 1,
             log_path=None) -> int:
    """`slipgrip demo`: runs the sequence on `session` (default: the simulated plant), prints each stage,
    writes the result as JSON; exit status 0 only if every stage succeeded."""
    import json
    import pathlib
    import time

    t0 = time.perf_counter()
    if session is None:
        print(f"slipgrip demo — the paper's in-hand manipulation on the simulated plant ({obj}), running the "
              f"real firmware C\n")
        session = simulated_session(obj, seed, log_path=log_path)
        c = session.rt.plant.c.board.app
        print(f"gripper firmware booted and aligned: direction {c.foc.cfg.direction:+d}, electrical zero "
              f"{c.foc.cfg.zero_offset:.3f} rad")
    else:
        print("slipgrip demo — the paper's in-hand manipulation on the devices given\n")
    with session as g:
        result = run_sequence(g, report=lambda s: print(format_stage(s), flush=True))
    t_start = g.state.log[0][0] if g.state.log else 0.0
    for e in g.state.events:
        if e.kind != "info":
            print(f"event at {e.time - t_start:.2f} s: {e.kind}: {e.text}")
    print(f"\n{'SUCCESS' if result['success'] else 'FAILED'}: {sum(s['ok'] for s in result['stages'])}/"
          f"{len(result['stages'])} stages ok, {time.perf_counter() - t0:.1f} s of wall time")
    if log_path:
        print(f"log: {log_path} (open in Foxglove; CSV: slipgrip log {log_path} --csv DIR)")
    if json_path:
        pathlib.Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(json_path).write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {json_path}")
    return 0 if result["success"] else 1
