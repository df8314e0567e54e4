"""The plant's contact of a preset object and the bands a session's contact estimate must fall in, derived
from the estimation's known biases and its measured spread. Self-contained (no conftest), so the host tests
(through conftest) and the HIL tests on the virtual devices import it."""
import math
from types import SimpleNamespace

import numpy as np


def contact_truth(name: str) -> SimpleNamespace:
    """The plant's contact of preset object `name` (finger 1's sg_friction_config_t; both fingers carry the
    same): mu_s, mu_c, mu_v (s/m), v_s (m/s), gamma and the rim radius r (m) the estimation should find."""
    from slipgrip._core import ffi, lib

    cfg = ffi.new("sg_plant_object_config_t *")
    if lib.sg_plant_object_preset(name.encode(), cfg) != lib.SG_OK:
        raise ValueError(f"no preset object {name!r}")
    f = cfg.finger[0]
    return SimpleNamespace(**{k: float(getattr(f, k)) for k in ("mu_s", "mu_c", "mu_v", "v_s", "gamma", "r")})


def stribeck_radius_bias(name: str, theta_e: float = math.radians(10), t_theta: float = 0.5,
                         window: float = 1 / 120, omega_min: float = 0.1) -> float:
    """Upper bound of Alg. 2's relative error in r from the Stribeck rise of friction at its slowest samples,
    on preset `name`: the paper's rotational exploration (θ_e in t_θ, minimum jerk, there and back) sampled
    once per velocity window, every window with |ω| ≥ ω_min after one that also had it kept, each sample at
    the steady sliding torque μ_τ = r g(r|ω|) + μ_v r²|ω| with g(v) = μ_c + (μ_s − μ_c) exp(−(v/v_s)^γ), and
    the regression's intercept over μ_c compared with r. The plant's bristles lag behind the steady value as
    the rotation slows, so the real bias lies between 0 and this (≈ 40 % of it on the presets)."""
    f = contact_truth(name)
    t = np.arange(0.0, t_theta, window) / t_theta
    omega = theta_e / t_theta * (30 * t**2 - 60 * t**3 + 30 * t**4)
    w = omega[1:][(omega[1:] >= omega_min) & (omega[:-1] >= omega_min)]
    w = np.r_[w, w]  # there and back
    g = f.mu_c + (f.mu_s - f.mu_c) * np.exp(-(f.r * w / f.v_s) ** f.gamma)
    _, a = np.polyfit(w, f.r * g + f.mu_v * f.r**2 * w, 1)
    return float(a / f.mu_c / f.r - 1.0)


#: Spread (1σ) of a session's estimates, the two fingers averaged, in lockstep: μ_c 0.4 % (the F/T noise
#: alone, 0.03 N per 1 kHz record averaged over each 8.3 ms window, through the regression over ≈ 77 sliding
#: windows, gives 0.09 %; 12 seeds of each preset scatter 0.21–0.38 %), r 0.7 % (F/T noise alone 0.25 %;
#: 12 seeds scatter 0.53–0.72 %).
MU_SPREAD, R_SPREAD = 0.004, 0.007

#: Spread (1σ) of the session's estimates on devices in real time, the two fingers averaged: μ_c 0.8 %, r 1.5 %:
#: twice lockstep's (MU_SPREAD, R_SPREAD), for what real time adds: the two boards' windows out of
#: phase (each window paired with the F/T ticks of its own span on the host's clock), and the arm staged by an
#: interpreter thread that may wait for its turn (the pump carries the wrist's motion on in between). 8 runs
#: with the machine otherwise loaded (load average 3.0–3.2 on 2 cores): μ_c −0.7…+0.1 %, r −1.8…+2.4 %.
RT_MU_SPREAD, RT_R_SPREAD = 0.008, 0.015


def check_finger_mu_c(mu_c: float, name: str, spread: float = MU_SPREAD * math.sqrt(2)) -> None:
    """Asserts one finger's Alg. 1 μ_c against the plant's μ_c of preset `name` with check_contact_estimate's
    band for μ_c; one finger's spread is √2 that of the two fingers' mean (their F/T and velocity noise is
    independent)."""
    f = contact_truth(name)
    mu_rise = (f.mu_s - f.mu_c) * math.exp(-((2e-3 / f.v_s) ** f.gamma)) / f.mu_c
    assert -4 * spread <= mu_c / f.mu_c - 1 <= mu_rise + 4 * spread, (name, mu_c, f.mu_c)


def check_contact_estimate(mu_c: float, r: float, name: str, mu_spread: float = MU_SPREAD,
                           r_spread: float = R_SPREAD) -> None:
    """Asserts a session's contact estimate (μ_c, r in m) against the plant's contact of preset `name`, each
    within 4 spreads of its systematic range: μ_c above by at most the Stribeck rise left at Alg. 1's
    v_min = 2 mm/s ((μ_s − μ_c) e^(−(v_min/v_s)^γ): ≤ 0.3 % on the presets); r below by at most the 2.0 % a
    kept tangential load may take (estimation.estimate_radius), above by at most stribeck_radius_bias."""
    f = contact_truth(name)
    mu_rise = (f.mu_s - f.mu_c) * math.exp(-((2e-3 / f.v_s) ** f.gamma)) / f.mu_c
    assert -4 * mu_spread <= mu_c / f.mu_c - 1 <= mu_rise + 4 * mu_spread, (mu_c, f.mu_c)
    assert -0.020 - 4 * r_spread <= r / f.r - 1 <= stribeck_radius_bias(name) + 4 * r_spread, (r, f.r)
