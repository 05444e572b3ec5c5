"""Repetition-aware alignment: demonstrations with different numbers of presses (3, 4, 5) are
cut into one press each and the presses are the trials; every press edge of every
demonstration is found (truth: the middle of the force's rise and fall), which aligning the
demonstrations whole does not do."""

from __future__ import annotations

import numpy as np
from support.pressing import pressing_demo

from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.settings import ControlSettings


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
