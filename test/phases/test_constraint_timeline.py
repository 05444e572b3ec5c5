"""Offline constraint snapshots equal the live accumulator fed frame by frame."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.phases.constraint_timeline import (
    PublicationSchedule,
    constraint_snapshots,
    publication_frames,
)
from interaction_segmenter.phases.constraints import ConstraintAccumulator


def random_phases(seed: int, pairs: int = 3, frames: int = 400):
    rng = np.random.default_rng(seed)
    times = np.arange(frames) / 100.0
    in_phase = np.zeros((pairs, frames), dtype=bool)
    for q in range(pairs):
        start = int(rng.integers(20, 300))
        in_phase[q, start : start + int(rng.integers(30, 200))] = True
        in_phase[q, rng.integers(0, frames, 5)] = False  # occlusions inside the phase
    positions = rng.normal(size=(pairs, 1, 3)) + 1e-3 * rng.normal(size=(pairs, frames, 3))
    base = Rotation.from_quat(
        np.repeat(Rotation.random(pairs, random_state=seed).as_quat(), frames, 0)
    )
    noise = Rotation.from_rotvec(1e-3 * rng.normal(size=(pairs * frames, 3)))
    quats = (base * noise).as_quat().reshape(pairs, frames, 4)
    quats *= rng.choice([-1.0, 1.0], size=(pairs, frames, 1))  # either sign
    return times, in_phase, positions, quats


def test_snapshots_equal_frame_by_frame_accumulation() -> None:
    times, in_phase, positions, quats = random_phases(1)
    parents, children = ["a", "a", "b"], ["b", "c", "c"]
    frames = publication_frames(times, in_phase, period_s=0.5)
    snapshots = constraint_snapshots(parents, children, times, in_phase, positions, quats, frames)

    live = ConstraintAccumulator(parents, children)
    schedule = PublicationSchedule(0.5)
    expected_frames, expected = [], []
    for t in range(len(times)):
        established, updated = live.add(in_phase[:, t], positions[:, t], quats[:, t], times[t])
        if schedule.due(times[t], bool(established.any()), bool(updated.any())):
            expected_frames.append(t)
            expected.append(live.estimates())
    np.testing.assert_array_equal(frames, expected_frames)
    assert len(snapshots) == len(expected)
    for got, want in zip(snapshots, expected, strict=True):
        assert [(c.parent, c.child) for c in got] == [(c.parent, c.child) for c in want]
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g.translation, w.translation, atol=1e-12)
            assert abs(abs(float(g.rotation @ w.rotation)) - 1) < 1e-12
            assert g.sample_count == w.sample_count
            assert g.time_established == w.time_established


def test_schedule_publishes_at_establishment_and_then_once_per_period() -> None:
    times = np.arange(400) / 128.0  # exact in binary: no rounding at the period boundary
    in_phase = np.zeros((2, 400), dtype=bool)
    in_phase[0, 10:] = True
    in_phase[1, 55:] = True
    frames = publication_frames(times, in_phase, period_s=1.0)
    # first pair at frame 10, second at 55 (immediately), then every 128 frames after 55
    np.testing.assert_array_equal(frames, [10, 55, 183, 311])
    assert publication_frames(times, np.zeros((2, 400), dtype=bool), 1.0).size == 0
