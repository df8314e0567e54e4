"""The Gripper session on the simulated plant: the paper's final demonstration sequence, each step checked
against the plant's ground truth (true normal force, object pose)."""
import math

import pytest
from conftest import check_contact_estimate

from slipgrip.control.linear_slip import LinearSlipConfig
from slipgrip.session import Gripper, SessionConfig

#: the grasp force settles into ±2 % of its target (the paper's settling band, Tab. step response: within
#: 0.08 s on the case; grasp() returns 0.2 s after 90 %)
SETTLED = 0.02
#: held objects stay put: slip-avoidance keeps a margin of γ_s = 2 over the load, so only the bristles deflect
#: (m g/(2 σ0 f_n) = 1.7 µm for the case at 4 N); a slip at gravity's acceleration passes 0.1 mm in 4.5 ms
HELD_SLIP = 1e-4
#: the velocity sensors' displacement error on the paper's rig: ≈ 2 % over 100 mm
SENSOR_LINEAR = 0.02


def test_grasp_estimate_lift_slide_hinge():
    g = Gripper.simulated("case")
    g.bias_ft()
    g.grasp(5.0)
    assert g.rt.plant.c.f_n == pytest.approx(5.0, rel=SETTLED)  # the plant's true normal force
    contact = g.estimate_contact()
    check_contact_estimate(contact.mu_c, contact.r, "case")
    g.lift(0.05, 1.0)
    x0 = g.rt.plant.object_pose[0]
    g.hold(0.5)
    assert abs(g.rt.plant.object_pose[0] - x0) < HELD_SLIP  # held while lifted
    distance, k = 0.020, LinearSlipConfig()
    measured = g.slide(distance, 2.0)
    slid = g.rt.plant.object_pose[0] - x0
    # the controller hands over once its sensors say distance − tolerance (19 mm); the last window it counted
    # may carry a stick-slip burst: up to 0.15 m/s on the case (the object accelerates at g − 2 μ_c f_n,min/m
    # = 3.4 m/s² while the law sits at f_n,min; 8 seeds peaked at 0.11–0.15 m/s), i.e. 0.15/120 = 1.25 mm
    # past it; the truth is the sensors' count within their 2 %
    assert distance - k.tolerance <= measured <= distance - k.tolerance + 0.15 / 120
    assert slid == pytest.approx(measured, abs=SENSOR_LINEAR * distance)
    # hinge: the case is grasped at its centre of gravity, so gravity puts no torque on it: it turns with the
    # wrist, and the hinge law's margin (γ_h = 1.4 over the tangential load) keeps it from sliding more than
    # the slide controller's tolerance; in the grasp it turns less than the rotation controller's tolerance
    before = g.rt.plant.object_pose.copy()
    g.hinge(math.radians(30), 1.5)
    g.hold(0.5)
    after = g.rt.plant.object_pose
    assert abs(after[0] - before[0]) < k.tolerance and abs(after[2] - before[2]) < math.radians(1.0)
    assert g.rt.robot.state().angle == pytest.approx(math.radians(30), abs=1e-9)
    assert not [e for e in g.state.events if e.kind == "dropped"]
    modes = {row[1] for row in g.state.log}
    assert {"grasp", "hold", "slide", "hinge"} <= modes


def test_invalid_velocity_falls_back_to_hold_and_says_why():
    g = Gripper.simulated("case")
    g.grasp(5.0)
    g.estimate_contact()
    g.lift(0.05, 0.5)
    for chip in range(2):  # two chips of finger 1 stop answering: its estimate is no longer valid
        import slipgrip._core as core
        core.lib.sg_sim_paw3205_set_dead(g.rt.plant.c.velsense[0].chip + chip, 1)
    g.slide(0.02, 2.0)
    assert any(e.kind == "fallback" and "fewer than two valid chips" in e.text for e in g.state.events)
    assert g.mode == "hold"


def test_bad_commands_are_refused():
    g = Gripper.simulated("wood")
    with pytest.raises(ValueError, match="force must be"):
        g.grasp(80.0)
    with pytest.raises(RuntimeError, match="no contact estimate"):
        g.hold(0.1)
    g.state.contact = __import__("slipgrip.control.slip_avoidance", fromlist=["x"]).ContactEstimate(0.4, 0.006)
    with pytest.raises(ValueError, match="slide needs"):
        g.slide(-0.01, 1.0)


def test_a_slip_law_asking_beyond_max_force_is_clamped_by_the_session():
    """On the table slip-avoidance asks γ_s·f_n,s,min = 4 N (no load to carry); with max_force 3 N the session
    commands 3 N itself (its controllers are built with its max_force and clamp their own f_d to it), so the
    servo's own clamp (the supervisor's fd_clamped) never has to act, and the plant's true normal force settles
    at 3 N, not 4 N."""
    from slipgrip.control.servo import FLAGS
    from slipgrip.control.slip_avoidance import ContactEstimate
    from slipgrip.session import SessionConfig

    g = Gripper.simulated("case", config=SessionConfig(max_force=3.0))
    g.grasp(2.5)
    g.state.contact = ContactEstimate(0.4, 0.006)
    first = len(g.tick_flags)
    g.hold(0.5)
    assert g.f_d == 3.0
    assert max(row[2] for row in g.state.log) <= 3.0
    assert not any(f & FLAGS["fd_clamped"] for f in g.tick_flags[first:])
    assert g.rt.plant.c.f_n == pytest.approx(3.0, rel=SETTLED)


def test_release_opens_and_homing_notices_an_object_in_the_way():
    g = Gripper.simulated("wood")
    g.grasp(5.0)
    g.release()
    # the plant's truth: the pads are off the object (no penetration, no normal force)
    assert g.rt.plant.c.f_n == 0.0 and g.rt.plant.c.c_p < g.rt.plant.c.contact0 and g.mode == "idle"
    # the released wood block still stands between the fingers: the stroke found is too short
    with pytest.raises(RuntimeError, match="homing failed"):
        g.home()


def test_release_opens_at_the_open_voltage_through_the_configured_k_f():
    """The release sends exactly open_voltage (V > 0 opens), open loop: a negative f_d through the closed-loop
    PI would integrate the error left once the pads are off the object (f_n = 0) up to ±V_max."""
    g = Gripper.simulated("wood", SessionConfig(open_voltage=1.5))
    g.grasp(5.0)
    first = len(g.state.log)
    g.release()
    released = [row for row in g.state.log[first:] if row[1] == "release"]
    assert len(released) >= 100  # 0.3 s at 500 Hz, less the ticks of the mode switch
    voltages = [row[4] for row in released]
    assert voltages == pytest.approx([1.5] * len(voltages), abs=1e-6)
    assert all(row[2] == pytest.approx(-1.5 * g.servo.k_f, rel=1e-6) for row in released)
    for bad in (0.0, -1.0, 12.0):  # only an opening voltage, within what max_force allows (45 N / k_f)
        with pytest.raises(ValueError, match=r"voltage must be in \(0, 11.49\] V"):
            g.open_fingers(bad)


def test_home_finds_the_full_stroke():
    from slipgrip.control.runtime import LockstepRuntime
    from slipgrip.experiments.step_response import AlignedPlants
    from slipgrip.sim.plant import GraspPlantConfig

    g = Gripper(LockstepRuntime(AlignedPlants().new(GraspPlantConfig(object_width=0.0))))
    g.home()
    assert g.readings.gripper.flags & 2
    # the zero and the scale the firmware found, against the plant's geometry: with no object the pads close
    # onto each other at c_p = 0, and the reported opening is both fingers' travel, −2 c_p. Closed, they may
    # differ by what the homing squeeze (home_voltage 1.5 V: 3.9166 N/V · 1.5 = 5.9 N) compressed in the
    # fingers and pads when the zero was taken, 2 · 5.9 N · (1/k1 + 1/k2) = 0.59 mm, and one encoder count
    # (4096 per revolution, 27.5 mm of travel per finger: 13.4 µm of opening). Over the full stroke to the
    # open stop (the drive's max_opening) the change of both agrees within the change of flexion
    # (2 Δf_link/k1) and a count at each end.
    plant = g.rt.plant
    motor = plant.c.board.motor.cfg
    count = 2 * motor.travel_per_rev / plant.c.board.app.board.counts_per_rev
    squeeze = 2 * 3.9166 * 1.5 * (1 / plant.config.k1 + 1 / plant.config.k2)
    closed = (g.readings.gripper.opening, -2 * plant.c.c_p, plant.c.f_link)
    assert closed[0] == pytest.approx(closed[1], abs=squeeze + count)
    g.command_force(-2.0 * 3.9166)  # open at 2 V: the fingers travel to the open stop and rest there
    g.run(1.5)
    assert plant.c.v_p == pytest.approx(0.0, abs=1e-6)
    stroke = -2 * plant.c.c_p - closed[1]
    assert stroke == pytest.approx(motor.max_opening, abs=squeeze + count)  # the full stroke
    flexion = 2 * abs(plant.c.f_link - closed[2]) / plant.config.k1
    assert g.readings.gripper.opening - closed[0] == pytest.approx(stroke, abs=flexion + 2 * count)


@pytest.mark.parametrize("late_every", [0, 3])
def test_a_late_host_does_not_bias_the_estimate(late_every):
    """On devices a late host takes several velocity windows in one step; the estimation still takes each
    window as its own sample, with the F/T wrench of its own span. The boards on their own crystals, their
    windows out of phase (as on a rig), and the lockstep host late every third step by 25 ms (three windows at
    once) during the exploration: the estimate stays within the bands of an on-time one."""
    import dataclasses

    from slipgrip.control.runtime import LockstepRuntime
    from slipgrip.control.servo import ServoConfig
    from slipgrip.experiments.step_response import AlignedPlants
    from slipgrip.sim.objects import grasp_object

    plant = AlignedPlants().new(dataclasses.replace(grasp_object("case"), seed=1, independent_clocks=1))
    g = Gripper(LockstepRuntime(plant, obj="case", config=ServoConfig(priority=0, lock_memory=False)))
    g.bias_ft()
    g.grasp(5.0)
    advance, steps, bunches = g.rt.advance, [0], [0]

    def late_now_and_then(seconds: float, until_window: bool = True) -> None:
        steps[0] += 1
        before = int(g.servo.c.windows[0] + g.servo.c.windows[1])
        if late_every and steps[0] % late_every == 0:
            advance(0.025, until_window=False)
        else:
            advance(seconds, until_window)
        bunches[0] += int(g.servo.c.windows[0] + g.servo.c.windows[1]) - before >= 3
    g.rt.advance = late_now_and_then
    contact = g.estimate_contact()
    g.rt.advance = advance
    print(f"late every {late_every}: {bunches[0]} looks at the servo found ≥ 3 new windows, μ_c {contact.mu_c:.4f}, "
          f"r {contact.r * 1e3:.3f} mm")
    assert (bunches[0] > 20) == bool(late_every)  # the late host did take windows in bunches, the on-time one not
    check_contact_estimate(contact.mu_c, contact.r, "case")
