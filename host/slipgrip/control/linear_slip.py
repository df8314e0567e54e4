"""Linear slip control (paper Sec. "Linear Slip Control"): let the object slide a distance along gravity on
a trapezoidal trajectory by modulating the grasp force.

    v_c = v_d + k_P,v (p_d − p),  p = ∫ ‖(v̄_x, v̄_y)‖ dt
    f_n,c = f_s − k_P,l f_s (v_c − v̄_t) − k_I,l ∫(v_c − v̄_t) dt + k_D,l f_s dv̄_t/dt
    f_s ← α f_s + (1 − α) f̄_t/μ̄_c while dv̄_t/dt < 0.1 (held otherwise)
    f_d = min(max(f_n,c, f_n,min), max_force)

Done (hand over to slip-avoidance) when the target is reached (within `tolerance`), when the trajectory time
has run out and the object is past the target, or when the time has run out and the object has stood still
(slower than `still_speed`) for `settle_time` short of the target while f_n,c is at f_n,min (nothing left to
let it go on: in stick-slip it stands still between bursts while the force is still coming down). The wait
matters for fast trajectories:
an object that overshot the commanded velocity is stopped by a force spike, and the gripper needs about a
force-loop settling time to release it again, after which v_c = k_P,v (p_d − p) lets it finish the slide
(the paper's 0.1 s slide takes 0.17 s)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from slipgrip._core import ffi, lib
from slipgrip.control._fields import c_config, c_contact, decay_factor, nonnegative, positive, validate
from slipgrip.control.slip_avoidance import ContactEstimate, triples
from slipgrip.control.trajectory import Trapezoid


@dataclass(frozen=True)
class LinearSlipConfig:
    """Paper Tab. "Slip-aware control parameters"; the bounds and tolerances are ours. Every field is checked
    on construction (ValueError naming it, its value and the allowed range)."""

    k_p_v: float = nonnegative(2.0, "1/s: m/s of commanded velocity per m behind")
    k_p_l: float = nonnegative(50.0, "s/m: relative force change per m/s of velocity error")
    k_i_l: float = positive(1000.0, "N/m: N per m of integrated velocity error")
    k_d_l: float = nonnegative(0.1, "s²/m: relative force change per m/s² of slip acceleration")
    alpha: float = decay_factor(0.95)  # low-pass of the holding-force estimate f_s per step
    f_n_min: float = nonnegative(0.9, "N")
    integral_limit: float = nonnegative(20.0, "N: |k_I,l ∫e| is clamped (anti-windup)")
    tolerance: float = nonnegative(1e-3, "m: target reached")
    still_speed: float = nonnegative(2e-3, "m/s: \"not moving\"")
    # s: still this long, at f_n,min, after the trajectory time → give up short of the target (≈ the force
    # loop's settling time, the paper's t_s of 0.07–0.1 s)
    settle_time: float = nonnegative(0.1, "s")
    max_force: float = positive(45.0, "N: f_d never exceeds it, the gripper's limit (SessionConfig.max_force)")

    def __post_init__(self) -> None:
        validate(self)


class LinearSlip:
    """step(f̄, v̄, dt) → (f_d in N, ≤ config.max_force; done). f̄ = (f_x, f_y, τ), v̄ = (v_x, v_y, ω) in {M};
    dt in s. The step is slip.c's (`c`, an sg_linear_slip_t), the one the servo runs; t (s), p (m), f_s (N)
    and done read its state."""

    def __init__(self, distance: float, duration: float, contact: ContactEstimate, f_start: float,
                 config: LinearSlipConfig | None = None) -> None:
        if not (math.isfinite(distance) and distance > 0):
            raise ValueError(f"distance must be > 0 m, got {distance}")
        if not (math.isfinite(f_start) and f_start > 0):
            raise ValueError(f"f_start (the holding force, N) must be > 0, got {f_start}")
        Trapezoid(distance, duration)  # refuses a duration that is not finite and > 0 (the C step follows it)
        self.contact = contact
        self.config = config or LinearSlipConfig()
        self.c = ffi.new("sg_linear_slip_t *")
        lib.sg_linear_slip_init(self.c, c_config(self.config, "sg_linear_slip_config_t"), c_contact(contact),
                                float(distance), float(duration), float(f_start))

    t = property(lambda self: float(self.c.t), doc="s since the start")
    p = property(lambda self: float(self.c.p), doc="m slid, as the velocity sensors measure it")
    f_s = property(lambda self: float(self.c.f_s), doc="N, the holding-force estimate")
    done = property(lambda self: bool(self.c.done))

    def step(self, f_bar, v_bar, dt: float) -> tuple[float, bool]:
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be > 0 s, got {dt}")
        f, v = triples(f_bar, v_bar)
        return float(lib.sg_linear_slip_step(self.c, f, v, dt)), self.done
