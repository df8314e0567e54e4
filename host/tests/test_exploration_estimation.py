"""The paper's estimation procedure end to end on the plant: the exploration moves of the simulated arm,
the object against the table, both F/T sensors and both velocity-sensor firmwares, Alg. 1 and Alg. 2."""
import pytest
from conftest import check_finger_mu_c, contact_truth, stribeck_radius_bias

from slipgrip._core import ffi, lib
from slipgrip.experiments import estimation
from slipgrip.experiments.step_response import AlignedPlants


@pytest.fixture(scope="module")
def plants():
    return AlignedPlants()


@pytest.mark.parametrize("name", ["wood", "case", "plastic"])
def test_linear_exploration_estimates_the_objects_friction(plants, name):
    """Alg. 1 per finger on its own F/T sensor and velocity sensor recovers the preset's friction."""
    log = estimation.explore(plants, name)
    truth = ffi.new("sg_plant_object_config_t *")
    lib.sg_plant_object_preset(name.encode(), truth)
    f = truth.finger[0]
    for finger in (0, 1):
        est = estimation.estimate_linear(log, finger)
        print(name, finger, est)
        check_finger_mu_c(est.mu_c, name)  # the Stribeck rise left at v_min above, 4σ either side
        assert f.mu_c * 0.95 <= est.mu_s <= f.mu_s * 1.15
        assert est.mu_v == pytest.approx(f.mu_v, abs=0.5)
        assert est.n_sliding >= 20


@pytest.mark.parametrize("name", ["wood", "case", "plastic"])
def test_rotational_exploration_estimates_the_rim_radius(plants, name):
    """Alg. 2 per finger: the table holds the object while the wrist turns 10° and back, so the pads turn
    on it; r = a/μ_c from the μ_τ(ω) regression recovers the contact's rim radius. The band, per finger:
    below, at most 2.0 % from the tangential load a kept sample may carry (estimation.estimate_radius:
    √(1 − 0.2²)); above, at most the Stribeck rise at the slowest kept samples (conftest.stribeck_radius_bias:
    +2.1 % case, +2.4 % plastic, +5.6 % wood); either side 4σ of the sensor noise, σ = 0.8 %: the F/T noise
    (0.5 mN·m per 1 kHz record, ≈ 8 records per 8.3 ms window: 0.035 mm of μ_τ per sample at 5 N) through
    the regression over the ≈ 90 windows of the exploration (intercept error 0.29 of one sample's) gives
    0.36 %, and the 24 seeded explorations of the four objects scatter 0.3–0.8 % per finger."""
    log = estimation.explore(plants, name)
    truth = contact_truth(name)
    noise = 4 * 0.008
    for finger, est in enumerate(estimation.estimate(log)):
        print(name, finger, est.r, truth.r)
        assert 1.0 - 0.020 - noise <= est.r / truth.r <= 1.0 + stribeck_radius_bias(name) + noise
