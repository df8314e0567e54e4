"""Linear slip in the full plant through the Gripper session: slide the held object 20 mm in 2 s, then
hold it (slip-avoidance)."""
import numpy as np
import pytest

from slipgrip.control.slip_avoidance import ContactEstimate
from slipgrip.session import Gripper


@pytest.mark.parametrize("name, contact", [("case", ContactEstimate(0.50, 0.0046)),
                                           ("plastic", ContactEstimate(0.36, 0.0067))])
def test_slides_twenty_millimetres_in_two_seconds_then_holds(name, contact):
    g = Gripper.simulated(name)
    g.grasp(5.0)
    g.state.contact = contact  # the kind of estimate the exploration gives (tested on its own)
    g.lift(0.05, 1.0)
    x0 = g.rt.plant.object_pose[0]
    measured = g.slide(0.020, 2.0)
    moved = g.rt.plant.object_pose[0] - x0
    print(f"{name}: slid {moved * 1e3:.1f} mm (sensor {measured * 1e3:.1f} mm)")
    assert moved == pytest.approx(0.020, abs=0.005)      # the paper reports errors of a few mm
    assert measured == pytest.approx(moved, abs=0.003)  # the velocity sensors' integral agrees
    assert g.mode == "hold"                              # handed over
    x1 = g.rt.plant.object_pose[0]
    g.hold(0.5)
    assert abs(g.rt.plant.object_pose[0] - x1) < 1e-3
    log = np.array([row[2] for row in g.state.log if row[1] == "slide"])
    assert log.min() >= np.float32(0.9)  # f_d never below f_n,min (the servo logs what it ran: float32)
