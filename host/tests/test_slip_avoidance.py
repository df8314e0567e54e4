"""Slip-avoidance: the paper's limit-surface law, and in the full plant a dropped weight is caught."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipgrip.control.frames import average_in_middle
from slipgrip.control.slip_avoidance import ContactEstimate, SlipAvoidance
from slipgrip.session import Gripper


@given(st.floats(0.0, 5.0), st.floats(0.0, 5.0), st.floats(0.0, 0.05), st.floats(0.2, 1.0), st.floats(0.002, 0.02))
def test_demand_puts_the_load_inside_the_limit_surface_with_margin(fx, fy, tau, mu, r):
    ctrl = SlipAvoidance(ContactEstimate(mu, r))
    f_n = ctrl.demand((fx, fy, tau), (0.0, 0.0, 0.0))
    # the holding force gamma_s times over the ellipse (f_t/(μ f_n))² + (τ/(μ f_n r))² = 1, or the floor
    need = math.hypot(math.hypot(fx, fy), tau / r) / mu
    assert f_n == pytest.approx(max(2.0 * need, 4.0), rel=1e-4, abs=1e-6)


def test_rises_at_once_and_decays_slowly():
    ctrl = SlipAvoidance(ContactEstimate(0.5, 0.006))
    assert ctrl.step((3.0, 0.0, 0.0), (0, 0, 0)) == pytest.approx(12.0)
    after = [ctrl.step((0.0, 0.0, 0.0), (0, 0, 0)) for _ in range(20)]
    assert after[0] == pytest.approx(0.95 * 12 + 0.05 * 4)
    assert all(a > b for a, b in zip(after, after[1:])) and after[-1] > 4.0
    assert ctrl.step((0.0, 0.0, 0.0), (0.05, 0.0, 0.0)) == pytest.approx(4.0 + 100 * 0.05)  # slip: up at once
    with pytest.raises(ValueError, match="finite"):
        ctrl.step((math.nan, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="mu_c"):
        ContactEstimate(0.0, 0.006)


def test_frames_mirror_finger_two():
    m = average_in_middle((1.0, 2.0, 0.1), (1.0, -2.0, -0.1))
    assert np.allclose(m, (1.0, 2.0, 0.1))


def run_drop(controlled: bool, seconds: float = 1.5):
    """Wood lifted and held at 4 N (slip-avoidance on, or the grasp force frozen), a 141 g weight dropped on
    top at 1 m/s; returns the slide after the drop and the final f_d."""
    g = Gripper.simulated("wood")
    g.grasp(4.0)
    g.state.contact = ContactEstimate(0.43, 0.0055)  # the kind of estimate Alg. 1/2 give here
    g.lift(0.05, 0.7)
    if not controlled:
        g.command_force(4.0)  # no slip controller: the force loop keeps 4 N
    g.run(0.3)
    before = g.rt.plant.object_pose.copy()
    g.rt.plant.attach_weight(0.141, point=(-0.09, 0.0), velocity=(1.0, 0.0))
    g.run(seconds)
    return g.rt.plant.object_pose[0] - before[0], g.f_d


def test_a_dropped_weight_is_caught_by_slip_avoidance():
    slid_fixed, _ = run_drop(controlled=False)
    slid_ctrl, f_d = run_drop(controlled=True)
    print(f"slide after the drop: fixed grasp {slid_fixed * 1e3:.1f} mm, slip-avoidance {slid_ctrl * 1e3:.1f} mm "
          f"(f_d {f_d:.2f} N)")
    assert slid_fixed > 0.03  # a 4 N grasp lets the object slide away with the weight on it
    assert slid_ctrl < 0.015  # slip-avoidance stops it within 1.5 cm (8 mm here), a fixed grasp loses it
    assert f_d > 4.0
