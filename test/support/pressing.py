"""Hand-made kinesthetic demonstrations with a known truth: rest, then presses on a surface.

Each press: descend 10 cm to a surface whose height differs per press, press (10 +- 0.5 N, or
the given levels) while stroking 4 cm along world x, lift. The truth is every press's edges
(the middle of the force's rise and fall). `turned` holds the tool the other way round (turned
by pi about the world z): a force along the tool's own axis then points the other way in the
world. `along` is the sensor axis the contact force acts on (2: the surface pushes the tool up,
-z of a tool pointing down; 0: sideways along the tool's x, like a peeler's blade).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.control.demo import DemoInput, PoseStream, VectorStream

RATE = 100.0
DOWN = Rotation.from_quat([1.0, 0.0, 0.0, 0.0])  # tool z along world -z


def pressing_demo(
    rng: np.random.Generator,
    n_presses: int,
    *,
    levels: Sequence[float] | None = None,
    turned: bool = False,
    along: int = 2,
) -> tuple[DemoInput, list[float]]:
    """The demo and its press edges (header clock)."""
    pieces, edges = [], []
    start = np.array([0.5, 0.0, 0.2])
    rest = np.arange(0.0, 1.0, 1 / RATE)
    pieces.append((rest, np.tile(start, (len(rest), 1)), np.zeros(len(rest))))
    t0 = 1.0
    for k in range(n_presses):
        height = 0.1 + rng.uniform(-0.02, 0.02)
        level = 10.0 + rng.normal(0.0, 0.5) if levels is None else levels[k]
        down, press, up = rng.uniform(0.9, 1.2), rng.uniform(1.8, 2.4), rng.uniform(0.9, 1.2)
        t = np.arange(0.0, down + press + up, 1 / RATE)
        s_down = np.clip(t / down, 0, 1)
        s_up = np.clip((t - down - press) / up, 0, 1)
        z = 0.2 - (0.2 - height) * (3 * s_down**2 - 2 * s_down**3) * (
            1 - (3 * s_up**2 - 2 * s_up**3)
        )
        inside = (t >= down) & (t < down + press)
        x = 0.5 + np.where(inside, 0.02 * (1 - np.cos(2 * np.pi * (t - down) / press)), 0.0)
        ramp = np.clip((t - down + 0.1) / 0.2, 0, 1) * np.clip((down + press + 0.1 - t) / 0.2, 0, 1)
        pieces.append((t0 + t, np.stack([x, np.zeros_like(t), z], 1), level * ramp))
        edges += [t0 + down, t0 + down + press]
        t0 += t[-1] + 1 / RATE
    times = np.concatenate([p[0] for p in pieces])
    positions = np.concatenate([p[1] for p in pieces]) + rng.normal(0, 2e-5, (len(times), 3))
    if turned:
        positions[:, 0] = 1.0 - positions[:, 0]  # mirrored: the same stroke, held turned
    normal = np.concatenate([p[2] for p in pieces])
    tool = Rotation.from_euler("z", np.pi if turned else 0.0) * DOWN
    quats = np.tile(tool.as_quat(), (len(times), 1))
    wrench = np.zeros((len(times), 6))
    wrench[:, along] = -normal
    wrench[:, :3] += rng.normal(0.0, 0.1, (len(times), 3))
    demo = DemoInput(
        PoseStream(times, positions, quats), VectorStream(times, wrench), name=f"{n_presses}"
    )
    return demo, edges
