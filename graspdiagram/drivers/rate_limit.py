"""Joint targets made smooth enough for libfranka's 1 kHz joint position interface: each
cycle the commanded positions move toward the target at most at the velocity limit, speed up
and brake at most at the acceleration limit, and stop at the target without overshoot."""

from __future__ import annotations

import numpy as np

# Franka's joint velocity and acceleration limits (Panda datasheet), scaled down in use
PANDA_V_MAX = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
PANDA_A_MAX = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])


class RateLimiter:
    def __init__(self, q0: np.ndarray, v_max: np.ndarray, a_max: np.ndarray, dt: float = 0.001):
        self.q = np.array(q0, float)
        self.v = np.zeros_like(self.q)
        self._v_max, self._a_max, self._dt = np.asarray(v_max, float), np.asarray(a_max, float), dt

    def step(self, target: np.ndarray) -> np.ndarray:
        """The next commanded positions toward `target`."""
        error = np.asarray(target, float) - self.q
        # the fastest speed from which braking at a_max, one step at a time, stops at the target:
        # v^2 / 2a + v dt / 2 = |error|
        a, dt = self._a_max, self._dt
        braking = a * (np.sqrt(dt * dt / 4.0 + 2.0 * np.abs(error) / a) - dt / 2.0)
        v_wanted = np.sign(error) * np.minimum.reduce([braking, self._v_max, np.abs(error) / self._dt])
        dv = np.clip(v_wanted - self.v, -self._a_max * self._dt, self._a_max * self._dt)
        self.v = self.v + dv
        self.q = self.q + self.v * self._dt
        return self.q.copy()
