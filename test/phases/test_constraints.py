"""Constraint estimates and assembly order."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.phases.constraints import (
    ConstraintAccumulator,
    assembly_order,
    estimate_constraint,
)


def noisy_samples(n: int, seed: int):
    rng = np.random.default_rng(seed)
    true_t = np.array([0.1, -0.02, 0.05])
    true_r = Rotation.from_euler("xyz", [0.3, -0.2, 1.2])
    positions = true_t + rng.normal(0, 0.001, (n, 3))
    rotations = Rotation.from_rotvec(rng.normal(0, 0.01, (n, 3))) * true_r
    quats = rotations.as_quat() * np.where(rng.random((n, 1)) < 0.5, -1, 1)  # either sign
    return true_t, true_r, positions, quats


def test_estimate_uses_translation_mean_and_rotation_mean() -> None:
    _, _, positions, quats = noisy_samples(200, seed=0)
    estimate = estimate_constraint("a", "b", positions, quats, time_established=3.0)
    np.testing.assert_allclose(estimate.translation, positions.mean(axis=0))
    mean = Rotation.from_quat(quats).mean()
    assert (Rotation.from_quat(estimate.rotation) * mean.inv()).magnitude() < 1e-12
    deviation = positions - positions.mean(axis=0)
    assert estimate.translation_spread == np.sqrt((deviation**2).sum(axis=1).mean())
    assert estimate.sample_count == 200 and estimate.time_established == 3.0
    # RMS angle of 3-D noise of 0.01 rad per axis is about 0.01 * sqrt(3).
    assert 0.8 * 0.01 * np.sqrt(3) < estimate.rotation_spread < 1.2 * 0.01 * np.sqrt(3)


def test_accumulator_equals_batch_estimate() -> None:
    _, _, positions, quats = noisy_samples(150, seed=1)
    accumulator = ConstraintAccumulator(["plate", "plate"], ["peg", "cap"])
    in_phase = np.zeros((150, 2), dtype=bool)
    in_phase[40:, 0] = True  # only the first pair, from frame 40
    for t in range(150):
        established, updated = accumulator.add(
            in_phase[t], np.stack([positions[t]] * 2), np.stack([quats[t]] * 2), stamp=t * 0.1
        )
        assert established[0] == (t == 40)
        np.testing.assert_array_equal(updated, in_phase[t])
    live = accumulator.estimate(0)
    batch = estimate_constraint("plate", "peg", positions[40:], quats[40:], 4.0)
    np.testing.assert_allclose(live.translation, batch.translation, atol=1e-12)
    assert (
        Rotation.from_quat(live.rotation) * Rotation.from_quat(batch.rotation).inv()
    ).magnitude() < 1e-9
    assert abs(live.translation_spread - batch.translation_spread) < 1e-9
    assert abs(live.rotation_spread - batch.rotation_spread) < 1e-6
    assert live.sample_count == 110 and live.time_established == 4.0
    assert [c.child for c in accumulator.estimates()] == ["peg"]


def test_estimate_recovers_the_true_constraint() -> None:
    true_t, true_r, positions, quats = noisy_samples(400, seed=2)
    estimate = estimate_constraint("a", "b", positions, quats)
    assert np.linalg.norm(estimate.translation - true_t) < 3 * 0.001 / np.sqrt(400) * 2
    assert (Rotation.from_quat(estimate.rotation) * true_r.inv()).magnitude() < 0.003


def test_assembly_order_by_earliest_interaction_ties_in_scene_order() -> None:
    objects = ["plate", "peg", "cap", "spare"]
    pairs = [("plate", "peg"), ("peg", "cap"), ("plate", "cap"), ("plate", "spare")]
    first = np.array([5.0, 2.0, 5.0, np.nan])
    assert assembly_order(objects, pairs, first) == ["peg", "cap", "plate"]


def rigid_scenario(seed: int):
    """Part B carried towards A (relative motion), placed at frame 100 (constant relative pose
    + noise), both rest until 200, then A and B are lifted together by 5 cm (frames 200-260);
    part C rests next to A the whole time and is never moved."""
    rng = np.random.default_rng(seed)
    n = 300
    t = np.arange(n) / 100.0
    final = np.array([0.05, 0.0, 0.02])
    pos_a = np.zeros((n, 3))
    pos_a[200:260, 2] = np.linspace(0.0, 0.05, 60)
    pos_a[260:, 2] = 0.05
    approach = np.linspace(0.2, 0.0, 100)[:, None] * np.array([1.0, 1.0, 0.5])
    pos_b = pos_a + final
    pos_b[:100] += approach
    pos_c = np.tile([0.3, 0.0, 0.0], (n, 1))
    noise = rng.normal(0, 3e-4, (3, n, 3))
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return t, (pos_a + noise[0], pos_b + noise[1], pos_c + noise[2]), quats


def test_rigid_attachment_starts_at_the_placement_and_ignores_resting_neighbours() -> None:
    from interaction_segmenter.phases.attachment import RigidAttachmentTracker

    times, (pos_a, pos_b, pos_c), quats = rigid_scenario(seed=3)
    tracker = RigidAttachmentTracker(["A", "A"], ["B", "C"], patience=5)
    started_at = []
    for k, stamp in enumerate(times):
        rel = np.stack([pos_b[k] - pos_a[k], pos_c[k] - pos_a[k]])
        started, _ = tracker.update(
            np.ones(2, bool),
            rel,
            np.stack([quats[k]] * 2),
            np.stack([pos_a[k]] * 2),
            np.stack([pos_b[k], pos_c[k]]),
            float(stamp),
        )
        if started[0]:
            started_at.append(k)
    # Declared once the pair has moved together (30 mm of the lift, ~frame 236) ...
    assert len(started_at) == 1 and 230 <= started_at[0] <= 240
    # ... back-dated to the placement (frame 99, 0.99 s), late by at most the patience of
    # 5 frames: the run that straddles the placement breaks after 5 frames off.
    ((start, end),) = tracker.phase_intervals(0)
    assert 0.97 <= start <= 0.99 + 0.05 and end == times[-1]
    # A-C: C was never moved with A (the lift separates them): never a phase.
    assert tracker.phase_intervals(1) == []
    estimate = tracker.estimates()[0]
    assert np.linalg.norm(estimate.translation - [0.05, 0.0, 0.02]) < 2e-4
    assert estimate.time_established == start
