"""Ground-truth consistency of the assembly simulator, checked on its ideal tracks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.sim import STYLES, SimulatedAssembly, simulate_assembly


@pytest.fixture(scope="module")
def demo() -> SimulatedAssembly:
    return simulate_assembly(4, n_parts=4)


@pytest.fixture(scope="module")
def small() -> SimulatedAssembly:
    return simulate_assembly(11, STYLES["brisk"], n_parts=3)


@pytest.fixture(scope="module")
def cooperative() -> SimulatedAssembly:
    """A helper across the table takes the hand-over."""
    style = replace(STYLES["default"], third_hand=True, handover_probability=1.0)
    return simulate_assembly(2, style, n_parts=3)


def phase_mask(sim: SimulatedAssembly, a: str, b: str) -> np.ndarray:
    times = sim.truth.times
    mask = np.zeros(len(times), dtype=bool)
    for phase in sim.labels.phases:
        if phase.a == a and phase.b == b:
            for t0, t1 in phase.intervals:
                mask |= (times >= t0 - 1e-9) & (times <= t1 + 1e-9)
    return mask


def poses(sim: SimulatedAssembly, body: str) -> tuple[np.ndarray, Rotation]:
    index = sim.truth.index(body)
    return sim.truth.positions[index], Rotation.from_quat(sim.truth.quaternions[index])


def relative(
    sim: SimulatedAssembly, a: str, b: str, frames: np.ndarray | None = None
) -> tuple[np.ndarray, Rotation]:
    """Pose of b in a's frame at every frame (or at the frames of a boolean mask)."""
    ia, ib = sim.truth.index(a), sim.truth.index(b)
    select = slice(None) if frames is None else frames
    pa, pb = sim.truth.positions[ia, select], sim.truth.positions[ib, select]
    ra = Rotation.from_quat(sim.truth.quaternions[ia, select])
    rb = Rotation.from_quat(sim.truth.quaternions[ib, select])
    return ra.inv().apply(pb - pa), ra.inv() * rb


def test_same_seed_same_demonstration_other_seed_differs(small: SimulatedAssembly) -> None:
    again = simulate_assembly(11, STYLES["brisk"], n_parts=3)
    np.testing.assert_array_equal(again.truth.positions, small.truth.positions)
    for body, samples in small.samples.items():
        np.testing.assert_array_equal(again.samples[body].stamps, samples.stamps)
        np.testing.assert_array_equal(again.samples[body].quaternions, samples.quaternions)
    assert again.labels.phases == small.labels.phases
    assert again.labels.assembly_order == small.labels.assembly_order
    for mine, theirs in zip(again.labels.constraints, small.labels.constraints, strict=True):
        np.testing.assert_array_equal(mine.translation, theirs.translation)


def test_other_seed_other_demonstration_and_styles_differ_in_pace(
    small: SimulatedAssembly,
) -> None:
    brisk = simulate_assembly(21, STYLES["brisk"], n_parts=3)
    assert brisk.duration != small.duration
    assert brisk.labels.phases != small.labels.phases
    hesitant = simulate_assembly(21, STYLES["hesitant"], n_parts=3)
    assert hesitant.duration > 1.2 * brisk.duration


@pytest.mark.parametrize("which", ["demo", "small", "cooperative"])
def test_fingers_rigid_with_the_part_during_their_phases(which: str, request) -> None:
    sim: SimulatedAssembly = request.getfixturevalue(which)
    style = sim.style
    # Jitter is the difference of two samples of a smooth noise of std finger_jitter_m
    # (bounded well below 6 std each), plus the saturating slip.
    position_bound = style.slip_max_m + 12 * style.finger_jitter_m
    angle_bound = 12 * style.finger_jitter_rad
    checked = 0
    for finger in sim.scene.fingers:
        for part in sim.scene.objects:
            mask = phase_mask(sim, finger, part)
            if not mask.any():
                continue
            position, rotation = relative(sim, part, finger, mask)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], mask, [0]]).astype(int)))
            lengths = edges[1::2] - edges[0::2]
            starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])  # within the masked frames
            for start, end in zip(starts, starts + lengths, strict=True):
                offsets = position[start:end] - position[start]
                angles = (rotation[start].inv() * rotation[start:end]).magnitude()
                assert np.linalg.norm(offsets, axis=1).max() <= position_bound
                assert angles.max() <= angle_bound
                checked += 1
    assert checked >= 6


@pytest.mark.parametrize("which", ["demo", "small", "cooperative"])
def test_a_part_moves_only_inside_a_hand_phase(which: str, request) -> None:
    sim: SimulatedAssembly = request.getfixturevalue(which)
    moved_somewhere = 0
    for part in sim.scene.objects:
        touched = np.zeros(sim.truth.n_frames, dtype=bool)
        for finger in sim.scene.fingers:
            touched |= phase_mask(sim, finger, part)
        position, rotation = poses(sim, part)
        step = np.linalg.norm(np.diff(position, axis=0), axis=1)
        turn = (rotation[1:] * rotation[:-1].inv()).magnitude()
        still = ~(touched[1:] | touched[:-1])
        assert step[still].max(initial=0.0) < 1e-12
        assert turn[still].max(initial=0.0) < 1e-9
        moved_somewhere += int(step.sum() > 0.02)
    assert moved_somewhere == len(sim.scene.objects)


@pytest.mark.parametrize("which", ["demo", "small", "cooperative"])
def test_constraints_match_the_relative_pose_after_attachment(which: str, request) -> None:
    sim: SimulatedAssembly = request.getfixturevalue(which)
    n_objects = len(sim.scene.objects)
    # Every part ends up in the assembly: all object pairs are constrained.
    assert len(sim.labels.constraints) == n_objects * (n_objects - 1) // 2
    for constraint in sim.labels.constraints:
        position, rotation = relative(sim, constraint.parent, constraint.child)
        after = sim.truth.times >= constraint.time_established
        assert np.abs(position[after] - constraint.translation).max() < 1e-9
        expected = Rotation.from_quat(constraint.rotation)
        assert (expected.inv() * rotation[after]).magnitude().max() < 1e-8
        # Before attachment the pair was not yet at that pose (the part was carried in).
        before = np.flatnonzero(~after)
        assert np.linalg.norm(position[before[0]] - constraint.translation) > 0.02
        # The object pair's phase is exactly from attachment to the end.
        np.testing.assert_array_equal(phase_mask(sim, constraint.parent, constraint.child), after)


@pytest.mark.parametrize("which", ["demo", "small", "cooperative"])
def test_hand_phases_are_the_two_of_three_finger_vote(which: str, request) -> None:
    sim: SimulatedAssembly = request.getfixturevalue(which)
    for hand, fingers in sim.scene.hands.items():
        for part in sim.scene.objects:
            votes = sum(phase_mask(sim, finger, part).astype(int) for finger in fingers)
            np.testing.assert_array_equal(phase_mask(sim, hand, part), votes >= 2)


def test_assembly_order_follows_attachment_times(demo: SimulatedAssembly) -> None:
    order = demo.labels.assembly_order
    assert sorted(order) == sorted(demo.scene.objects)
    first_time = {part: np.inf for part in order}
    for constraint in demo.labels.constraints:
        for part in (constraint.parent, constraint.child):
            first_time[part] = min(first_time[part], constraint.time_established)
    times = [first_time[part] for part in order]
    assert times == sorted(times)
    for constraint in demo.labels.constraints:
        assert order.index(constraint.parent) < order.index(constraint.child)


def test_scenario_content(demo: SimulatedAssembly) -> None:
    kinds = {action.kind for action in demo.actions}
    assert {"relocate", "attach", "push", "give", "take", "inspect"} <= kinds
    hands = list(demo.scene.hands)
    busy = [
        np.any([phase_mask(demo, hand, part) for part in demo.scene.objects], axis=0)
        for hand in hands
    ]
    # A hand-over: both hands hold the same part at the same time.
    assert any(
        (phase_mask(demo, hands[0], part) & phase_mask(demo, hands[1], part)).any()
        for part in demo.scene.objects
    )
    # A sub-assembly moved as one: a hand phase with two parts over the same interval.
    hand_phases = [p for p in demo.labels.phases if p.a in demo.scene.hands]
    intervals = [tuple(i) for p in hand_phases for i in p.intervals]
    assert len(intervals) > len(set(intervals))
    # Brief displacement touches: a push gives a hand phase of 1-2 s.
    for action in (a for a in demo.actions if a.kind == "push"):
        durations = [
            t1 - t0
            for p in hand_phases
            if p.a == action.hand
            for t0, t1 in p.intervals
            if action.start <= t0 <= action.end
        ]
        assert durations
        assert all(1.0 <= d <= 2.0 for d in durations)
    # Idle periods: stretches where neither hand is in any phase.
    idle = ~(busy[0] | busy[1])
    assert idle.mean() > 0.2
    assert 25.0 < demo.duration < 120.0


def test_both_hands_busy_at_once_in_some_demonstration(demo: SimulatedAssembly) -> None:
    def concurrent(sim: SimulatedAssembly) -> bool:
        left, right = (
            np.any([phase_mask(sim, hand, part) for part in sim.scene.objects], axis=0)
            for hand in sim.scene.hands
        )
        return bool((left & right).any())

    assert concurrent(demo)


def test_tracker_delivers_irregular_noisy_sign_flipped_samples(demo: SimulatedAssembly) -> None:
    rate = demo.scene.rate_hz
    sign_flips = 0
    longest_gaps = []
    for body, samples in demo.samples.items():
        stamps = samples.stamps
        assert np.all(np.diff(stamps) > 0)
        assert len(stamps) < 0.99 * demo.duration * rate  # below the nominal rate
        longest_gaps.append(np.diff(stamps).max())
        index = demo.truth.index(body)
        truth = np.stack(
            [
                np.interp(stamps, demo.truth.times, demo.truth.positions[index, :, d])
                for d in range(3)
            ],
            axis=1,
        )
        error = np.linalg.norm(samples.positions - truth, axis=1)
        assert 0.0002 < np.median(error) < 0.002
        assert np.allclose(np.linalg.norm(samples.quaternions, axis=1), 1.0)
        sign_flips += int(np.sum(np.sum(samples.quaternions[1:] * samples.quaternions[:-1], 1) < 0))
    assert sign_flips > 0
    assert max(longest_gaps) >= 0.1  # occlusion dropouts
    assert np.median(longest_gaps) >= 3 / rate  # every body has gaps of a few samples


@pytest.mark.parametrize("which", ["demo", "small", "cooperative"])
def test_nothing_goes_through_the_table(which: str, request) -> None:
    sim: SimulatedAssembly = request.getfixturevalue(which)
    assert sim.truth.positions[:, :, 2].min() > 0.0  # the table top is z = 0
    for body in sim.scene.objects:  # resting parts lie on the table or on another part
        assert sim.truth.positions[sim.truth.index(body), 0, 2] < 0.02


def test_the_helper_hand_takes_the_hand_over(cooperative: SimulatedAssembly) -> None:
    assert list(cooperative.scene.hands) == ["right_hand", "left_hand", "helper_hand"]
    takes = [a for a in cooperative.actions if a.kind == "take"]
    assert [a.hand for a in takes] == ["helper_hand"]
    part = takes[0].part
    giver = next(a.hand for a in cooperative.actions if a.kind == "give")
    both = phase_mask(cooperative, giver, part) & phase_mask(cooperative, "helper_hand", part)
    assert 0.1 < both.sum() / cooperative.scene.rate_hz < 2.0


def test_a_resting_hand_still_drifts(demo: SimulatedAssembly) -> None:
    """Between tasks the fingers are slow but never frozen (drift and tremor)."""
    rate = demo.scene.rate_hz
    for hand, fingers in demo.scene.hands.items():
        finger = demo.truth.positions[demo.truth.index(fingers[0])]
        speed = np.linalg.norm(np.diff(finger, axis=0), axis=1) * rate
        busy = np.any([phase_mask(demo, hand, part) for part in demo.scene.objects], axis=0)
        resting = (speed < 0.05) & ~busy[1:]
        edges = np.flatnonzero(np.diff(np.concatenate([[0], resting, [0]]).astype(int)))
        start, end = max(zip(edges[0::2], edges[1::2], strict=True), key=lambda e: e[1] - e[0])
        assert end - start > rate  # a rest of more than a second
        spread = np.std(finger[start:end], axis=0).max()
        assert 0.0003 < spread < 0.02


@pytest.mark.parametrize("which", ["demo", "small", "cooperative"])
def test_every_attached_pair_moves_together_after_attachment(which: str, request) -> None:
    """The final inspection lifts the finished assembly: each object-pair phase has joint
    motion to be seen, not only two bodies that rest side by side."""
    sim: SimulatedAssembly = request.getfixturevalue(which)
    for constraint in sim.labels.constraints:
        after = sim.truth.times >= constraint.time_established
        for body in (constraint.parent, constraint.child):
            path = sim.truth.positions[sim.truth.index(body), after]
            assert np.linalg.norm(np.diff(path, axis=0), axis=1).sum() > 0.15


@pytest.fixture(scope="module")
def realistic() -> SimulatedAssembly:
    return simulate_assembly(71, STYLES["realistic"])


def test_realistic_style_has_the_real_recordings_habits(realistic: SimulatedAssembly) -> None:
    sim = realistic
    assert len(sim.scene.hands) == 3  # a partner's hand across the table
    # Rests: the hand stays still next to the part it released, out of any phase with it.
    rests = [a for a in sim.actions if a.kind == "rest"]
    assert rests and max(a.end - a.start for a in rests) > 5.0
    times = sim.truth.times
    for rest in rests:
        during = (times >= rest.start) & (times < rest.end)
        assert not phase_mask(sim, rest.hand, rest.part)[during].any()
        fingers = [sim.truth.bodies.index(f) for f in sim.scene.hands[rest.hand]]
        part = sim.truth.bodies.index(rest.part)
        for body in (*fingers, part):
            still = np.ptp(sim.truth.positions[body][during], axis=0)
            assert np.all(still < 0.012)  # drift and free finger motion only
        gap = np.linalg.norm(
            sim.truth.positions[fingers[0]][during] - sim.truth.positions[part][during], axis=1
        )
        assert gap.max() < 0.15  # next to the part
    # Re-grasps: the part the hand rested beside is grasped again and slid, right after the
    # rest: a second phase of the same hand and part after a gap of the rest's length.
    regrasps = [a for a in sim.actions if a.kind == "regrasp"]
    assert regrasps
    for regrasp in regrasps:
        rest = next(
            r for r in rests if r.hand == regrasp.hand and abs(regrasp.start - r.end) < 0.05
        )
        mask = phase_mask(sim, regrasp.hand, regrasp.part)
        assert mask[(times >= regrasp.start) & (times <= regrasp.end)].any()
        assert not mask[(times >= rest.start) & (times < rest.end)].any()
    # The tracker: bodies delivered at ~75 % of the nominal clock, irregular gaps.
    for body, samples in sim.samples.items():
        duration = samples.stamps[-1] - samples.stamps[0]
        rate = len(samples.stamps) / duration
        assert 0.65 * sim.scene.rate_hz < rate < 0.85 * sim.scene.rate_hz, body
        gaps = np.diff(samples.stamps)
        assert gaps.max() > 5.0 / sim.scene.rate_hz


def test_reinitialisation_jump_moves_every_body_by_the_same_vector() -> None:
    from interaction_segmenter.sim.tracker import TrackerStyle, common_tracker_offset

    times = np.arange(0.0, 60.0, 1.0 / 120.0)
    style = TrackerStyle(reinit_jumps=1, reinit_jump_m=(0.01, 0.02))
    offset = common_tracker_offset(np.random.default_rng(0), times, 120.0, style)
    assert offset is not None
    steps = np.linalg.norm(np.diff(offset, axis=0), axis=1)
    jump = int(np.argmax(steps))
    assert 0.01 <= steps[jump] <= 0.02
    assert np.sort(steps)[-2] < 1e-9  # one jump, no drift (common_drift_m = 0)
    assert times[jump] >= 0.2 * 60.0 - 1.0
