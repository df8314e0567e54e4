"""Rotational slip control (paper Sec. "Rotational Slip Control") and hinge mode (Sec. "Hinge Mode").

Rotational: the gripper stays still and gravity turns an off-centre object in the grasp along θ_d(t):
    ω_c = ω_d + k_P,ω (θ_d − θ),  θ = |∫ω̄ dt|,  e_ω = ω_c − |ω̄|
    f_n,c = f_τ − k_P,τ f_τ e_ω − k_I,τ ∫e_ω dt + k_D,τ f_τ dω_a/dt
    f_τ ← α f_τ + (1 − α) |τ̄|/(μ̄_c r̄ γ_τ) while |dω̄/dt| < 0.1 (held otherwise)
    f_d = max(f_n,c, max(f̄_t, f̄_t at the start)/μ̄_c, f_n,min), with dω_a/dt low-passed (see step)
The paper integrates θ = ∫|ω̄| dt; by default we take the net turn (RotationalSlipConfig.net_turn): in
stick-slip the object rocks back after each burst, and ∫|ω̄| counts that as turning (on the case the demo's
rotation stopped at 29° counted, 28° turned).
Hinge: the object turns freely while linear slip is prevented: f_d = γ_h f̄_t/μ̄_c + k_P,h v̄_t.
Both decay decreases of f_d and clamp their own state f_d to max_force, so after a demand above max_force
the decay starts from max_force, not from the demand.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from slipgrip._core import ffi, lib
from slipgrip.control._fields import c_config, c_contact, decay_factor, nonnegative, positive, validate
from slipgrip.control.slip_avoidance import ContactEstimate, triples
from slipgrip.control.trajectory import Trapezoid


@dataclass(frozen=True)
class RotationalSlipConfig:
    """Paper Tab. "Slip-aware control parameters"; bounds and tolerances are ours. Every field is checked on
    construction (ValueError naming it, its value and the allowed range)."""

    k_p_w: float = nonnegative(2.0, "1/s: rad/s of commanded rate per rad behind")
    k_p_tau: float = nonnegative(2.0, "s/rad: relative force change per rad/s of rate error")
    k_i_tau: float = positive(40.0, "N/rad: N per rad of integrated rate error")
    k_d_tau: float = nonnegative(0.05, "s²/rad: relative force change per rad/s² of angular acceleration")
    alpha: float = decay_factor(0.95)  # low-pass of the torque-holding force f_τ per step
    f_n_min: float = nonnegative(0.9, "N")
    eps: float = positive(1e-5, "N, keeps the load ratio finite at no load")
    integral_limit: float = nonnegative(20.0, "N: |k_I,τ ∫e_ω| is clamped (anti-windup)")
    tolerance: float = nonnegative(math.radians(1.0), "rad: target reached")
    still_speed: float = nonnegative(0.02, "rad/s: \"not turning\"")
    # still this long after the trajectory time, at the force floor max(f̄_t, f̄_t at the start)/μ̄_c or f_n,min
    # (nothing left to let it turn on) → done short of the target
    settle_time: float = nonnegative(0.1, "s: still this long at the floor after the trajectory time → done")
    derivative_cutoff_hz: float = nonnegative(10.0, "Hz: low-pass on dω_a/dt and the \"still moving\" test; 0: raw")
    # Decreases of f_d decay by this factor per step (0: at once). The paper's grasp loop was near-perfect;
    # ours undershoots a step from ~15 N down to ~1 N, the pads let go and the object drops: on the plastic
    # object the law limit-cycles at ~7 Hz between 1.2 and 20 N without it (0/5 demos, 5/5 with 0.75).
    decay: float = decay_factor(0.75)
    max_force: float = positive(45.0, "N: f_d never exceeds it, the gripper's limit (SessionConfig.max_force)")
    # True: θ = |∫ω̄ dt|, the net turn (ours); False: the paper's θ = ∫|ω̄| dt, which counts the rocking of
    # stick-slip as turning
    net_turn: bool = True

    def __post_init__(self) -> None:
        validate(self)


class RotationalSlip:
    """step(f̄, v̄, dt) → (f_d in N, ≤ config.max_force; done); angle in rad (> 0), duration in s; f_start (N)
    starts f_d, clamped to max_force. The step is slip.c's (`c`, an sg_rotational_slip_t), the one the servo
    runs; t (s), theta (rad), f_tau, f_d (N) and done read its state."""

    def __init__(self, angle: float, duration: float, contact: ContactEstimate, f_start: float,
                 config: RotationalSlipConfig | None = None) -> None:
        if not (math.isfinite(angle) and angle > 0):
            raise ValueError(f"angle must be > 0 rad, got {angle}")
        if not (math.isfinite(f_start) and f_start > 0):
            raise ValueError(f"f_start (the holding force, N) must be > 0, got {f_start}")
        Trapezoid(angle, duration)  # refuses a duration that is not finite and > 0 (the C step follows it)
        self.contact = contact
        self.config = config or RotationalSlipConfig()
        self.c = ffi.new("sg_rotational_slip_t *")
        lib.sg_rotational_slip_init(self.c, c_config(self.config, "sg_rotational_slip_config_t"),
                                    c_contact(contact), float(angle), float(duration), float(f_start))

    t = property(lambda self: float(self.c.t), doc="s since the start")
    theta = property(lambda self: float(self.c.theta), doc="rad turned, as the velocity sensors measure it")
    f_tau = property(lambda self: float(self.c.f_tau), doc="N, the torque-holding force estimate")
    f_d = property(lambda self: float(self.c.f_d), doc="N, the last output")
    done = property(lambda self: bool(self.c.done))

    def step(self, f_bar, v_bar, dt: float) -> tuple[float, bool]:
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be > 0 s, got {dt}")
        f, v = triples(f_bar, v_bar)
        return float(lib.sg_rotational_slip_step(self.c, f, v, dt)), self.done


@dataclass(frozen=True)
class HingeConfig:
    """Hinge mode's parameters. Every field is checked on construction (ValueError naming it, its value and
    the allowed range)."""

    gamma_h: float = positive(1.4, "dimensionless safety margin against linear slip")
    k_p_h: float = nonnegative(100.0, "N·s/m: N per m/s of linear slip")
    f_n_min: float = nonnegative(0.9, "N: the paper's f_d = max(f_n,c, f_n,min)")
    alpha: float = decay_factor(0.95)  # decay of decreases per step (slip-avoidance's α_s); 0 follows at once
    max_force: float = positive(45.0, "N: f_d never exceeds it, the gripper's limit (SessionConfig.max_force)")

    def __post_init__(self) -> None:
        validate(self)


class Hinge:
    """step(f̄, v̄) → f_d = max(γ_h f̄_t/μ̄_c + k_P,h v̄_t, f_n,min): just enough force against linear slip;
    the object may turn. Decreases pass through slip-avoidance's exponential decay (config.alpha); f_d (N,
    `initial` too) is clamped to config.max_force. The step is slip.c's (`c`, an sg_hinge_t)."""

    def __init__(self, contact: ContactEstimate, config: HingeConfig | None = None, initial: float = 0.0) -> None:
        self.contact = contact
        self.config = config or HingeConfig()
        self.c = ffi.new("sg_hinge_t *")
        lib.sg_hinge_init(self.c, c_config(self.config, "sg_hinge_config_t"), c_contact(contact), float(initial))

    f_d = property(lambda self: float(self.c.f_d), doc="N, the last output")

    def step(self, f_bar, v_bar) -> float:
        f, v = triples(f_bar, v_bar)
        return float(lib.sg_hinge_step(self.c, f, v))
