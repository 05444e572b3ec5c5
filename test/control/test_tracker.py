"""The online progress tracker against a known time warp (pauses, faster and slower
stretches); a single wild frame moves it at most max_skip frames."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.control.tracker import ProgressTracker, track


def reference_features(n: int = 400) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    return np.stack([np.sin(7 * t), np.cos(3 * t) * t, np.sin(13 * t + 1.0), t], axis=1)


def test_progress_follows_pauses_and_speed_changes() -> None:
    reference = reference_features()
    # The true reference index of every query frame: normal, a pause, 2.5x faster, slower.
    truth = np.concatenate(
        [
            np.arange(0, 100),
            np.full(40, 100),  # a pause: the execution stops
            np.arange(100, 250, 2.5),  # 2.5x faster than the reference
            np.arange(250, 399, 0.6),  # slower
        ]
    )
    rng = np.random.default_rng(0)
    query = np.stack([np.interp(truth, np.arange(400), column) for column in reference.T], 1)
    query += rng.normal(0.0, 0.01, query.shape)
    progress = track(reference, query)
    assert (np.diff(progress) >= 0).all()  # monotone
    assert np.abs(progress - truth).max() <= 6
    assert np.abs(progress - truth).mean() <= 1.5
    assert progress[-1] >= 395


def test_progress_ignores_a_non_finite_frame() -> None:
    reference = reference_features()
    query = reference[:200].copy()
    query[120] = np.nan
    progress = track(reference, query)
    assert progress[120] == progress[119]
    assert abs(progress[-1] - 199) <= 2


def test_one_wild_frame_moves_progress_at_most_max_skip() -> None:
    """A frame that matches a far reference frame exactly (a glitch) pulls the open-end DTW's
    argmin there; the reported progress moves only as far as a path can in one step."""
    reference = reference_features()
    tracker = ProgressTracker(reference, max_skip=3)
    for row in reference[:100]:
        tracker.step(row)
    before = tracker.progress
    tracker.step(reference[250])
    assert before < tracker.progress <= before + 3
    unbounded = int(np.argmin(tracker._cost))  # what the unbounded argmin would have said
    assert unbounded > before + 3
