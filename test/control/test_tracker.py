"""The online progress tracker against a known time warp (pauses, faster and slower stretches),
and the setpoint scheduler's clamps, ramps and stale fallback."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_segmenter.control.segmentation import Segment
from interaction_segmenter.control.tracker import Limits, StiffnessScheduler, track

AXES6 = ("x", "y", "z", "rx", "ry", "rz")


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


def segments(k_first: float, k_second: float) -> list[Segment]:
    modes = dict.fromkeys(AXES6, "position")
    return [
        Segment(0.0, 1.0, "world", modes, dict.fromkeys(AXES6, k_first)),
        Segment(1.0, 2.0, "world", modes, dict.fromkeys(AXES6, k_second)),
    ]


LIMITS = Limits(
    k_min=(100.0, 5.0), k_max=(1000.0, 50.0), max_rate=(500.0, 20.0), safe=(300.0, 10.0)
)


def test_scheduler_ramps_clamps_and_falls_back() -> None:
    scheduler = StiffnessScheduler(segments(800.0, 5000.0), LIMITS)
    dt = 0.01
    out = [scheduler.update(i * dt, reference_time=i * dt, stale=False) for i in range(300)]
    stiffness = np.array([s.stiffness for s in out])
    # Starts at the safe stiffness, ramps at <= max_rate, never leaves the clamps.
    assert np.allclose(stiffness[0], [300.0] * 3 + [10.0] * 3)
    steps = np.abs(np.diff(stiffness, axis=0))
    assert (steps[:, :3] <= 500.0 * dt + 1e-9).all() and (steps[:, 3:] <= 20.0 * dt + 1e-9).all()
    assert (stiffness[:, :3] <= 1000.0).all() and (stiffness[:, :3] >= 100.0).all()
    assert (stiffness[:, 3:] <= 50.0).all() and (stiffness[:, 3:] >= 5.0).all()
    assert out[99].segment_index == 0 and out[150].segment_index == 1
    assert np.allclose(stiffness[-1], [1000.0] * 3 + [50.0] * 3)  # 5000 clamped
    # Stale: back to the safe stiffness at the same ramp.
    stale = [scheduler.update(3.0 + i * dt, 2.0, stale=True) for i in range(1, 200)]
    assert np.allclose(stale[-1].stiffness, [300.0] * 3 + [10.0] * 3)
    assert stale[-1].stale


def test_scheduler_never_returns_nan() -> None:
    scheduler = StiffnessScheduler(segments(float("nan"), 400.0), LIMITS)
    for i in range(50):
        setpoint = scheduler.update(i * 0.01, 0.5, stale=False)
        assert np.isfinite(setpoint.stiffness).all()


def test_limits_are_validated() -> None:
    with pytest.raises(ValueError, match="safe"):
        Limits((100.0, 5.0), (1000.0, 50.0), (500.0, 20.0), (2000.0, 10.0))
    with pytest.raises(ValueError, match="k_min"):
        Limits((100.0, 60.0), (1000.0, 50.0), (500.0, 20.0), (300.0, 55.0))
