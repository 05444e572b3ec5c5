"""The frame clock: asynchronous per-body pose samples -> poses on one common clock.

Motion-capture bodies arrive asynchronously and irregularly (per-body rates below the nominal
rate, gaps of a few to tens of milliseconds, long occlusions). Everything downstream works on
frames: at frame time ``t`` each body either has a pose or is marked missing.

Clock
-----
Frame ``k`` is at time ``t_k = k / rate_hz`` — an absolute grid, so it does not depend on which
message happened to arrive first. Frames run from the first grid time a sample can fill
(``t_k >= first stamp - tolerance``) to the last (``t_k <= last stamp + tolerance``).

For each body and frame:

1. **nearest sample**: the sample closest to ``t_k`` (the earlier one on a tie) is used if it
   is no further than ``tolerance`` from ``t_k``;
2. otherwise **interpolation** between the last sample before ``t_k`` and the first at or after
   it, if both exist and are no more than ``max_gap`` apart: position linearly, rotation by
   spherical linear interpolation along the shortest arc (so the input's quaternion sign does
   not matter);
3. otherwise the body is **missing** in that frame (``valid`` False, pose zeros): we never
   bridge a gap longer than ``max_gap`` (a long occlusion stays an occlusion).

Output quaternions are unit and sign-continuous per body: each valid frame's quaternion has a
non-negative dot product with the body's previous valid one (the first has ``w >= 0``), so a
tracker's sign flips do not show up as jumps.

Parameters (`FrameClock`)
-------------------------
``rate_hz``
    Nominal frame rate (the scene's ``rate_hz``).
``tolerance`` (s, default half a frame period)
    How far a sample may be from the frame time and still count as that frame's sample. Half a
    period lets each sample serve about one frame, so a body tracked below the nominal rate shows
    gaps that step 2 fills, instead of repeated poses.
``max_gap`` (s, default 0.05)
    The longest gap between two samples that is bridged by interpolation; 0 disables it.
    50 ms covers the tracker's dropped packets; at hand speeds (1 m/s, 10 m/s^2) the linear
    error over 50 ms is ~3 mm, below marker noise. Longer gaps are occlusions.
``max_skew`` (s, default max(0.1, tolerance, max_gap))
    Streaming only: how long a frame waits for a silent body. A frame is emitted when every body
    has a sample at or past it, or when the newest stamp of any body is more than ``max_skew``
    past it (the silent body is then missing or taken from its earlier samples). It is the live
    latency during an occlusion. It must be >= tolerance and >= max_gap: then no sample that
    arrives later could have changed the frame, which is what makes streaming == batch.

API
---
``tracks_from_samples(bodies, samples, clock) -> PoseTracks``
    Batch (offline), vectorised per body. Takes clean samples as the bag reader delivers them
    (`clean_pose_samples` applied: finite, unit quaternions, strictly increasing stamps).
``FrameAssembler(bodies, clock)`` (in `common.frame_stream`)
    Streaming (live): ``push(body_index, stamp, position, quaternion) -> list[Frame]`` returns
    the frames that became complete, ``flush() -> list[Frame]`` the rest at the end of the data,
    ``reset()`` starts over after a time jump backwards (e.g. a looped replay).
    `push` takes the raw message values and cleans each sample exactly as the reader does
    (drops a non-finite value or zero-norm quaternion, normalises with the arithmetic of
    `clean_pose_samples`; drops a sample not newer than the body's previous one), counting
    drops in ``stats``. Fed a bag's samples in stamp order, it yields exactly (bit for bit) the
    frames of `tracks_from_samples` on the reader's output. O(1) amortised work per sample
    (plus O(bodies) per frame; ~7 us per sample, see test/bench/test_bench_frames.py).
``tracks_from_frames(bodies, frames) -> PoseTracks``
    Stack emitted frames into tracks.
``slerp_one(q0, q1, weight)``
    The rotation interpolation of step 2, one pair at a time (used by both paths).
``stamp_seconds(sec, nanosec)``, ``clean_pose_samples(stamps, positions, quaternions)``,
``normalise_quaternions(q)``
    The one definition of message stamp -> seconds and of sample cleaning, shared by the bag
    reader and the live node: live == offline needs the same floating-point operations
    (normalising twice is not idempotent in floating point, so it happens exactly once).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.types import BodySamples, BoolArray, FloatArray, PoseTracks

DEFAULT_MAX_GAP = 0.05
UNIT_TOLERANCE = 1e-6  # |norm - 1| accepted as "unit" by the batch clock
DEFAULT_MIN_SKEW = 0.1
# The most body-frames (bodies x frames) a recording may put on the clock: 56 bytes each, about
# 2.8 GB; 16 bodies at 120 Hz for 7 hours. Past it the data, not the clock, is at fault.
MAX_BODY_FRAMES = 50_000_000


class FrameSpanError(ValueError):
    """The samples span more frames than `MAX_BODY_FRAMES` allows."""


@dataclass(frozen=True)
class FrameClock:
    """Parameters of the frame clock (see the module docstring)."""

    rate_hz: float
    tolerance: float | None = None  # None: half a frame period
    max_gap: float = DEFAULT_MAX_GAP
    max_skew: float | None = None  # None: max(0.1, tolerance, max_gap)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"frame clock: rate_hz must be positive, got {self.rate_hz}")
        for name in ("tolerance", "max_gap", "max_skew"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"frame clock: {name} must be >= 0 seconds, got {value}")
        if self.max_skew is not None and self.max_skew < max(self.tolerance_s, self.max_gap):
            raise ValueError(
                f"frame clock: max_skew ({self.max_skew} s) must be >= tolerance "
                f"({self.tolerance_s} s) and >= max_gap ({self.max_gap} s), otherwise a live "
                "run could emit a frame that a later sample would have changed"
            )

    @property
    def tolerance_s(self) -> float:
        return 0.5 / self.rate_hz if self.tolerance is None else self.tolerance

    @property
    def max_skew_s(self) -> float:
        if self.max_skew is not None:
            return self.max_skew
        return max(DEFAULT_MIN_SKEW, self.tolerance_s, self.max_gap)

    def time_of(self, index: int) -> float:
        return index / self.rate_hz

    def first_index(self, first_stamp: float) -> int:
        """The first frame a sample at `first_stamp` can fill: min k with t_k >= stamp - tol."""
        bound = first_stamp - self.tolerance_s
        index = math.ceil(bound * self.rate_hz)
        # The product may round across an integer: settle on the exact predicate on t_k.
        while self.time_of(index - 1) >= bound:
            index -= 1
        while self.time_of(index) < bound:
            index += 1
        return index

    def last_index(self, last_stamp: float) -> int:
        """The last frame a sample at `last_stamp` can fill: max k with t_k <= stamp + tol."""
        bound = last_stamp + self.tolerance_s
        index = math.floor(bound * self.rate_hz)
        while self.time_of(index + 1) <= bound:
            index += 1
        while self.time_of(index) > bound:
            index -= 1
        return index


def _quaternion_norm(q: FloatArray) -> FloatArray:
    """Norm of (..., 4) quaternions, written out so batch and streaming round identically."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.sqrt(x * x + y * y + z * z + w * w)


def normalise_quaternions(quaternions: FloatArray) -> FloatArray:
    """Unit quaternions (..., 4); rows must have a positive finite norm."""
    return quaternions / _quaternion_norm(quaternions)[..., None]


def clean_pose_samples(
    stamps: FloatArray, positions: FloatArray, quaternions: FloatArray
) -> tuple[BoolArray, FloatArray]:
    """Which samples are usable (finite, non-zero quaternion) and their unit quaternions.

    Returns `(keep, unit)`: `unit[keep]` are the normalised quaternions of the kept samples
    (rows not kept hold unspecified values).
    """
    with np.errstate(over="ignore"):  # garbage values overflow to inf: dropped just below
        norms = _quaternion_norm(quaternions)
    keep = (
        np.isfinite(stamps)
        & np.isfinite(positions).all(axis=-1)
        & np.isfinite(norms)
        & (norms > 0.0)
    )
    safe = np.where(keep, norms, 1.0)
    return keep, quaternions / safe[..., None]


def _quaternion_dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return (
        a[..., 0] * b[..., 0]
        + a[..., 1] * b[..., 1]
        + a[..., 2] * b[..., 2]
        + a[..., 3] * b[..., 3]
    )


Quaternion = tuple[float, float, float, float]
Position = tuple[float, float, float]


def slerp_one(start: Quaternion, end: Quaternion, weight: float) -> Quaternion:
    """Spherical linear interpolation of two unit quaternions along the shortest arc.

    Hand-written rather than scipy's `Slerp` (which it matches to ~1e-15, see the tests) for
    two reasons: the live path interpolates one body-frame at a time and `Slerp` costs
    ~150-250 us per call against ~3 us here; and live == offline needs bit-identical results,
    which one scalar implementation used by both paths guarantees by construction.
    """
    x0, y0, z0, w0 = start
    x1, y1, z1, w1 = end
    if x0 * x1 + y0 * y1 + z0 * z1 + w0 * w1 < 0.0:  # the other sign is the shorter arc
        x1, y1, z1, w1 = -x1, -y1, -z1, -w1
    # Angle between the quaternions on the unit 3-sphere, accurate also near 0 (acos is not).
    chord = math.sqrt((x0 - x1) ** 2 + (y0 - y1) ** 2 + (z0 - z1) ** 2 + (w0 - w1) ** 2)
    across = math.sqrt((x0 + x1) ** 2 + (y0 + y1) ** 2 + (z0 + z1) ** 2 + (w0 + w1) ** 2)
    angle = 2.0 * math.atan2(chord, across)
    if angle < 1e-9:  # (numerically) the same rotation: slerp == lerp to rounding
        a, b = 1.0 - weight, weight
    else:
        sine = math.sin(angle)
        a, b = math.sin((1.0 - weight) * angle) / sine, math.sin(weight * angle) / sine
    return (a * x0 + b * x1, a * y0 + b * y1, a * z0 + b * z1, a * w0 + b * w1)


def _align_signs(quaternions: FloatArray, valid: BoolArray) -> None:
    """Make one body's valid quaternions sign-continuous, in place (see module docstring).

    Frame i keeps its sign when its dot product with the previous valid frame's *input*
    quaternion is >= 0, and flips otherwise; the cumulative product of those flips is the
    sign relative to the first valid frame, whose own sign makes w >= 0. This equals the
    streaming rule "dot with the previous *output* >= 0" exactly, because negation is exact.
    """
    rows = np.flatnonzero(valid)
    if rows.size == 0:
        return
    q = quaternions[rows]
    steps = np.where(_quaternion_dot(q[1:], q[:-1]) >= 0.0, 1.0, -1.0)
    first = 1.0 if q[0, 3] >= 0.0 else -1.0
    signs = np.concatenate(([first], first * np.cumprod(steps)))
    quaternions[rows] = q * signs[:, None]


def _check_samples(name: str, samples: BodySamples) -> None:
    n = samples.stamps.shape[0]
    if samples.stamps.shape != (n,) or samples.positions.shape != (n, 3):
        raise ValueError(f"body {name!r}: stamps (N,) / positions (N, 3) shapes disagree")
    if samples.quaternions.shape != (n, 4):
        raise ValueError(f"body {name!r}: quaternions must be (N, 4)")
    if not (
        np.isfinite(samples.stamps).all()
        and np.isfinite(samples.positions).all()
        and np.isfinite(samples.quaternions).all()
    ):
        raise ValueError(f"body {name!r}: non-finite stamp, position or quaternion")
    if n > 1 and not (np.diff(samples.stamps) > 0).all():
        raise ValueError(f"body {name!r}: stamps must be strictly increasing")
    if n and not (np.abs(_quaternion_norm(samples.quaternions) - 1.0) < UNIT_TOLERANCE).all():
        raise ValueError(
            f"body {name!r}: quaternions must be unit (clean them with clean_pose_samples)"
        )


def tracks_from_samples(
    bodies: Sequence[str], samples: Mapping[str, BodySamples], clock: FrameClock
) -> PoseTracks:
    """Batch frame clock: every body of `bodies` on the common clock (see module docstring).

    `samples` must be clean (as the bag reader delivers them): finite, strictly increasing
    stamps, unit quaternions of either sign. A body that is absent from `samples` or has no
    sample is missing in every frame.
    """
    names = tuple(bodies)
    for name in names:
        if name in samples:
            _check_samples(name, samples[name])
    stamp_arrays = [samples[n].stamps for n in names if n in samples and samples[n].stamps.size]
    if not stamp_arrays:
        empty = np.zeros(0)
        return PoseTracks(
            names,
            empty,
            np.zeros((len(names), 0, 3)),
            np.zeros((len(names), 0, 4)),
            np.zeros((len(names), 0), dtype=bool),
        )
    first = clock.first_index(min(float(s[0]) for s in stamp_arrays))
    last = clock.last_index(max(float(s[-1]) for s in stamp_arrays))
    if (last - first + 1) * max(len(names), 1) > MAX_BODY_FRAMES:
        raise FrameSpanError(
            f"the samples span {(last - first + 1) / clock.rate_hz:.0f} s "
            f"({last - first + 1} frames of {len(names)} bodies at {clock.rate_hz:g} Hz), more "
            f"than the {MAX_BODY_FRAMES:.0e} body-frames one recording may hold: split the bag"
        )
    indices = np.arange(first, last + 1)
    times = indices / clock.rate_hz  # same division as FrameClock.time_of
    n_frames = times.size
    positions = np.zeros((len(names), n_frames, 3))
    quaternions = np.zeros((len(names), n_frames, 4))
    valid = np.zeros((len(names), n_frames), dtype=bool)
    tolerance = clock.tolerance_s

    for b, name in enumerate(names):
        body = samples.get(name)
        if body is None or body.stamps.size == 0:
            continue
        stamps = body.stamps
        unit = body.quaternions
        n = stamps.size
        after = np.searchsorted(stamps, times, side="left")  # first sample with stamp >= t
        before = after - 1  # last sample with stamp < t
        has_before, has_after = before >= 0, after < n
        before_c, after_c = np.clip(before, 0, n - 1), np.clip(after, 0, n - 1)
        distance_before = np.where(has_before, times - stamps[before_c], np.inf)
        distance_after = np.where(has_after, stamps[after_c] - times, np.inf)
        take_before = distance_before <= distance_after  # ties go to the earlier sample
        nearest = np.where(take_before, before_c, after_c)
        matched = np.where(take_before, distance_before, distance_after) <= tolerance
        positions[b, matched] = body.positions[nearest[matched]]
        quaternions[b, matched] = unit[nearest[matched]]

        gap = stamps[after_c] - stamps[before_c]
        bridge = ~matched & has_before & has_after & (gap <= clock.max_gap)
        if bridge.any():
            lo, hi = before_c[bridge], after_c[bridge]
            weight = distance_before[bridge] / gap[bridge]
            start = body.positions[lo]
            positions[b, bridge] = start + weight[:, None] * (body.positions[hi] - start)
            quaternions[b, bridge] = [
                slerp_one(q0, q1, w)
                for q0, q1, w in zip(
                    unit[lo].tolist(), unit[hi].tolist(), weight.tolist(), strict=True
                )
            ]
        valid[b] = matched | bridge
        _align_signs(quaternions[b], valid[b])
    return PoseTracks(names, times, positions, quaternions, valid)
