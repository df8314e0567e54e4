"""Two velocity-sensor boards on their own crystals, their 120 Hz windows out of phase (as on a rig): the
slip controllers must step once per pair of windows with the boards' own dt. A controller stepped on every
window of either board, with a fixed 1/120 s, integrates the distance twice and stops a 20 mm slide near
10 mm (the bug this guards against); here the plant's truth decides."""
import dataclasses

import pytest
from conftest import window_gap

from slipgrip.control.runtime import LockstepRuntime
from slipgrip.control.servo import ServoConfig
from slipgrip.control.slip_avoidance import ContactEstimate
from slipgrip.experiments.step_response import AlignedPlants
from slipgrip.session import Gripper
from slipgrip.sim.objects import grasp_object


@pytest.mark.parametrize("seed", [1, 5])  # seeds whose boards start 3.3 and 4.0 ms apart
def test_slide_with_boards_out_of_phase_steps_once_per_pair(seed):
    plant = AlignedPlants().new(dataclasses.replace(grasp_object("case"), seed=seed, independent_clocks=1))
    g = Gripper(LockstepRuntime(plant, obj="case", config=ServoConfig(priority=0, lock_memory=False)))
    g.grasp(5.0)
    g.state.contact = ContactEstimate(0.50, 0.0046)
    g.lift(0.05, 1.0)
    # the boards really are out of phase: windows of the two fingers arrive apart
    gap = window_gap(g)
    assert gap >= 0.001, gap  # at least a millisecond apart (one 500 Hz tick is 2 ms)
    x0, pairs0, t0 = g.rt.plant.object_pose[0], g.pairs, g.rt.now()
    measured = g.slide(0.020, 2.0)
    slid = g.rt.plant.object_pose[0] - x0
    steps = g.pairs - pairs0
    windows = (g.rt.now() - t0) * 120.0
    print(f"seed {seed}: slid {slid * 1e3:.1f} mm (sensors {measured * 1e3:.1f} mm), {steps} controller steps in "
          f"{windows:.0f} window periods, median gap {gap * 1e3:.1f} ms")
    assert steps == pytest.approx(windows, rel=0.05)  # once per pair: 120 a second, not 240
    assert slid == pytest.approx(0.020, abs=0.005)    # the paper's slides end within a few mm
    assert measured == pytest.approx(slid, abs=0.003)
