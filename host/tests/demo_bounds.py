"""What the demonstration's stages (slipgrip.demo.run_sequence) must achieve in the plant's truth, derived from
the paper and the controllers' own rules, for the object the demo holds: used on the lockstep plant, on a
served plant over its truth endpoint (host tests) and on the virtual devices (hil_tests). Self-contained (no
conftest), so both test trees import it."""
from __future__ import annotations

import math
from dataclasses import dataclass

from slipgrip.control.linear_slip import LinearSlipConfig
from slipgrip.control.rotational_slip import RotationalSlipConfig
from slipgrip.demo import DemoPlan
from slipgrip.experiments.paper_data import LINEAR_SLIP, STEP_RESPONSE

#: How late the slip law's force reaches the force loop after the window that completed its pair arrived, s:
#: the servo steps the law in its own thread as the window is decoded (slip.h, sg_servo_set_law), and its next
#: tick, at most one 500 Hz period later, applies it. No Python scheduling is in that path.
LAW_LATE = 0.002
#: the velocity sensors' displacement error on the paper's rig: ≈ 2 % linear over 100 mm, < 1 % angular
SENSOR_LINEAR, SENSOR_ANGULAR = 0.02, 0.01
#: one velocity window (the boards' 120 Hz), s
WINDOW = 1 / 120
#: held objects (lift, reorient) stay put: slip-avoidance keeps a margin of γ_s = 2 over the load, so only the
#: bristles deflect (m g/(2 σ0 f_n) ≈ 1 µm, μ_s/(σ0 r) = 0.03° at breakaway). A slip at gravity's acceleration
#: passes 0.1 mm in 4.5 ms; 0.1° is 3 times the bristles' torsional range.
HELD_SLIP, HELD_TURN = 1e-4, math.radians(0.1)


@dataclass(frozen=True)
class DemoBounds:
    """The bounds for one object (SI units); see for_object for each derivation."""

    obj: str
    plan: DemoPlan
    slide_min: float
    slide_max: float
    slide_uncounted: float
    rot_min: float
    rot_uncounted: float

    @classmethod
    def for_object(cls, obj: str, plan: DemoPlan | None = None) -> "DemoBounds":
        plan = plan or DemoPlan()
        d = plan.slide_distance
        # Slide: the controller stops once its sensors say target − tolerance, so the truth is at least that
        # less the sensors' 2 % (30 − 1 − 0.6 = 28.4 mm). Above: the paper's own accuracy on the object (Tab.
        # linear slippage, 20 and 40 mm in 2 s, interpolated to the demo's distance: for the plastic x − target
        # 0.73 ± 1.30 mm, x − x̂ 1.01 ± 1.34 mm), mean + 3σ of each.
        rows = [LINEAR_SLIP[obj][(0.020, 2.0)], LINEAR_SLIP[obj][(0.040, 2.0)]]
        over = sum(r["x"][0] - target for r, target in zip(rows, (0.020, 0.040))) / 2
        over_sd = sum(r["x"][1] for r in rows) / 2
        err, err_sd = sum(r["x_err"][0] for r in rows) / 2, sum(r["x_err"][1] for r in rows) / 2
        # Rotation: stops once the sensors say the angle − 1° (RotationalSlipConfig.tolerance): at least that
        # less their 1 %. It runs at most at the trapezoid's peak rate, 30°/(0.75 · 3 s) = 13.3°/s, so after the
        # sensors' 29° it turns at most for one more window (the last one counted), the force loop's 10–90 %
        # rise time (Tab. step response; plastic 22.4 ms) and the period until the servo's next tick applies
        # the law's force (LAW_LATE): 13.3°/s · (8.3 + 22.4 + 2 ms) = 0.44°, plus the sensors' 1 % of 29°:
        # 29.73° < 30°: it never passes its target.
        peak = plan.rotate_angle / (0.75 * plan.rotate_time)
        rise = STEP_RESPONSE[obj]["t_r"][0]
        return cls(obj, plan, slide_min=d - LinearSlipConfig().tolerance - SENSOR_LINEAR * d,
                   slide_max=d + over + 3 * over_sd, slide_uncounted=err + 3 * err_sd,
                   rot_min=(plan.rotate_angle - RotationalSlipConfig().tolerance) * (1 - SENSOR_ANGULAR),
                   rot_uncounted=peak * (WINDOW + rise + LAW_LATE) + SENSOR_ANGULAR * plan.rotate_angle)

    def check(self, by: dict) -> None:
        """Every stage's result (run_sequence's stages by name) in the plant's truth."""
        plan = self.plan
        for name, key in (("lift", "true_slip_distance"), ("slide", "true_distance"),
                          ("hinge", "true_object_turn_in_world"), ("reorient", "true_turn_in_grasp"),
                          ("rotate", "true_angle")):
            assert by[name][key] is not None, f"{name}: no ground truth beside the sensors"
        assert abs(by["lift"]["true_slip_distance"]) < HELD_SLIP, by["lift"]
        slide = by["slide"]
        true, measured = slide["true_distance"], slide["measured_distance"]
        assert self.slide_min <= true <= self.slide_max, (self.obj, true, self.slide_min, self.slide_max)
        assert -SENSOR_LINEAR * plan.slide_distance <= true - measured <= self.slide_uncounted, (true, measured)
        # the hinge: the object keeps hanging (within the demo's 15°) while the wrist turns 45°, i.e. it turns
        # in the grasp by the rest
        hinge = by["hinge"]
        assert abs(hinge["true_object_turn_in_world"]) < plan.hinge_tolerance, hinge
        assert abs(hinge["true_turn_in_grasp"]) > plan.hinge_angle - plan.hinge_tolerance, hinge
        assert abs(by["reorient"]["true_turn_in_grasp"]) < HELD_TURN, by["reorient"]
        rotate = by["rotate"]
        true, measured = rotate["true_angle"], rotate["measured_angle"]
        assert self.rot_min <= true <= plan.rotate_angle, (math.degrees(true), math.degrees(self.rot_min))
        assert -SENSOR_ANGULAR * plan.rotate_angle <= true - measured <= self.rot_uncounted, \
            (math.degrees(true), math.degrees(measured), math.degrees(self.rot_uncounted))
