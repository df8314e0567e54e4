"""Fault injection on the virtual devices, each asserting the documented behaviour: nothing unsafe is
commanded, the fault is reported, the system recovers. (They need the virtual devices' switches.)"""
import numpy as np
import pytest

from conftest import need_virtual
from slipgrip._core import lib
from slipgrip.control.slip_avoidance import ContactEstimate
from slipgrip.session import OPEN_LOOP, Gripper

CASE = ContactEstimate(0.50, 0.0057)


@pytest.fixture
def held(hardware):
    """A session holding the case (slip-avoidance, lifted 30 mm) on the virtual plant."""
    need_virtual(hardware, "fault injection")
    vp = hardware["virtual"]
    g = Gripper.open(hardware["gripper"], hardware["ft"], hardware["velsense"], robot=vp.robot)
    g.rt.plant = vp.plant
    g.bias_ft()
    g.grasp(5.0)
    g.state.contact = CASE
    g.lift(0.03, 0.5)
    g.hold(0.3)
    yield g, vp
    try:
        vp.robot.move((0.0, 0.0, -0.03), 0.5)  # back down: the object stands on the table again
        g.mode = "hold"
        g.run(0.7)
        g.release()
    finally:
        g.close()


def _voltages(g, since: float) -> np.ndarray:
    return np.array([row[4] for row in g.state.log if row[0] >= since])


def test_dropped_and_corrupted_bytes(held, measure):
    g, vp = held
    t0 = g.rt.now()
    x0 = vp.plant.object_pose[0]
    vp.gripper.set_line_faults(drop_ppm=3000, flip_ppm=3000, seed=7)
    try:
        g.hold(1.5)
    finally:
        vp.gripper.set_line_faults(0, 0)
    faulted = vp.gripper.faulted_bytes()
    host = g.rt.gripper.link.counters
    telemetry = g.rt.gripper.telemetry(timeout=0.5)
    measure(faulted_bytes=faulted, host_crc_errors=host["crc_errors"], host_cobs_errors=host["cobs_errors"],
            device_rx_errors=telemetry.rx_errors, moved_mm=round((vp.plant.object_pose[0] - x0) * 1e3, 2))
    assert faulted > 0 and host["crc_errors"] + host["cobs_errors"] > 0 and telemetry.rx_errors > 0
    assert abs(vp.plant.object_pose[0] - x0) < 0.002  # still held
    assert np.all(np.abs(_voltages(g, t0)) <= 20.0)  # nothing beyond the setpoint path's limit


def test_unplug_and_replug_the_gripper(held, measure):
    g, vp = held
    vp.gripper.unplug()
    t_unplug = g.rt.now()
    g.hold(0.5)  # the host keeps its loop; the firmware's watchdog holds the object meanwhile
    app = vp.gripper.run_locked(lambda plant: (int(plant.c.board.app.state), float(plant.c.board.app.applied_voltage),
                                               int(plant.c.board.app.flags)))
    held_while_unplugged = float(vp.plant.object_pose[0])
    vp.gripper.replug()
    g.hold(1.0)
    events = [e.text for e in g.state.events if e.time >= t_unplug]
    back = [e for e in g.state.events if e.time >= t_unplug and "re-armed" in e.text]
    measure(watchdog_state=app[0], watchdog_voltage=round(app[1], 2), reconnects=g.rt.gripper.link.reconnects,
            back_after_s=back[0].text.split("after ")[1].split(" s")[0] if back else None)
    assert app[0] == 4 and app[2] & 32 and -3.0 <= app[1] < 0  # WATCHDOG, holding within hold_v_max
    assert any("link down" in t for t in events) and back, events
    assert g.rt.gripper.telemetry(timeout=0.5).state == 3  # armed again
    assert abs(vp.plant.object_pose[0] - held_while_unplugged) < 0.002
    assert g.force > 3.0


def test_ft_loss_and_reordering(held, measure):
    g, vp = held
    for box in vp.ft:
        box.drop_rate, box.reorder_rate = 0.2, 0.1
    try:
        x0 = vp.plant.object_pose[0]
        g.hold(1.0)
    finally:
        for box in vp.ft:
            box.drop_rate = box.reorder_rate = 0.0
    stats = [c.stats() for c in g.rt.ft]
    measure(lost=[s.lost for s in stats], out_of_order=[getattr(s, "out_of_order", None) for s in stats])
    assert all(s.lost > 0 for s in stats)
    assert abs(vp.plant.object_pose[0] - x0) < 0.002
    assert not [e for e in g.state.events if e.kind == "dropped"]


def test_ft_stream_stops_then_open_loop_hold(held, measure):
    g, vp = held
    t0 = g.rt.now()
    i0 = len(g.state.log)
    for box in vp.ft:
        box.drop_rate = 1.0
    try:
        g.hold(0.5)
    finally:
        for box in vp.ft:
            box.drop_rate = 0.0
    g.hold(0.5)
    texts = [e.text for e in g.state.events if e.time >= t0]
    v = _voltages(g, t0 + 0.1)
    # the supervisor's limit: open loop on the first tick at which the newest record is older than
    # ft_max_age; that tick comes at most one period later, plus however late the tick itself ran
    first = next(i for i in range(i0, len(g.tick_flags)) if g.tick_flags[i] & OPEN_LOOP)
    age, late = g.tick_ft_age[first], g.tick_late[first]
    measure(events=texts[:3], stale_detected_at_ms=round(age * 1e3, 2), tick_late_ms=round(late * 1e3, 3))
    assert g.config.ft_max_age < age <= g.config.ft_max_age + g.config.period + late + 1e-6
    assert not any(f & OPEN_LOOP for f in g.tick_flags[i0:first])
    assert any("F/T data stale: open-loop" in t for t in texts) and any("fresh again" in t for t in texts)
    stale = v[: int(0.3 / g.config.period)]
    assert np.ptp(stale) < 0.05 and np.all(stale < 0)  # a steady closing voltage, not a PI winding up


def _chips(vp, finger: int):
    return vp.plant.c.velsense[finger].chip


def test_one_chip_off_the_object_is_rejected(held, measure):
    g, vp = held
    vp.gripper.run_locked(lambda plant: lib.sg_sim_paw3205_set_tracking(_chips(vp, 0) + 2, 0))
    try:
        measured = g.slide(0.010, 1.5)
    finally:
        vp.gripper.run_locked(lambda plant: lib.sg_sim_paw3205_set_tracking(_chips(vp, 0) + 2, 1))
    telemetry = g.rt.velsense[0].link.latest("velsense_telemetry")
    measure(measured_mm=round(measured * 1e3, 2), used_mask=telemetry.used_mask)
    assert not [e for e in g.state.events if e.kind in ("fallback", "dropped")]
    assert measured == pytest.approx(0.010, abs=0.004)


def test_two_chips_lost_falls_back_to_hold(held, measure):
    g, vp = held
    for chip in (0, 1):
        vp.gripper.run_locked(lambda plant, c=chip: lib.sg_sim_paw3205_set_dead(_chips(vp, 0) + c, 1))
    try:
        g.slide(0.02, 2.0)
    finally:
        for chip in (0, 1):
            vp.gripper.run_locked(lambda plant, c=chip: lib.sg_sim_paw3205_set_dead(_chips(vp, 0) + c, 0))
    reasons = [e.text for e in g.state.events if e.kind == "fallback"]
    measure(fallback=reasons[:1])
    assert any("fewer than two valid chips" in r for r in reasons) and g.mode == "hold"
    assert not [e for e in g.state.events if e.kind == "dropped"]
