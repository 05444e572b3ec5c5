"""One kinesthetic demonstration: its raw streams, and the same resampled onto one clock.

Every stream comes at its own rate: the end-effector pose (robot driver), the wrench (F/T
sensor, in the sensor frame named by its ``frame_id``), tactile (no header: bag time) and the
object poses (motion capture, static or moving, with gaps). `resample_demo` puts them on one
regular clock at ``rate_hz`` over the span where the end effector (and the wrench, when there
is one) is known.

Wrench handling, in this order (docs/control.md):

1. samples that repeat the previous sample exactly (a stalled sensor driver re-publishing its
   last value) are dropped, counted, and the gap is interpolated like any other gap;
2. bias: the median of the first ``bias_window_s`` seconds, in the sensor frame, is subtracted
   (a demonstration starts at rest and out of contact; this removes the sensor offset and the
   tool's weight at the start pose);
3. each sample is rotated into the world with the end-effector orientation of the same instant
   (slerp of the pose stream at the wrench stamp), and only then interpolated onto the clock, so
   that a fast rotation between two pose samples does not mix the axes.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

FloatArray = NDArray[np.float64]


class DemoInputError(ValueError):
    """A demonstration cannot be used (no end-effector pose, too short, ...)."""


@dataclass
class PoseStream:
    stamps: FloatArray  # (N,) seconds
    positions: FloatArray  # (N, 3)
    quaternions: FloatArray  # (N, 4) x, y, z, w


@dataclass
class VectorStream:
    stamps: FloatArray  # (N,)
    values: FloatArray  # (N, D)


@dataclass
class DemoInput:
    """The raw streams of one demonstration (times on the bag / header clock)."""

    end_effector: PoseStream
    wrench: VectorStream | None = None  # (N, 6) force N, torque Nm, sensor frame
    tactile: VectorStream | None = None  # (N, K)
    objects: dict[str, PoseStream] = field(default_factory=dict)
    name: str = ""


@dataclass
class DemoFrames:
    """A demonstration on one regular clock; wrench in the world frame, bias removed."""

    times: FloatArray  # (T,)
    ee_positions: FloatArray  # (T, 3) world
    ee_quaternions: FloatArray  # (T, 4)
    force: FloatArray  # (T, 3) world, N (zeros without a wrench stream)
    torque: FloatArray  # (T, 3) world, Nm
    tactile: FloatArray  # (T, K) (K = 0 without a tactile stream)
    objects: dict[str, tuple[FloatArray, FloatArray]]  # name -> positions (T,3), quats (T,4)
    bias: FloatArray  # (6,) the subtracted sensor-frame bias
    dropped: dict[str, int]  # reason -> count of input samples not used
    name: str = ""
    # False where the wrench is unknown: inside a gap of the wrench stream longer than both
    # STALE_PERIODS of its own median sample period and `stale_gap_s` (a stalled driver whose
    # held values were dropped); None: known throughout (or no wrench at all).
    force_known: NDArray[np.bool_] | None = None

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def frames(self, part: slice, name: str | None = None) -> DemoFrames:
        """The frames `part` of this demonstration (every per-frame array sliced alike) as a
        demonstration of their own, with nothing dropped from it yet."""
        return replace(
            self,
            times=self.times[part],
            ee_positions=self.ee_positions[part],
            ee_quaternions=self.ee_quaternions[part],
            force=self.force[part],
            torque=self.torque[part],
            tactile=self.tactile[part],
            objects={n: (p[part], q[part]) for n, (p, q) in self.objects.items()},
            dropped={},
            name=self.name if name is None else name,
            force_known=None if self.force_known is None else self.force_known[part],
        )


def clean_pose_stream(stream: PoseStream, dropped: dict[str, int], label: str) -> PoseStream:
    """Finite, unit-normalisable, strictly increasing samples (the rest dropped and counted)."""
    stamps = np.asarray(stream.stamps, dtype=np.float64)
    positions = np.asarray(stream.positions, dtype=np.float64).reshape(-1, 3)
    quaternions = np.asarray(stream.quaternions, dtype=np.float64).reshape(-1, 4)
    norms = np.linalg.norm(quaternions, axis=1)
    good = (
        np.isfinite(stamps)
        & np.isfinite(positions).all(axis=1)
        & np.isfinite(quaternions).all(axis=1)
        & (norms > 1e-9)
    )
    _count(dropped, f"{label}: non-finite or zero-norm", int((~good).sum()))
    stamps, positions = stamps[good], positions[good]
    quaternions = quaternions[good] / norms[good, None]
    order = _increasing(stamps, dropped, label)
    return PoseStream(stamps[order], positions[order], quaternions[order])


def clean_vector_stream(
    stream: VectorStream, dropped: dict[str, int], label: str, drop_repeats: bool
) -> VectorStream:
    stamps = np.asarray(stream.stamps, dtype=np.float64)
    values = np.asarray(stream.values, dtype=np.float64)
    values = values.reshape(len(stamps), -1)
    good = np.isfinite(stamps) & np.isfinite(values).all(axis=1)
    _count(dropped, f"{label}: non-finite", int((~good).sum()))
    stamps, values = stamps[good], values[good]
    order = _increasing(stamps, dropped, label)
    stamps, values = stamps[order], values[order]
    if drop_repeats and len(values) > 1:
        repeat = np.zeros(len(values), dtype=bool)
        repeat[1:] = (values[1:] == values[:-1]).all(axis=1)
        _count(dropped, f"{label}: repeated last value", int(repeat.sum()))
        stamps, values = stamps[~repeat], values[~repeat]
    return VectorStream(stamps, values)


def resample_demo(
    demo: DemoInput, rate_hz: float, bias_window_s: float = 0.3, stale_gap_s: float = 0.6
) -> DemoFrames:
    """Every stream of `demo` on one clock at `rate_hz` (see the module docstring)."""
    dropped: dict[str, int] = {}
    ee = clean_pose_stream(demo.end_effector, dropped, "end effector")
    if len(ee.stamps) < 2:
        raise DemoInputError(f"{demo.name or 'demo'}: fewer than 2 end-effector poses")
    wrench = None
    if demo.wrench is not None:
        wrench = clean_vector_stream(demo.wrench, dropped, "wrench", drop_repeats=True)
        if wrench.values.shape[1] != 6:
            raise DemoInputError(f"{demo.name}: wrench must have 6 values per sample")
        if len(wrench.stamps) < 2:
            wrench = None
    start, end = ee.stamps[0], ee.stamps[-1]
    if wrench is not None:
        start, end = max(start, wrench.stamps[0]), min(end, wrench.stamps[-1])
    if end - start < 2.0 / rate_hz:
        raise DemoInputError(f"{demo.name or 'demo'}: the streams overlap for less than 2 frames")
    times = start + np.arange(int(np.floor((end - start) * rate_hz)) + 1) / rate_hz

    ee_slerp = Slerp(ee.stamps, Rotation.from_quat(ee.quaternions))
    ee_positions = _interpolate(ee.stamps, ee.positions, times)
    ee_quaternions = _continuous(ee_slerp(np.clip(times, ee.stamps[0], ee.stamps[-1])).as_quat())

    force = np.zeros((len(times), 3))
    torque = np.zeros((len(times), 3))
    bias = np.zeros(6)
    force_known: NDArray[np.bool_] | None = None
    if wrench is not None:
        head = wrench.stamps <= wrench.stamps[0] + bias_window_s
        bias = np.median(wrench.values[head], axis=0) if bias_window_s > 0 else bias
        rotations = ee_slerp(np.clip(wrench.stamps, ee.stamps[0], ee.stamps[-1]))
        unbiased = wrench.values - bias
        world = np.concatenate(
            [rotations.apply(unbiased[:, :3]), rotations.apply(unbiased[:, 3:])], axis=1
        )
        resampled = _interpolate(wrench.stamps, world, times)
        force, torque = resampled[:, :3], resampled[:, 3:]
        force_known = stale_mask(wrench.stamps, times, stale_gap_s)
        _count(dropped, "wrench: frames inside stale gaps", int((~force_known).sum()))
        if force_known.all():
            force_known = None

    tactile = np.zeros((len(times), 0))
    if demo.tactile is not None:
        stream = clean_vector_stream(demo.tactile, dropped, "tactile", drop_repeats=False)
        if len(stream.stamps) >= 2:
            tactile = _interpolate(stream.stamps, stream.values, times)

    objects = {}
    for name, raw in demo.objects.items():
        poses = clean_pose_stream(raw, dropped, name)
        if len(poses.stamps) == 0:
            raise DemoInputError(f"{demo.name or 'demo'}: object {name!r} was never seen")
        objects[name] = _resample_pose(poses, times)
    return DemoFrames(
        times=times,
        ee_positions=ee_positions,
        ee_quaternions=ee_quaternions,
        force=force,
        torque=torque,
        tactile=tactile,
        objects=objects,
        bias=bias,
        dropped=dropped,
        name=demo.name,
        force_known=force_known,
    )


STALE_PERIODS = 10.0  # a wrench gap this many median sample periods long: the sensor is stale


def stale_mask(stamps: FloatArray, times: FloatArray, longest_s: float = 0.0) -> NDArray[np.bool_]:
    """(T,) False for the clock frames inside a gap of the stream longer than STALE_PERIODS
    of its median period and than `longest_s` (what lies between its two samples is
    interpolation, not a reading; learning passes the variance window: a shorter gap leaves
    most of every window measured). A frame within one period of a sample is known."""
    known = np.ones(len(times), dtype=bool)
    if len(stamps) < 2:
        return known
    gaps = np.diff(stamps)
    period = float(np.median(gaps))
    for i in np.flatnonzero(gaps > max(STALE_PERIODS * period, longest_s)):
        known &= ~((times > stamps[i] + period) & (times < stamps[i + 1] - period))
    return known


def _resample_pose(stream: PoseStream, times: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Linear / slerp interpolation across gaps, held constant before and after (static objects
    seen once are constant)."""
    if len(stream.stamps) == 1:
        n = len(times)
        return np.tile(stream.positions[0], (n, 1)), np.tile(stream.quaternions[0], (n, 1))
    positions = _interpolate(stream.stamps, stream.positions, times)
    slerp = Slerp(stream.stamps, Rotation.from_quat(stream.quaternions))
    quaternions = slerp(np.clip(times, stream.stamps[0], stream.stamps[-1])).as_quat()
    return positions, _continuous(quaternions)


def _interpolate(stamps: FloatArray, values: FloatArray, times: FloatArray) -> FloatArray:
    """Per-column linear interpolation, held at the ends."""
    return np.stack([np.interp(times, stamps, column) for column in values.T], axis=1)


def _continuous(quaternions: FloatArray) -> FloatArray:
    """Flip signs so consecutive quaternions lie in the same hemisphere."""
    q = quaternions.copy()
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    return np.asarray(q * flips[:, None])


def _increasing(stamps: FloatArray, dropped: dict[str, int], label: str) -> NDArray[np.intp]:
    """Indices that sort the stamps, without duplicated stamps (the first kept)."""
    order = np.argsort(stamps, kind="stable")
    out_of_order = int((np.diff(stamps) < 0).sum())
    _count(dropped, f"{label}: out of order (sorted)", out_of_order)
    sorted_stamps = stamps[order]
    keep = np.ones(len(order), dtype=bool)
    keep[1:] = np.diff(sorted_stamps) > 0
    _count(dropped, f"{label}: duplicate stamp", int((~keep).sum()))
    return np.asarray(order[keep])


def _count(dropped: dict[str, int], reason: str, n: int) -> None:
    if n:
        dropped[reason] = dropped.get(reason, 0) + n
