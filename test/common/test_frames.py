"""The frame clock: brute-force reference, ground truth, gaps, signs, batch == streaming."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from interaction_segmenter.common.frame_stream import FrameAssembler, tracks_from_frames
from interaction_segmenter.common.frames import (
    FrameClock,
    clean_pose_samples,
    normalise_quaternions,
    slerp_one,
    tracks_from_samples,
)
from interaction_segmenter.common.stamps import stamp_seconds
from interaction_segmenter.common.types import BodySamples, PoseTracks


def scipy_slerp(q0: np.ndarray, q1: np.ndarray, w: float) -> np.ndarray:
    """The reference: scipy's Slerp between two keys."""
    return Slerp([0.0, 1.0], Rotation.from_quat([q0, q1]))([w]).as_quat()[0]


def brute_force_frame(
    body: BodySamples, t: float, tolerance: float, max_gap: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The documented rules, literally, for one body at one frame time."""
    if body.stamps.size == 0:
        return None
    distances = np.abs(body.stamps - t)
    best = min(range(len(distances)), key=lambda i: (distances[i], body.stamps[i]))
    if distances[best] <= tolerance:
        return body.positions[best], body.quaternions[best]
    earlier = [i for i, s in enumerate(body.stamps) if s < t]
    later = [i for i, s in enumerate(body.stamps) if s >= t]
    if not earlier or not later:
        return None
    i, j = earlier[-1], later[0]
    if body.stamps[j] - body.stamps[i] > max_gap:
        return None
    w = (t - body.stamps[i]) / (body.stamps[j] - body.stamps[i])
    position = body.positions[i] + w * (body.positions[j] - body.positions[i])
    return position, scipy_slerp(body.quaternions[i], body.quaternions[j], w)


def random_raw_bodies(
    seed: int, n_bodies: int = 3, duration: float = 1.5
) -> dict[str, BodySamples]:
    """Irregular asynchronous samples as messages carry them: jittered rates below nominal,
    short and long gaps, sign flips, quaternions not quite normalised."""
    rng = np.random.default_rng(seed)
    bodies = {}
    for b in range(n_bodies):
        steps = rng.uniform(1 / 140, 1 / 70, size=int(duration * 140))
        stamps = rng.uniform(0, 0.02) + np.cumsum(steps)
        keep = rng.random(stamps.size) > 0.15  # dropped packets: gaps of a few ms
        if b == 0:
            keep &= (stamps < 0.5) | (stamps > 0.9)  # a long occlusion
        stamps = stamps[keep & (stamps < duration)]
        # A smooth rotation so that interpolation is meaningful, then random sign flips.
        quaternions = Rotation.from_rotvec(np.outer(stamps, [0.3, -1.1, 0.7])).as_quat()
        quaternions *= rng.choice([-1.0, 1.0], size=(stamps.size, 1))
        quaternions *= rng.uniform(0.999, 1.001, size=(stamps.size, 1))  # not normalised
        positions = np.column_stack([np.sin(stamps), stamps**2, np.cos(3 * stamps)])
        bodies[f"body{b}"] = BodySamples(stamps, positions, quaternions)
    bodies["never_seen"] = BodySamples(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    return bodies


def cleaned(raw: dict[str, BodySamples]) -> dict[str, BodySamples]:
    """What the bag reader delivers for these messages (quaternions normalised once)."""
    return {
        name: BodySamples(s.stamps, s.positions, normalise_quaternions(s.quaternions))
        for name, s in raw.items()
    }


def random_bodies(seed: int) -> dict[str, BodySamples]:
    return cleaned(random_raw_bodies(seed))


def assert_same_up_to_sign(got: np.ndarray, want: np.ndarray) -> None:
    sign = 1.0 if float(np.dot(got, want)) >= 0 else -1.0
    np.testing.assert_allclose(got, sign * want, atol=1e-10)


@pytest.mark.parametrize(("tolerance", "max_gap"), [(None, 0.05), (0.002, 0.02), (0.0, 0.0)])
def test_batch_matches_brute_force_rules(tolerance: float | None, max_gap: float) -> None:
    clock = FrameClock(rate_hz=120, tolerance=tolerance, max_gap=max_gap)
    samples = random_bodies(seed=1)
    names = tuple(samples)
    tracks = tracks_from_samples(names, samples, clock)

    all_stamps = np.concatenate([s.stamps for s in samples.values()])
    tol = clock.tolerance_s
    candidates = np.arange(-10, 400)
    grid = candidates[
        (candidates / 120 >= all_stamps.min() - tol) & (candidates / 120 <= all_stamps.max() + tol)
    ]
    np.testing.assert_array_equal(tracks.times, grid / 120)

    interpolated = 0
    for b, name in enumerate(names):
        for k, t in enumerate(tracks.times):
            expected = brute_force_frame(samples[name], float(t), tol, max_gap)
            assert tracks.valid[b, k] == (expected is not None), (name, t)
            if expected is None:
                assert not tracks.positions[b, k].any() and not tracks.quaternions[b, k].any()
                continue
            np.testing.assert_allclose(tracks.positions[b, k], expected[0], atol=1e-12)
            assert_same_up_to_sign(tracks.quaternions[b, k], expected[1])
            interpolated += not np.isin(tracks.positions[b, k], samples[name].positions).all()
    assert not tracks.valid[names.index("never_seen")].any()
    if max_gap > 0:
        assert interpolated > 10  # the case really exercises interpolation
    else:
        assert interpolated == 0


def test_output_quaternions_are_unit_and_sign_continuous() -> None:
    samples = random_bodies(seed=2)
    tracks = tracks_from_samples(tuple(samples), samples, FrameClock(rate_hz=120))
    for b in range(len(tracks.bodies)):
        q = tracks.quaternions[b, tracks.valid[b]]
        if q.size == 0:
            continue
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
        assert q[0, 3] >= 0
        assert (np.einsum("ij,ij->i", q[1:], q[:-1]) > 0).all()


def test_tracks_follow_ground_truth_trajectory() -> None:
    """Sampled from a known motion at irregular stamps, frames land on the truth at t_k."""
    rng = np.random.default_rng(5)
    stamps = np.cumsum(rng.uniform(1 / 130, 1 / 90, size=300))
    angular_velocity = np.array([0.0, 0.0, 2.0])

    def position(t: np.ndarray) -> np.ndarray:
        return np.column_stack([0.3 * np.sin(t), 0.2 * t, 0.1 * np.cos(2 * t)])

    def rotation(t: np.ndarray) -> Rotation:
        return Rotation.from_rotvec(np.outer(t, angular_velocity))

    body = BodySamples(stamps, position(stamps), rotation(stamps).as_quat())
    clock = FrameClock(rate_hz=120, tolerance=0.0005, max_gap=0.02)
    tracks = tracks_from_samples(("b",), {"b": body}, clock)
    valid = tracks.valid[0]
    assert valid.mean() > 0.95
    times = tracks.times[valid]
    # Error bound: a nearest sample is <= 0.5 ms away at < 0.4 m/s; a linear
    # interpolation over <= 20 ms of this motion deviates by < a dt^2 / 8 ~ 2e-5 m.
    err = np.linalg.norm(tracks.positions[0, valid] - position(times), axis=1)
    assert err.max() < 3e-4
    angle = (rotation(times).inv() * Rotation.from_quat(tracks.quaternions[0, valid])).magnitude()
    assert angle.max() < 2.0 * 0.0005 + 1e-9  # slerp is exact for constant angular velocity


def test_long_gaps_are_never_bridged_and_short_ones_exactly() -> None:
    q = Rotation.from_euler("z", np.array([[0.0], [90.0], [90.0], [0.0]]), degrees=True).as_quat()
    body = BodySamples(
        stamps=np.array([0.0, 0.1, 0.2, 0.9]),  # gaps of 100 ms, 100 ms, 700 ms
        positions=np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 2, 0], [0.0, 0, 0]]),
        quaternions=q,
    )
    clock = FrameClock(rate_hz=40, tolerance=0.001, max_gap=0.15)  # frames every 25 ms
    tracks = tracks_from_samples(("b",), {"b": body}, clock)
    t, valid, p = tracks.times, tracks.valid[0], tracks.positions[0]
    np.testing.assert_array_equal(valid, (t <= 0.2 + 1e-9) | (t >= 0.9 - 1e-9))
    k = int(np.argmin(np.abs(t - 0.05)))  # the middle of the first gap
    np.testing.assert_allclose(p[k], [0.5, 0, 0], atol=1e-12)
    yaw = Rotation.from_quat(tracks.quaternions[0, k]).as_euler("xyz", degrees=True)[2]
    assert yaw == pytest.approx(45.0, abs=1e-9)
    k = int(np.argmin(np.abs(t - 0.175)))
    np.testing.assert_allclose(p[k], [1.0, 1.5, 0], atol=1e-12)


def test_nearest_sample_prefers_the_earlier_on_a_tie() -> None:
    body = BodySamples(
        np.array([0.09, 0.11]),
        np.array([[1.0, 0, 0], [2.0, 0, 0]]),
        np.tile([0, 0, 0, 1.0], (2, 1)),
    )
    clock = FrameClock(rate_hz=10, tolerance=0.0101, max_gap=0.0)
    tracks = tracks_from_samples(("b",), {"b": body}, clock)
    k = int(np.argmin(np.abs(tracks.times - 0.1)))
    assert tracks.valid[0, k]
    # 0.1 - 0.09 and 0.11 - 0.1 differ only by rounding; both are within the tolerance.
    want = 1.0 if (0.1 - 0.09) <= (0.11 - 0.1) else 2.0
    assert tracks.positions[0, k, 0] == want


def stream(samples: dict[str, BodySamples], clock: FrameClock) -> tuple[FrameAssembler, list]:
    names = tuple(samples)
    events = sorted(
        (float(s.stamps[i]), b, i)
        for b, s in enumerate(samples.values())
        for i in range(s.stamps.size)
    )
    assembler = FrameAssembler(names, clock)
    frames = []
    for stamp, b, i in events:
        body = samples[names[b]]
        frames += assembler.push(b, stamp, body.positions[i], body.quaternions[i])
    frames += assembler.flush()
    return assembler, frames


def assert_tracks_identical(a: PoseTracks, b: PoseTracks) -> None:
    assert a.bodies == b.bodies
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.quaternions, b.quaternions)


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(
    "clock",
    [
        FrameClock(rate_hz=120),
        FrameClock(rate_hz=100, tolerance=0.003, max_gap=0.08, max_skew=0.08),
    ],
)
def test_streaming_equals_batch_exactly(seed: int, clock: FrameClock) -> None:
    raw = random_raw_bodies(seed)
    samples = cleaned(raw)
    assembler, frames = stream(raw, clock)
    assert_tracks_identical(
        tracks_from_frames(tuple(samples), frames),
        tracks_from_samples(tuple(samples), samples, clock),
    )
    assert [f.index for f in frames] == list(range(frames[0].index, frames[0].index + len(frames)))
    # the never-seen body and the long occlusion forced frames out by max_skew
    assert assembler.stats.frames_by_skew > 0
    assert sum(assembler.stats.accepted) == sum(s.stamps.size for s in samples.values())


def test_streaming_emits_a_frame_once_every_body_is_past_it() -> None:
    clock = FrameClock(rate_hz=10, tolerance=0.02, max_gap=0.0, max_skew=0.5)
    assembler = FrameAssembler(("a", "b"), clock)
    q = [0, 0, 0, 1]
    assert assembler.push(0, 0.0, [0, 0, 0], q) == []  # b has nothing at/after t=0 yet
    frames = assembler.push(1, 0.01, [1, 0, 0], q)
    assert [f.index for f in frames] == [0] and frames[0].valid.all()
    assert assembler.push(0, 0.1, [0, 0, 0], q) == []  # frame 1 waits for b
    # b stays silent: frame 1 is released once a's newest stamp is > 0.5 s past it.
    assert assembler.push(0, 0.6, [0, 0, 0], q) == []
    frames = assembler.push(0, 0.61, [0, 0, 0], q)
    assert [f.index for f in frames] == [1]
    np.testing.assert_array_equal(frames[0].valid, [True, False])
    assert assembler.stats.frames_by_skew == 1
    rest = assembler.flush()
    assert [f.index for f in rest] == [2, 3, 4, 5, 6]


def test_streaming_drops_and_counts_bad_samples_and_keeps_memory_bounded() -> None:
    clock = FrameClock(rate_hz=100)
    assembler = FrameAssembler(("a",), clock)
    q = [0, 0, 0, 2.0]
    for i in range(2000):
        assembler.push(0, i / 100, [i, 0, 0], q)
    assembler.push(0, 19.0, [0, 0, 0], q)  # older than the previous sample
    assembler.push(0, 5.0, [0, 0, 0], q)  # 15 s back: an outlier stamp, held
    assembler.push(0, 20.5, [math.nan, 0, 0], q)
    assembler.push(0, 20.6, [0, 0, 0], [0, 0, 0, 0])
    assembler.push(0, 20.7, [0, 0, 0], [0, 0, math.inf, 1])
    assembler.push(0, 20.0, [0, 0, 0], q)  # coherent again: the held outlier is dropped
    stats = assembler.stats
    assert (stats.accepted, stats.dropped_out_of_order, stats.dropped_invalid) == ([2001], [1], [3])
    assert stats.dropped_outlier == [1] and stats.time_jumps == 0
    assert stats.frames_emitted == 2001  # each frame emitted as soon as its sample arrived
    assert len(assembler._states[0].samples) <= 2


def test_batch_rejects_unclean_samples() -> None:
    clock = FrameClock(rate_hz=10)
    q = np.tile([0, 0, 0, 1.0], (2, 1))
    with pytest.raises(ValueError, match="strictly increasing"):
        tracks_from_samples(
            ("a",), {"a": BodySamples(np.array([1.0, 1.0]), np.zeros((2, 3)), q)}, clock
        )
    with pytest.raises(ValueError, match="must be unit"):
        tracks_from_samples(
            ("a",), {"a": BodySamples(np.array([1.0, 2.0]), np.zeros((2, 3)), 2 * q)}, clock
        )


def test_no_samples_gives_empty_tracks() -> None:
    tracks = tracks_from_samples(("a", "b"), {}, FrameClock(rate_hz=10))
    assert tracks.n_frames == 0 and tracks.valid.shape == (2, 0)
    assert FrameAssembler(("a",), FrameClock(rate_hz=10)).flush() == []


def test_clock_rejects_a_skew_that_would_break_live_equals_offline() -> None:
    with pytest.raises(ValueError, match="max_skew"):
        FrameClock(rate_hz=120, max_gap=0.2, max_skew=0.1)
    with pytest.raises(ValueError, match="rate_hz"):
        FrameClock(rate_hz=0)
    assert FrameClock(rate_hz=120, max_gap=0.3).max_skew_s == 0.3
    assert FrameClock(rate_hz=120).tolerance_s == pytest.approx(1 / 240)


def test_clock_grid_bounds_are_exact_for_awkward_rates() -> None:
    for rate in (29.97, 120.0, 7.3):
        clock = FrameClock(rate_hz=rate, tolerance=0.0)
        for stamp in np.random.default_rng(0).uniform(0, 1e5, 200):
            first, last = clock.first_index(stamp), clock.last_index(stamp)
            assert first / rate >= stamp > (first - 1) / rate
            assert last / rate <= stamp < (last + 1) / rate


def test_sample_cleaning_and_stamps_agree_between_scalar_and_array_use() -> None:
    stamps = np.array([0.0, 1.0, 2.0, np.nan, 4.0, 5.0])
    positions = np.array([[0, 0, 0], [np.inf, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [1, 2, 3.0]])
    quaternions = np.array(
        [[0, 0, 0, 2.0], [0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 0, 1], [np.nan, 0, 0, 1], [1, 1, 1, 1]]
    )
    keep, unit = clean_pose_samples(stamps, positions, quaternions)
    np.testing.assert_array_equal(keep, [True, False, False, False, False, True])
    np.testing.assert_array_equal(unit[keep], [[0, 0, 0, 1.0], [0.5, 0.5, 0.5, 0.5]])
    for i in range(len(stamps)):  # one sample at a time, as the live node cleans them
        keep_one, unit_one = clean_pose_samples(stamps[i], positions[i], quaternions[i])
        assert bool(keep_one) == keep[i]
        if keep[i]:
            np.testing.assert_array_equal(unit_one, unit[i])
    sec = np.array([0, 1_700_000_000, 12])
    nanosec = np.array([999_999_999, 123_456_789, 0])
    seconds = stamp_seconds(sec, nanosec)
    assert seconds[2] == 12.0 and seconds[0] == pytest.approx(1.0, abs=1e-9)
    assert seconds[1] == pytest.approx(1_700_000_000.123456789, abs=3e-7)
    for i in range(3):
        assert float(stamp_seconds(int(sec[i]), int(nanosec[i]))) == seconds[i]


def test_reset_starts_a_new_clock_after_a_time_jump_backwards() -> None:
    raw = random_raw_bodies(seed=4)
    clock = FrameClock(rate_hz=120)
    _, first_pass = stream(raw, clock)
    assembler, _ = stream(raw, clock)
    # a looped replay: the same stamps again are all out of order without a reset ...
    body = raw["body1"]
    assert assembler.push(1, float(body.stamps[0]), body.positions[0], body.quaternions[0]) == []
    assert assembler.stats.dropped_out_of_order[1] == 1
    # ... and after one, the second pass gives the first pass's frames again
    assembler.reset()
    names = tuple(raw)
    events = sorted(
        (float(s.stamps[i]), b, i) for b, s in enumerate(raw.values()) for i in range(s.stamps.size)
    )
    second_pass = []
    for stamp, b, i in events:
        samples = raw[names[b]]
        second_pass += assembler.push(b, stamp, samples.positions[i], samples.quaternions[i])
    second_pass += assembler.flush()
    assert_tracks_identical(
        tracks_from_frames(names, second_pass), tracks_from_frames(names, first_pass)
    )


def test_slerp_one_matches_scipy_slerp() -> None:
    rng = np.random.default_rng(7)
    starts = Rotation.random(300, random_state=8)
    # far apart, near-identical, and near-opposite (180 degree) rotation pairs
    steps = Rotation.from_rotvec(
        np.concatenate(
            [
                Rotation.random(100, random_state=9).as_rotvec(),
                rng.normal(size=(100, 3)) * 1e-7,
                rng.normal(size=(100, 3)) / np.sqrt(3) * (np.pi - 1e-3),
            ]
        )
    )
    ends = steps * starts
    flips = rng.choice([-1.0, 1.0], size=(300, 1))
    for q0, q1, w in zip(
        starts.as_quat(), ends.as_quat() * flips, rng.uniform(0, 1, 300), strict=True
    ):
        got = np.array(slerp_one(tuple(q0), tuple(q1), float(w)))
        assert_same_up_to_sign(got, scipy_slerp(q0, q1, float(w)))
        assert abs(np.linalg.norm(got) - 1.0) < 1e-14
    q = (0.0, 0.0, 0.0, 1.0)
    assert slerp_one(q, q, 0.3) == q


def test_one_stamp_far_ahead_is_dropped_and_the_next_frame_follows() -> None:
    """A pose stamped a day ahead must not make the assembler emit a day of frames."""
    clock = FrameClock(rate_hz=100)
    assembler = FrameAssembler(("a", "b"), clock)
    q = [0, 0, 0, 1]
    for i in range(50):
        assembler.push(0, i / 100, [0, 0, 0], q)
        assembler.push(1, i / 100 + 0.001, [0, 0, 0], q)
    emitted = assembler.stats.frames_emitted
    assert assembler.push(0, 0.5 + 86400.0, [0, 0, 0], q) == []  # held, nothing emitted
    frames = assembler.push(0, 0.5, [0, 0, 0], q) + assembler.push(1, 0.501, [0, 0, 0], q)
    assert [f.index for f in frames] == [50]  # the very next frame, no skipped clock
    assert assembler.stats.dropped_outlier == [1, 0]
    assert assembler.stats.frames_emitted == emitted + 1 and assembler.stats.time_jumps == 0


def test_a_confirmed_time_jump_starts_a_new_segment() -> None:
    clock = FrameClock(rate_hz=100)
    assembler = FrameAssembler(("a",), clock, max_stamp_jump_s=1.0, jump_confirmation=5)
    q = [0, 0, 0, 1]
    frames = []
    for i in range(100):
        frames += assembler.push(0, 30.0 + i / 100, [i, 0, 0], q)
    for i in range(4):  # the clock went back 20 s: held until confirmed
        assert assembler.push(0, 10.0 + i / 100, [0, 0, 0], q) == []
    frames += assembler.push(0, 10.04, [0, 0, 0], q)  # the fifth confirms the jump
    frames += assembler.flush()
    assert assembler.stats.time_jumps == 1 and assembler.stats.dropped_outlier == [0]
    old = [f for f in frames if f.segment == 0]
    new = [f for f in frames if f.segment == 1]
    assert old[-1].time == pytest.approx(30.99) and len(old) == 100
    assert [round(f.time, 2) for f in new] == [10.0, 10.01, 10.02, 10.03, 10.04]  # none lost


def test_a_first_sample_far_off_is_left_behind_by_a_jump() -> None:
    clock = FrameClock(rate_hz=100)
    assembler = FrameAssembler(("a",), clock, jump_confirmation=3)
    q = [0, 0, 0, 1]
    frames = assembler.push(0, 1e9, [0, 0, 0], q)  # bogus first stamp
    for i in range(20):
        frames += assembler.push(0, 5.0 + i / 100, [0, 0, 0], q)
    assert assembler.stats.time_jumps == 1
    real = [f for f in frames if f.segment == 1]
    assert len(frames) < 25 and len(real) >= 17 and real[0].time == pytest.approx(5.0)


def test_a_gap_the_receive_clock_spans_too_is_no_jump() -> None:
    """Stamps that advance 3 s while the receive clock advances 3 s too (a node that was
    stalled, a tracker that paused) are a gap; the same step with the receive clock at a
    standstill, or judged on stamps alone, is a jump."""
    clock = FrameClock(rate_hz=100)
    q = [0, 0, 0, 1]

    def run(received_offset: float | None, frozen: bool) -> FrameAssembler:
        assembler = FrameAssembler(("a",), clock, max_stamp_jump_s=1.0, jump_confirmation=5)
        for i in range(100):
            t = i / 100
            received = None if received_offset is None else t + received_offset
            assembler.push(0, t, [0, 0, 0], q, received)
        for i in range(20):
            t = 4.0 + i / 100
            if received_offset is None:
                received = None
            else:
                received = (0.99 if frozen else t) + received_offset
            assembler.push(0, t, [0, 0, 0], q, received)
        return assembler

    gap = run(received_offset=1e9, frozen=False)  # receive clock: any origin
    assert gap.stats.time_jumps == 0 and gap.stats.dropped_outlier == [0]
    assert gap.stats.accepted == [120]
    for jumped in (run(None, frozen=False), run(1e9, frozen=True)):
        assert jumped.stats.time_jumps == 1


def test_frames_far_behind_the_newest_sample_are_shed_and_the_rest_are_unchanged() -> None:
    clock = FrameClock(rate_hz=100)  # max_skew 0.1 s
    q = [0, 0, 0, 1]
    samples = [(0, i / 100) for i in range(100)] + [(0, 3.0 + i / 100) for i in range(50)]
    samples += [(1, s) for _, s in samples]  # a second body, interleaved below
    order = sorted(samples, key=lambda item: (item[1], item[0]))
    shedding = FrameAssembler(("a", "b"), clock, max_backlog_s=0.5)
    plain = FrameAssembler(("a", "b"), clock)
    kept, every = [], []
    for body, stamp in order:
        position = [stamp, body, 0.0]
        kept += shedding.push(body, stamp, position, q)
        every += plain.push(body, stamp, position, q)
    # Brute force: the frames that became due more than max_skew + max_backlog behind the
    # newest stamp at the moment they were released are the ones shed; here exactly the
    # frames of the gap older than 3.0 - 0.6 s when the first sample after the gap arrived.
    shed = [f.index for f in every if 3.0 - f.time > 0.6 and f.time > 0.99]
    assert shedding.stats.frames_shed == len(shed) > 100
    assert [f.index for f in kept] == [f.index for f in every if f.index not in set(shed)]
    by_index = {f.index: f for f in every}
    for frame in kept:
        np.testing.assert_array_equal(frame.valid, by_index[frame.index].valid)
        np.testing.assert_array_equal(frame.positions, by_index[frame.index].positions)
    assert plain.stats.frames_shed == 0
