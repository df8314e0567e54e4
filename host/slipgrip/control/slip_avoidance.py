"""Slip-avoidance (paper Sec. "Slip-Avoidance"): the least grasp force that holds the measured load on the
elliptic limit surface, times a safety margin, plus a term that reacts to slip, with an exponential decay
downwards only (a rising demand passes at once).

    f_t = ‖(f̄_x, f̄_y)‖,  S = diag(1, 1, r̄),  γ_t = (f_t + ε)/(‖S⁻¹f̄‖ + ε),  γ_τ = (|τ̄|/r̄ + ε)/(‖S⁻¹f̄‖ + ε)
    f_n,t = f_t/(μ̄_c γ_t),  f_n,τ = |τ̄|/(μ̄_c r̄ γ_τ)
    f_n,c = γ_s max(f_n,t, f_n,τ, f_n,s,min) + k_P,s ‖S v̄‖
    f_d = min(f_n,c if it rises, else α_s f_d + (1 − α_s) f_n,c;  max_force)

The clamp is on the controller's own state f_d, so after a demand above max_force the decay starts from
max_force, not from the demand.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slipgrip._core import ffi, lib
from slipgrip.control._fields import c_config, c_contact, decay_factor, nonnegative, positive, validate


@dataclass(frozen=True)
class ContactEstimate:
    """Average of the two fingers' estimates (Coulomb coefficient, rim radius in m)."""

    mu_c: float
    r: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mu_c) and self.mu_c > 0):
            raise ValueError(f"mu_c must be > 0, got {self.mu_c}")
        if not (math.isfinite(self.r) and self.r > 0):
            raise ValueError(f"r must be a radius > 0 in m, got {self.r}")


@dataclass(frozen=True)
class SlipAvoidanceConfig:
    """Paper Tab. "Slip-aware control parameters". Every field is checked on construction (ValueError naming
    it, its value and the allowed range)."""

    gamma_s: float = positive(2.0, "dimensionless safety margin")
    k_p_s: float = nonnegative(100.0, "N·s/m: N per m/s of slip")
    f_n_s_min: float = nonnegative(2.0, "N, lower limit of the holding force")
    alpha_s: float = decay_factor(0.95)  # decay per update (the table's α)
    eps: float = positive(1e-5, "N, keeps the load ratios finite at no load")
    max_force: float = positive(45.0, "N: f_d never exceeds it, the gripper's limit (SessionConfig.max_force)")

    def __post_init__(self) -> None:
        validate(self)


class SlipAvoidance:
    """step(f̄, v̄) → desired grasp force f_d (N, ≤ config.max_force), at the velocity-sensor rate (~120 Hz);
    `initial` (N) is clamped to max_force too. The step is slip.c's (`c`, an sg_avoid_t), the one the servo
    runs."""

    def __init__(self, contact: ContactEstimate, config: SlipAvoidanceConfig | None = None,
                 initial: float | None = None) -> None:
        self.contact = contact
        self.config = config or SlipAvoidanceConfig()
        self.c = ffi.new("sg_avoid_t *")
        lib.sg_avoid_init(self.c, c_config(self.config, "sg_avoid_config_t"), c_contact(contact),
                          math.nan if initial is None else float(initial))

    @property
    def f_d(self) -> float:
        """The last output, N."""
        return float(self.c.f_d)

    def demand(self, f_bar, v_bar) -> float:
        """f_n,c for the average wrench f̄ = (f_x, f_y, τ) (N, N·m) and slip v̄ = (v_x, v_y, ω) in {M}."""
        f, v = triples(f_bar, v_bar)
        return float(lib.sg_avoid_demand(self.c, f, v))

    def step(self, f_bar, v_bar) -> float:
        f, v = triples(f_bar, v_bar)
        return float(lib.sg_avoid_step(self.c, f, v))


def triples(f_bar, v_bar) -> tuple[list[float], list[float]]:
    """f̄ and v̄ as two finite planar triples (lists of 3 floats for the C steps); ValueError otherwise."""
    f = np.asarray(f_bar, dtype=float)
    v = np.asarray(v_bar, dtype=float)
    if f.shape != (3,) or v.shape != (3,) or not (np.all(np.isfinite(f)) and np.all(np.isfinite(v))):
        raise ValueError(f"f_bar and v_bar must be finite (3,) triples, got {f!r} and {v!r}")
    return f.tolist(), v.tolist()
