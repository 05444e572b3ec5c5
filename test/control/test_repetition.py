"""Repetition-aware alignment: demonstrations with different numbers of presses (3, 4, 5) are
cut into one press each and the presses are the trials; every press edge of every
demonstration is found (truth: the middle of the force's rise and fall), which aligning the
demonstrations whole does not do."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.control.demo import DemoInput, PoseStream, VectorStream
from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.settings import ControlSettings

RATE = 100.0


def pressing_demo(rng: np.random.Generator, n_presses: int) -> tuple[DemoInput, list[float]]:
    """Rest, then n presses: descend 10 cm to a surface whose height differs per press, press
    along -z (10 +- 0.5 N) while stroking 4 cm along x, lift. Returns the demo and its edges."""
    pieces, t0, edges = [], 0.0, []
    start = np.array([0.5, 0.0, 0.2])
    rest = np.arange(0.0, 1.0, 1 / RATE)
    pieces.append((rest, np.tile(start, (len(rest), 1)), np.zeros(len(rest))))
    t0 = 1.0
    for _ in range(n_presses):
        height = 0.1 + rng.uniform(-0.02, 0.02)
        level = 10.0 + rng.normal(0.0, 0.5)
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
    normal = np.concatenate([p[2] for p in pieces])
    quats = np.tile([1.0, 0.0, 0.0, 0.0], (len(times), 1))  # tool down: EE z = world -z
    wrench = np.zeros((len(times), 6))
    wrench[:, 2] = -normal  # the surface pushes the tool up: -z in the tool frame
    wrench[:, :3] += rng.normal(0.0, 0.1, (len(times), 3))
    demo = DemoInput(
        PoseStream(times, positions, quats), VectorStream(times, wrench), name=f"{n_presses}"
    )
    return demo, edges


def found(learned, demos_edges: list[list[float]]) -> list[float]:  # type: ignore[no-untyped-def]
    errors = []
    for i, edges in enumerate(demos_edges):
        estimated = np.array([s.t_end for s in learned.demo_segments(i)[:-1]])
        errors += [float(np.abs(estimated - e).min()) if len(estimated) else 99.0 for e in edges]
    return errors


def test_presses_of_every_demonstration_are_found_when_their_numbers_differ() -> None:
    rng = np.random.default_rng(11)
    made = [pressing_demo(rng, n) for n in (3, 5, 4)]
    demos, edges = [m[0] for m in made], [m[1] for m in made]
    learned = learn(demos, ControlSettings(repetitions="auto"))
    assert learned.units is not None and len(learned.units) == 12
    errors = found(learned, edges)
    assert max(errors) <= 0.1
    for i in range(3):
        segments = learned.demo_segments(i)
        assert [s.modes["z"] for s in segments].count("force") == len(edges[i]) // 2
        assert len(segments) == len(edges[i]) + 1
    whole = learn(demos, ControlSettings(repetitions="off"))
    assert whole.units is None
    assert max(found(whole, edges)) > 0.1  # aligned whole, some press edge is missed
