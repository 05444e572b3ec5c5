"""The bulk attachment tracker equals `RigidAttachmentTracker` fed frame by frame.

The truth is the live tracker itself, run over the same frames with the node's publication
schedule. The recordings are built to exercise every path of the bulk version: parts at rest,
carried together (phases), slid against each other (runs that break every few frames),
turned past the angle tolerance, noise of the order of the tolerances, occlusions, quaternion
sign flips, and pairs that are never seen.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.phases.attachment import AttachmentSettingsFrames, RigidAttachmentTracker
from interaction_segmenter.phases.attachment_batch import attachment_history, publication_updates
from interaction_segmenter.phases.constraint_timeline import PublicationSchedule
from interaction_segmenter.phases.constraints import assembly_order

RATE = 120.0
SETTINGS = AttachmentSettingsFrames(
    position_tolerance_m=0.004, angle_tolerance_rad=0.05, patience=12, joint_motion_m=0.03
)


def recording(seed: int, n_bodies: int = 5, n_frames: int = 3000):
    """Body positions (B, T, 3) and, for every pair of bodies, seen (Q, T) and the relative
    pose (Q, T, 7) of b in a's frame."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / RATE
    positions = np.zeros((n_bodies, n_frames, 3))
    rotations = []
    for b in range(n_bodies):
        # Rest, then moves (some in step with body 0, the "assembly"), then rest again.
        base = rng.uniform(-0.3, 0.3, 3)
        moving = np.zeros(n_frames)
        for _ in range(4):
            start = rng.integers(0, n_frames - 200)
            moving[start : start + rng.integers(60, 400)] = 1.0
        velocity = rng.normal(0, 0.15, 3)
        positions[b] = base + np.cumsum(moving[:, None] * velocity / RATE, axis=0)
        spin = rng.normal(0, 0.4, 3)
        angles = np.cumsum(moving[:, None] * spin / RATE, axis=0)
        rotations.append(Rotation.from_rotvec(angles) * Rotation.random(random_state=seed + b))
    # Rigid phases with joint motion: body 1 rides on body 0, body 3 on body 2 twice.
    for carrier, rider, ride in (
        (0, 1, slice(n_frames // 4, 3 * n_frames // 4)),
        (2, 3, slice(n_frames // 10, n_frames // 3)),
        (2, 3, slice(n_frames // 2, 9 * n_frames // 10)),
    ):
        carried = rotations[carrier]
        local = (
            carried[ride.start]
            .inv()
            .apply(positions[rider, ride.start] - positions[carrier, ride.start])
        )
        positions[rider, ride] = positions[carrier, ride] + carried[ride].apply(local)
        fixed = carried[ride.start].inv() * rotations[rider][ride.start]
        quats = rotations[rider].as_quat()
        quats[ride] = (carried[ride] * fixed).as_quat()
        rotations[rider] = Rotation.from_quat(quats)
        # ... and the carrier moves then.
        positions[carrier, ride] += np.linspace(0, 0.1, ride.stop - ride.start)[:, None]
        positions[rider, ride] += np.linspace(0, 0.1, ride.stop - ride.start)[:, None]
    positions += rng.normal(0, 0.0012, positions.shape)  # noise near the 4 mm tolerance
    valid = rng.random((n_bodies, n_frames)) > 0.05
    valid[n_bodies - 1] = False  # never seen
    for b in range(n_bodies):
        gap = rng.integers(0, n_frames - 100)
        valid[b, gap : gap + rng.integers(5, 60)] = False
    pairs = [(a, b) for a in range(n_bodies) for b in range(a + 1, n_bodies)]
    body_a = np.array([a for a, _ in pairs])
    body_b = np.array([b for _, b in pairs])
    seen = valid[body_a] & valid[body_b]
    signal = np.zeros((len(pairs), n_frames, 7))
    for k, (a, b) in enumerate(pairs):
        ra, rb = rotations[a], rotations[b]
        signal[k, :, :3] = ra.inv().apply(positions[b] - positions[a])
        jitter = Rotation.from_rotvec(rng.normal(0, 0.004, (n_frames, 3)))
        relative = (ra.inv() * rb * jitter).as_quat()
        relative *= np.where(rng.random(n_frames) < 0.02, -1.0, 1.0)[:, None]  # sign flips
        relative *= 1.0 + rng.normal(0, 1e-3, (n_frames, 1))  # not quite unit
        signal[k, :, 3:] = relative
    signal[~seen] = np.nan  # what is not seen must not be used
    return t, positions, body_a, body_b, seen, signal


def tracker_run(t, positions, body_a, body_b, seen, signal, period_s):
    names = [(f"b{a}", f"b{b}") for a, b in zip(body_a, body_b, strict=True)]
    tracker = RigidAttachmentTracker(
        [a for a, _ in names],
        [b for _, b in names],
        SETTINGS.position_tolerance_m,
        SETTINGS.angle_tolerance_rad,
        SETTINGS.patience,
        SETTINGS.joint_motion_m,
    )
    schedule = PublicationSchedule(period_s)
    objects = sorted({name for pair in names for name in pair})
    states = np.zeros(seen.shape, dtype=bool)
    published = []
    for frame in range(len(t)):
        established, updated = tracker.update(
            seen[:, frame],
            signal[:, frame, :3],
            signal[:, frame, 3:],
            positions[body_a, frame],
            positions[body_b, frame],
            float(t[frame]),
        )
        states[:, frame] = tracker.in_phase
        if schedule.due(float(t[frame]), bool(established.any()), bool(updated.any())):
            order = assembly_order(objects, names, tracker.first_phase)
            published.append((frame, tracker.estimates(), order))
    intervals = [tracker.phase_intervals(k) for k in range(len(names))]
    return names, objects, states, published, intervals, tracker


def assert_same_estimates(ours, theirs) -> None:
    assert [(c.parent, c.child) for c in ours] == [(c.parent, c.child) for c in theirs]
    for a, b in zip(ours, theirs, strict=True):
        assert a.sample_count == b.sample_count
        assert a.time_established == b.time_established
        # The same sums added in the same order: the same bits.
        np.testing.assert_array_equal(a.translation, b.translation)
        np.testing.assert_array_equal(a.rotation, b.rotation)
        assert a.translation_spread == b.translation_spread
        assert a.rotation_spread == b.rotation_spread


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_bulk_attachments_equal_the_tracker_frame_by_frame(seed: int) -> None:
    t, positions, body_a, body_b, seen, signal = recording(seed)
    names, objects, states, published, intervals, tracker = tracker_run(
        t, positions, body_a, body_b, seen, signal, period_s=0.5
    )
    assert sum(len(pair) for pair in intervals) >= 3  # the rides; phases end, too
    assert (np.diff(states.astype(int), axis=1) < 0).any()
    assert len(published) > 3

    history = attachment_history(seen, signal, positions, body_a, body_b, t, SETTINGS)
    np.testing.assert_array_equal(history.in_phase, states)
    assert history.intervals == intervals
    np.testing.assert_array_equal(history.first_phase, tracker.first_phase)
    due = [frame for frame, _, _ in published]
    ours = publication_updates(history, names, objects, t, [*due, len(t) - 1])
    for (frame, estimates, order), (their_frame, theirs, their_order) in zip(
        ours, published, strict=False
    ):
        assert frame == their_frame
        assert order == their_order
        assert_same_estimates(estimates, theirs)
    assert_same_estimates(ours[-1][1], tracker.estimates())
