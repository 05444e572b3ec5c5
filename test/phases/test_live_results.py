"""Results rebuilt from the node's messages: object phases are dated back to their starts."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.common.types import ConstraintEstimate
from interaction_segmenter.phases.constraint_messages import constraint_array_bytes
from interaction_segmenter.phases.live_results import PhaseSeries, live_results


def series(pairs, states) -> PhaseSeries:
    states = np.asarray(states, dtype=bool)
    n = states.shape[1]
    return PhaseSeries(
        np.arange(n), np.arange(n) * 0.5, pairs, states, states * 0.9, np.ones_like(states)
    )


def constraint(parent: str, child: str, established: float) -> ConstraintEstimate:
    return ConstraintEstimate(
        parent, child, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), 0.0, 0.0, 10, established
    )


def test_object_phases_start_at_the_constraint_start_finger_phases_as_published() -> None:
    # frames at 0.5 s: plate/peg reported from 3.0 s and again from 6.5 s; a finger phase 1-2 s.
    pairs = [("index", "peg"), ("plate", "peg")]
    states = [
        [0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 1, 1, 1],
    ]
    hands = series([("right", "peg")], [[0] * 16])
    messages = [
        constraint_array_bytes([constraint("plate", "peg", 1.5)], ["plate", "peg"], 3.0),
        # detached at 4.5 s, attached again at 5.0 s (seen moving together from 6.5 s)
        constraint_array_bytes([constraint("peg", "plate", 5.0)], ["plate", "peg"], 6.5),
    ]
    results = live_results(series(pairs, states), hands, messages)
    intervals = {(p.a, p.b): p.intervals for p in results.phases}
    assert intervals["index", "peg"] == [(1.0, 2.0)]
    assert intervals["plate", "peg"] == [(1.5, 4.0), (5.0, 7.5)]
    assert intervals["right", "peg"] == []
    assert [(c.parent, c.child) for c in results.constraints] == [("peg", "plate")]
    assert results.assembly_order == ["plate", "peg"]
    assert live_results(series(pairs, states), hands, []).constraints == []
