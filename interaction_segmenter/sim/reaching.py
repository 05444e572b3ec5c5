"""Curved reaching demonstrations to a target (the SEDS tests' ground truth).

Each reach follows a minimum-jerk timing s(t) along the straight line from its start to the
target plus a sideways bow sin(pi s) * bow perpendicular to the line, so it ends exactly at the
target with zero velocity and leaves it by a curved path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def curved_reaches(
    starts: FloatArray,
    target: FloatArray,
    samples: int = 200,
    bow: float = 0.3,
    seed: int = 0,
) -> list[FloatArray]:
    """One (samples, 3) reach per start; bow is the sideways bulge as a fraction of the length."""
    rng = np.random.default_rng(seed)
    tau = np.linspace(0.0, 1.0, samples)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    reaches = []
    for start in np.asarray(starts, dtype=np.float64):
        line = target - start
        length = float(np.linalg.norm(line))
        side = np.cross(line, rng.normal(size=3))
        side *= bow * length / np.linalg.norm(side)
        path = start + s[:, None] * line + np.sin(np.pi * s)[:, None] * side
        reaches.append(np.asarray(path))
    return reaches
