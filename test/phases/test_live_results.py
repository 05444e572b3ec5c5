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


def test_a_live_run_that_lost_input_is_not_representative_and_says_why() -> None:
    from interaction_segmenter.phases.live_results import run_verdict, sustainable_rate

    whole = {"samples_accepted": "71256", "frames": "8700", "frames_shed": "0", "time_jumps": "0"}
    assert run_verdict(whole, 71256).representative
    assert sustainable_rate(2.0, run_verdict(whole, 71256)) == 2.0
    # The run at rate 2: 13 232 of 71 256 accepted.
    lossy = {**whole, "samples_accepted": "13232", "samples_lost_in_transport": "58024"}
    verdict = run_verdict(lossy, 71256)
    assert not verdict.representative
    assert (
        "13232 of 71256" in verdict.reasons[0] and "58024 lost in transport" in verdict.reasons[0]
    )
    # 18.6 % kept at 2x, with a 0.8 margin: 0.297 -> 0.25 (the floor of the steps).
    assert sustainable_rate(2.0, verdict) == 0.25
    shed = {**whole, "frames": "6000", "frames_shed": "2700"}
    verdict = run_verdict(shed, 71256)
    assert verdict.reasons == ("it shed 2700 of 8700 frames to catch up",)
    assert sustainable_rate(2.0, verdict) == 1.0  # 2 * 0.69 * 0.8 = 1.10 -> 1.0
    reset = run_verdict({**whole, "resets_on_time_jump": "1"}, 71256)
    assert not reset.representative and "reset 1 time" in reset.reasons[0]
    assert run_verdict({}, 71256).reasons == ("no /diagnostics report from the node",)
    # 99.5 % accepted is representative (the threshold is 99 %).
    assert run_verdict({**whole, "samples_accepted": "70900"}, 71256).representative
