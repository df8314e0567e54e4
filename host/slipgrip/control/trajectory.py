"""Motion profiles in SI units: a smooth point-to-point profile (minimum jerk) and a trapezoidal velocity
profile, each giving position, velocity and acceleration at any time."""
from __future__ import annotations

import math
from dataclasses import dataclass


def _check(distance: float, duration: float) -> None:
    if not math.isfinite(distance):
        raise ValueError(f"distance must be finite, got {distance}")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a finite number of seconds > 0, got {duration}")


@dataclass(frozen=True)
class MinimumJerk:
    """s(t) from 0 to `distance` in `duration` with zero velocity and acceleration at both ends."""

    distance: float
    duration: float

    def __post_init__(self) -> None:
        _check(self.distance, self.duration)

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(position, velocity, acceleration) at time t (clamped to the ends outside [0, duration])."""
        T, d = self.duration, self.distance
        if t <= 0:
            return 0.0, 0.0, 0.0
        if t >= T:
            return d, 0.0, 0.0
        x = t / T
        s = d * (10 * x**3 - 15 * x**4 + 6 * x**5)
        v = d / T * (30 * x**2 - 60 * x**3 + 30 * x**4)
        a = d / T**2 * (60 * x - 180 * x**2 + 120 * x**3)
        return s, v, a


@dataclass(frozen=True)
class Trapezoid:
    """Trapezoidal velocity: accelerate for `ramp` of the duration, cruise, decelerate (paper's linear slip)."""

    distance: float
    duration: float
    ramp: float = 0.25  # fraction of the duration spent accelerating (and as much decelerating), (0, 0.5]

    def __post_init__(self) -> None:
        _check(self.distance, self.duration)
        if not 0 < self.ramp <= 0.5:
            raise ValueError(f"ramp must be a fraction in (0, 0.5], got {self.ramp}")

    @property
    def peak_velocity(self) -> float:
        return self.distance / (self.duration * (1 - self.ramp))

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(position, velocity, acceleration) at time t (clamped to the ends outside [0, duration]): slip.c's
        sg_trapezoid_at, the profile the slip controllers follow in the servo."""
        from slipgrip._core import ffi, lib

        out = ffi.new("double[3]")
        lib.sg_trapezoid_at(ffi.new("sg_trapezoid_t *", (self.distance, self.duration, self.ramp)), t, out)
        return out[0], out[1], out[2]
