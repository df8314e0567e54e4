import os

import numpy as np

from contact_bounds import (MU_SPREAD, R_SPREAD, RT_MU_SPREAD, RT_R_SPREAD,  # noqa: F401 - the tests' names
                            check_contact_estimate, check_finger_mu_c, contact_truth, stribeck_radius_bias)
from hypothesis import HealthCheck, settings

settings.register_profile("default", max_examples=200, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", max_examples=400, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))




def window_gap(g, samples: int = 60, every: float = 0.004) -> float:
    """Median time, s, between a velocity window of finger 1 and the nearest one of finger 2, sampled from
    session `g`'s servo snapshots while it keeps its mode (boards in phase: 0; out of phase: up to 4.2 ms)."""
    arrivals: list[set] = [set(), set()]
    for _ in range(samples):
        g.run(every)
        snap = g.servo.snapshot()
        for k in (0, 1):
            arrivals[k].add(snap.window_arrival_us[k] * 1e-6)
    a, b = np.array(sorted(arrivals[0])[1:-1]), np.array(sorted(arrivals[1])[1:-1])
    return float(np.median(np.min(np.abs(a[:, None] - b[None, :]), axis=1)))
