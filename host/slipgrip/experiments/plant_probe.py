"""What an experiment on the simulated plant needs beside the session: the plant's truth on every tick (the
object's pose, the true normal force, whether the pads are still on the object) and external pushes on the
object (a hand pushing it). Installed between a `Gripper`'s lockstep runtime and its plant, so the session,
its controllers and its sensors run unchanged and cannot see the probe."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Push:
    """A half-sine force pulse on the object: `peak` (N, in {M}) at `point` (m, object frame {O}), from
    `start` for `duration` s (plant clock)."""

    start: float
    duration: float
    peak: tuple[float, float]
    point: tuple[float, float]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"push duration must be > 0 s, got {self.duration}")
        if not all(math.isfinite(v) for v in (*self.peak, *self.point, self.start)):
            raise ValueError(f"push start, peak and point must be finite, got {self.start}, {self.peak}, {self.point}")

    def force(self, t: float) -> tuple[float, float]:
        """The force at plant time t, N."""
        s = (t - self.start) / self.duration
        if not 0.0 <= s <= 1.0:
            return (0.0, 0.0)
        k = math.sin(math.pi * s)
        return (k * self.peak[0], k * self.peak[1])


#: Columns of PlantProbe.truth(): time (s), object pose x, y (m), θ (rad) in {M}, wrist angle φ (rad),
#: true normal force (N), 1 while the pads are on the object's footprint, push force x, y (N, {M}).
TRUTH_COLUMNS = ("t", "x", "y", "theta", "wrist", "f_n", "on_object", "push_x", "push_y")


class PlantProbe:
    """Stands in for the runtime's plant (every other attribute passes through): records the truth after each
    servo period (`after_period`, which makes the lockstep runtime step period by period and set the wrist
    every period) and adds the active push to the external force the runtime sets with `set_wrist`."""

    def __init__(self, plant, robot) -> None:
        self._plant = plant
        self._robot = robot
        self._rows: list[tuple[float, ...]] = []
        self._push: Push | None = None

    @classmethod
    def install(cls, gripper) -> "PlantProbe":
        """Puts a probe between `gripper`'s lockstep runtime and its plant; returns it."""
        runtime = gripper.rt
        if isinstance(runtime.plant, PlantProbe):
            return runtime.plant
        if not hasattr(runtime.plant, "object_pose"):
            raise TypeError("PlantProbe needs a simulated session (a lockstep runtime on a GripperPlant)")
        probe = cls(runtime.plant, runtime.robot)
        runtime.plant = probe
        return probe

    def __getattr__(self, name: str):
        return getattr(self._plant, name)

    @property
    def plant(self):
        return self._plant

    def push(self, push: Push | None) -> None:
        """Starts a push (None: no push)."""
        self._push = push

    def _push_force(self) -> tuple[float, float]:
        return (0.0, 0.0) if self._push is None else self._push.force(self._plant.time_us * 1e-6)

    def set_wrist(self, gravity, wrist_acc=(0.0, 0.0), omega: float = 0.0, alpha: float = 0.0,
                  support=None) -> None:
        f = self._push_force()
        base = (0.0, 0.0) if support is None else support
        self._plant.set_wrist(gravity, wrist_acc, omega, alpha, support=(base[0] + f[0], base[1] + f[1]))
        if self._push is not None:
            self._plant.c.object_in.ext_point[0:2] = [float(p) for p in self._push.point]

    def after_period(self) -> None:
        """Records the truth now (the lockstep runtime calls this after every servo period)."""
        c = self._plant.c
        pose = c.object.pose
        f = self._push_force()
        self._rows.append((self._plant.time_us * 1e-6, pose[0], pose[1], pose[2], self._robot.state().angle,
                           c.f_n, float(c.object.on_object), f[0], f[1]))

    def __len__(self) -> int:
        return len(self._rows)

    def truth(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Rows start:stop of the recorded truth, (n, len(TRUTH_COLUMNS)), in SI units."""
        rows = self._rows[start:stop]
        return np.array(rows, dtype=float).reshape(len(rows), len(TRUTH_COLUMNS))

    def wrist_angle(self) -> float:
        """The wrist's rotation φ about the grasp axis now, rad."""
        return float(self._robot.state().angle)

    def world_angle(self) -> float:
        """The object's orientation in the world, rad: θ + φ, 0 when its x_O axis points along gravity (an
        object with its centre of gravity below the grasp hangs at 0)."""
        return float(self._plant.c.object.pose[2]) + self.wrist_angle()
