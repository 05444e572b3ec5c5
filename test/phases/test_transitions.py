"""Transition events at two speeds, against a hand-made sequence of states."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.phases.transitions import Transition, TransitionDetector


def run(filtered_rows, decided_rows, lag: int, dated_starts=None) -> list[Transition]:
    detector = TransitionDetector(len(filtered_rows[0]))
    events = []
    for t, filtered in enumerate(filtered_rows):
        decided = decided_rows[t - lag] if t >= lag else None
        events += detector.update(
            float(t),
            np.array(filtered),
            float(t - lag) if t >= lag else None,
            None if decided is None else np.array(decided),
            dated_starts,
        )
    return events


def test_filter_leads_and_the_smoother_confirms_with_the_dated_frame() -> None:
    # one pair: filtered on at 2, off at 6; the smoothed state on at 1 (earlier: it saw the
    # future) and off at 5; lag 3 frames
    filtered = [[f] for f in (0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 0)]
    decided = [[d] for d in (0, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0)]
    events = run(filtered, decided, lag=3)
    assert events == [
        Transition(0, True, False, 2.0, 2.0),
        Transition(0, True, True, 1.0, 4.0),  # decided frame 1 at frame 4: latency 3
        Transition(0, False, False, 6.0, 6.0),
        Transition(0, False, True, 5.0, 8.0),
    ]
    assert [e.latency_s for e in events if e.confirmed] == [3.0, 3.0]


def test_a_confirmation_the_filter_never_showed_gets_its_provisional_first() -> None:
    filtered = [[0]] * 8
    decided = [[0], [0], [1], [1], [0], [0], [0], [0]]
    events = run(filtered, decided, lag=2)
    kinds = [(e.start, e.confirmed, e.dated, e.detected) for e in events]
    assert kinds == [
        (True, False, 2.0, 4.0),
        (True, True, 2.0, 4.0),
        (False, False, 4.0, 6.0),
        (False, True, 4.0, 6.0),
    ]
    # every confirmed event is preceded by a provisional one of the same pair and direction
    for i, event in enumerate(events):
        if event.confirmed:
            assert any(
                not e.confirmed and e.pair == event.pair and e.start == event.start
                for e in events[:i]
            )


def test_a_flicker_of_the_filter_is_withdrawn_and_a_back_dated_start_is_used() -> None:
    filtered = [[0, 0], [1, 0], [0, 0], [0, 1], [0, 1], [0, 1], [0, 1]]
    decided = [[0, 0], [0, 0], [0, 0], [0, 1], [0, 1], [0, 1], [0, 1]]
    events = run(filtered, decided, lag=1, dated_starts=np.array([np.nan, 0.5]))
    assert [(e.pair, e.start, e.confirmed) for e in events] == [
        (0, True, False),
        (0, False, False),  # provisional, withdrawn; never confirmed
        (1, True, False),
        (1, True, True),
    ]
    assert events[-1].dated == 0.5 and events[-1].detected == 4.0
