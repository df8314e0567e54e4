"""Rotational slip on the plant: an object held off its centre of gravity is let turn 45° in 2 s."""
import math

import numpy as np
import pytest

from slipgrip._core import ffi, lib
from slipgrip.control.force_loop import ForceLoop, grasp_force
from slipgrip.control.frames import average_in_middle, planar_wrench
from slipgrip.control.rotational_slip import Hinge, RotationalSlip, RotationalSlipConfig
from slipgrip.control.slip_avoidance import ContactEstimate, SlipAvoidance
from slipgrip.devices.robot import G, SimulatedRobot
from slipgrip.experiments.step_response import AlignedPlants
from slipgrip.sim.objects import GRASP_OBJECTS


def test_hinge_law_and_bad_input():
    h = Hinge(ContactEstimate(0.5, 0.006))
    assert h.step((1.0, 0.0, 0.02), (0.0, 0.0, 1.0)) == pytest.approx(1.4 * 1.0 / 0.5)  # ω is free
    assert h.step((1.0, 0.0, 0.0), (0.01, 0.0, 0.0)) == pytest.approx(2.8 + 1.0)
    with pytest.raises(ValueError, match="angle"):
        RotationalSlip(-1.0, 1.0, ContactEstimate(0.5, 0.006), 5.0)


def test_rotates_forty_five_degrees_in_two_seconds():
    plants = AlignedPlants()
    name = "case"
    plant = plants.new(GRASP_OBJECTS[name])
    cfg = ffi.new("sg_plant_object_config_t *")
    lib.sg_plant_object_preset(name.encode(), cfg)
    cfg.cog[1] = 0.04  # grasped 40 mm beside its centre of gravity: gravity turns it
    err = ffi.new("sg_plant_error_t *")
    assert lib.sg_plant_gripper_set_object(plant.c, cfg, err) == lib.SG_OK
    plant.add_velsense()
    robot = SimulatedRobot(clock=lambda: plant.time_us * 1e-6)
    contact = ContactEstimate(0.50, 0.0057)
    hold = SlipAvoidance(contact)
    plant.send("gripper_arm")
    loop, seq, f_n, f_d = ForceLoop(), 0, 0.0, 4.0
    ft = np.zeros((2, 6))
    contact_t = rot = start = t_last = done_t = None
    while True:
        s, _, w = plant.ft_since(seq)
        if len(s):
            seq = int(s[-1]) + 1
            f_n = float(grasp_force(w)[-1])
            ft = w[-1]
        now = plant.time_us * 1e-6
        if contact_t is None and f_n > 0.9 * f_d:
            contact_t = now
        lifted = contact_t is not None and now - contact_t > 0.3
        msgs = [[m for m in plant.velsense_messages(k) if m.name == "velsense_telemetry"] for k in (0, 1)]
        if lifted and msgs[0] and msgs[1]:
            f_bar = average_in_middle(planar_wrench(ft[0]), planar_wrench(ft[1]))
            v_bar = average_in_middle(msgs[0][-1].v, msgs[1][-1].v)
            dt = now - t_last if t_last else 1 / 120
            t_last = now
            if rot is None and now - contact_t > 1.2:
                start = plant.object_pose.copy()
                rot = RotationalSlip(math.radians(45), 2.0, contact, f_start=hold.f_d)
            if rot is not None and not rot.done:
                f_d, done = rot.step(f_bar, v_bar, dt)
                if done:
                    hold, done_t = SlipAvoidance(contact, initial=f_d), now
            else:
                f_d = hold.step(f_bar, v_bar)
        if done_t is not None and now - done_t > 0.8 or (contact_t and now - contact_t > 7.0):
            break
        # on the table (carrying the weight at the CoG) until lifted
        plant.set_wrist(robot.state().gravity_in_gripper(), support=None if lifted else (-cfg.mass * G, 0.0))
        plant.c.object_in.ext_point[1] = 0.04 if not lifted else 0.0
        plant.send("gripper_command", voltage=loop.step(f_d, f_n))
        plant.run(2000)
    assert rot is not None and rot.done
    turned = abs(plant.object_pose[2] - start[2])
    print(f"turned {math.degrees(turned):.1f}° (sensor {math.degrees(rot.theta):.1f}°) in {rot.t:.2f} s")
    assert math.degrees(turned) == pytest.approx(45, abs=8)
    assert math.degrees(rot.theta) == pytest.approx(math.degrees(turned), abs=5)


@pytest.mark.parametrize("net_turn, counted", [(True, 0.0015), (False, 0.0025)])
def test_the_angle_is_the_net_turn_unless_the_papers_method_is_asked_for(net_turn, counted):
    # 10 ms turning at −0.2 rad/s, then rocking back at +0.05 rad/s: 1.5 mrad net; the paper's ∫|ω̄| dt counts
    # 2.5 mrad, the rock back as more turning
    rot = RotationalSlip(math.radians(30), 3.0, ContactEstimate(0.5, 0.005), 3.0,
                         RotationalSlipConfig(net_turn=net_turn))
    rot.step((2.0, 0.0, 0.0), (0.0, 0.0, -0.2), 0.01)
    rot.step((2.0, 0.0, 0.0), (0.0, 0.0, 0.05), 0.01)
    assert rot.theta == pytest.approx(counted, abs=1e-15)
