"""Per glove frame features of a manipulation demonstration (the CLM's input).

The clock is the glove's: one feature row per `sensor_msgs/JointState` message (~30 Hz). With
one hand and objects ``o_1 .. o_n`` the columns are (the paper's f0-f8 for n = 2):

* ``f0`` = sum of the joint angles (how closed the hand is), ``f1`` = df0/dt;
* ``|v_hand|``, ``|v_o_i|`` for every object;
* ``v_hand . v_o_i`` for every object, ``v_o_i . v_o_j`` for every object pair;
* ``|p_hand - p_o_i|`` for every object (ours, not the paper's: an object held still moves no
  more than one lying on the table, and the joint sums of two grasps can be close; the hand's
  distance tells which one it holds; docs/clm.md has the measurement);
* the frame index.

Poses come on their own clocks and rates. A body's position at a glove stamp is linearly
interpolated between its samples just before and at/after the stamp when they are no more than
``max_gap`` apart; otherwise the body is *flagged* at that frame: every feature that uses it has
no evidence there (``evidence`` False). Velocities are backward differences between consecutive
glove frames (both ends must be resampled), so a frame's features depend only on data up to
``max_gap`` after its stamp: the live node can compute them with a fixed latency
(`FeatureStream`) and gets the batch result (`compute_features`) exactly.

Scaling (`FeatureScaling`: log compression of the motion columns, then per column standard
deviation over the frames with evidence) is learned on training data and stored in the model.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

DEFAULT_MAX_GAP_S = 0.2
POSE_BUFFER = 4096  # pose samples kept per body by `FeatureStream` (34 s at 120 Hz)


def feature_names(objects: Sequence[str]) -> tuple[str, ...]:
    names = ["f0_joint_sum", "f1_joint_sum_rate", "speed_hand"]
    names += [f"speed_{o}" for o in objects]
    names += [f"dot_hand_{o}" for o in objects]
    names += [f"dot_{a}_{b}" for i, a in enumerate(objects) for b in objects[i + 1 :]]
    names += [f"distance_hand_{o}" for o in objects]
    names.append("frame_index")
    return tuple(names)


@dataclass
class ActionFeatures:
    """Feature rows on the glove clock."""

    times: FloatArray  # (N,) glove stamps, seconds
    values: FloatArray  # (N, D); unspecified where evidence is False
    evidence: BoolArray  # (N, D)
    names: tuple[str, ...]

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def window(self, start: int, stop: int) -> ActionFeatures:
        """Frames [start, stop) with the frame index counted from the window start."""
        values = self.values[start:stop].copy()
        values[:, -1] -= start
        return ActionFeatures(
            self.times[start:stop], values, self.evidence[start:stop].copy(), self.names
        )


def resample_positions(
    stamps: FloatArray, positions: FloatArray, times: FloatArray, max_gap: float
) -> tuple[FloatArray, BoolArray]:
    """Positions at ``times`` (linear between bracketing samples no more than max_gap apart)."""
    out = np.zeros((len(times), 3))
    valid = np.zeros(len(times), dtype=bool)
    if len(stamps) == 0:
        return out, valid
    after = np.searchsorted(stamps, times, side="left")  # first sample at or after
    exact = (after < len(stamps)) & (stamps[np.minimum(after, len(stamps) - 1)] == times)
    before = after - 1
    bracketed = (before >= 0) & (after < len(stamps))
    b = np.clip(before, 0, len(stamps) - 1)
    a = np.clip(after, 0, len(stamps) - 1)
    gap = stamps[a] - stamps[b]
    bracketed &= gap <= max_gap
    weight = np.where(bracketed & (gap > 0), (times - stamps[b]) / np.where(gap > 0, gap, 1.0), 0)
    out[bracketed] = positions[b[bracketed]] + weight[bracketed, None] * (
        positions[a[bracketed]] - positions[b[bracketed]]
    )
    out[exact] = positions[a[exact]]
    valid = bracketed | exact
    return out, valid


def features_from_resampled(
    times: FloatArray,
    joint_sum: FloatArray,
    positions: FloatArray,
    valid: BoolArray,
    first_index: int = 0,
    names: tuple[str, ...] = (),
) -> ActionFeatures:
    """Features from the joint sum (N,) and resampled body positions (B, N, 3), hand first.

    Frame 0 of the block has no velocity evidence (no previous frame) unless ``first_index``
    > 0, in which case the caller passes one extra leading frame (see `FeatureStream`).
    """
    n_bodies = positions.shape[0]
    n = len(times)
    dt = np.diff(times)
    velocity = np.zeros_like(positions)
    velocity_ok = np.zeros((n_bodies, n), dtype=bool)
    if n > 1:
        velocity[:, 1:] = np.diff(positions, axis=1) / dt[None, :, None]
        velocity_ok[:, 1:] = valid[:, 1:] & valid[:, :-1]
    rate = np.zeros(n)
    rate_ok = np.zeros(n, dtype=bool)
    if n > 1:
        rate[1:] = np.diff(joint_sum) / dt
        rate_ok[1:] = True
    columns = [joint_sum, rate]
    evidence = [np.ones(n, dtype=bool), rate_ok]
    for body in range(n_bodies):
        columns.append(np.linalg.norm(velocity[body], axis=1))
        evidence.append(velocity_ok[body])
    for body in range(1, n_bodies):
        columns.append(np.einsum("ij,ij->i", velocity[0], velocity[body]))
        evidence.append(velocity_ok[0] & velocity_ok[body])
    for i in range(1, n_bodies):
        for j in range(i + 1, n_bodies):
            columns.append(np.einsum("ij,ij->i", velocity[i], velocity[j]))
            evidence.append(velocity_ok[i] & velocity_ok[j])
    for body in range(1, n_bodies):
        columns.append(np.linalg.norm(positions[body] - positions[0], axis=1))
        evidence.append(valid[0] & valid[body])
    columns.append(np.arange(first_index, first_index + n, dtype=float))
    evidence.append(np.ones(n, dtype=bool))
    values = np.stack(columns, axis=1)
    ok = np.stack(evidence, axis=1)
    values[~ok] = 0.0
    return ActionFeatures(times, values, ok, names)


def compute_features(
    glove_times: FloatArray,
    joint_angles: FloatArray,
    body_stamps: Sequence[FloatArray],
    body_positions: Sequence[FloatArray],
    objects: Sequence[str],
    max_gap: float = DEFAULT_MAX_GAP_S,
) -> ActionFeatures:
    """Batch features. ``body_*``: the hand first, then the objects in ``objects`` order."""
    if len(body_stamps) != len(objects) + 1:
        raise ValueError("body samples must be the hand's followed by one per object")
    if joint_angles.shape[0] != len(glove_times):
        raise ValueError("one joint-angle row per glove stamp is needed")
    resampled = [
        resample_positions(s, p, glove_times, max_gap)
        for s, p in zip(body_stamps, body_positions, strict=True)
    ]
    positions = np.stack([r[0] for r in resampled])
    valid = np.stack([r[1] for r in resampled])
    return features_from_resampled(
        glove_times,
        joint_angles.sum(axis=1),
        positions,
        valid,
        names=feature_names(objects),
    )


class FeatureStream:
    """Streaming `compute_features`: the same rows, emitted ``max_gap`` after each glove stamp.

    ``push_glove(stamp, joint_angles)`` and ``push_pose(body, stamp, position)`` (body 0 = hand,
    then the objects) buffer the inputs; ``pop_ready()`` returns the feature rows (as an
    `ActionFeatures` block, frame index counted from the first glove frame) whose stamp is at
    least ``max_gap`` older than the newest glove stamp: any pose sample that could change
    them has then arrived (poses come in stamp order). ``flush()`` returns the rest.
    Samples not newer than their stream's last one and non-finite values are dropped and
    counted in ``dropped`` (the stamp and layout gates in front of it: `actions.glove_input`).
    At most ``POSE_BUFFER`` samples per body are kept, so poses far ahead of the glove's clock
    cannot fill the memory.
    """

    def __init__(self, objects: Sequence[str], max_gap: float = DEFAULT_MAX_GAP_S) -> None:
        self.objects = tuple(objects)
        self.names = feature_names(self.objects)
        self.max_gap = max_gap
        self.dropped = 0
        self.reset()

    def reset(self) -> None:
        self._glove: deque[tuple[float, float]] = deque()  # (stamp, joint sum) not yet emitted
        self._last_glove: float = -np.inf
        self._previous: tuple[float, float, FloatArray, BoolArray] | None = None
        self._next_index = 0
        self.reset_poses()

    def reset_poses(self) -> None:
        """Forget the pose samples (their clock jumped): the next ones start afresh."""
        n_bodies = len(self.objects) + 1
        self._poses: list[deque[tuple[float, FloatArray]]] = [
            deque(maxlen=POSE_BUFFER) for _ in range(n_bodies)
        ]
        self._last_pose = [-np.inf] * n_bodies

    def push_glove(self, stamp: float, joint_angles: FloatArray) -> None:
        values = np.asarray(joint_angles, dtype=float).ravel()
        if not (stamp > self._last_glove and np.isfinite(stamp) and np.all(np.isfinite(values))):
            self.dropped += 1  # as the bag reader: out of order or non-finite
            return
        self._last_glove = stamp
        self._glove.append((stamp, float(values.sum())))

    def push_pose(self, body: int, stamp: float, position: FloatArray) -> None:
        values = np.asarray(position, dtype=float)
        finite = np.isfinite(stamp) and np.all(np.isfinite(values))
        if not (stamp > self._last_pose[body] and finite):
            self.dropped += 1
            return
        self._last_pose[body] = stamp
        self._poses[body].append((stamp, values))

    def pop_ready(self) -> ActionFeatures:
        return self._emit(self._last_glove - self.max_gap)

    def flush(self) -> ActionFeatures:
        return self._emit(np.inf)

    def _emit(self, up_to: float) -> ActionFeatures:
        ready: list[tuple[float, float]] = []
        while self._glove and self._glove[0][0] <= up_to:
            ready.append(self._glove.popleft())
        if not ready:
            return ActionFeatures(
                np.zeros(0),
                np.zeros((0, len(self.names))),
                np.zeros((0, len(self.names)), bool),
                self.names,
            )
        times = np.array([r[0] for r in ready])
        sums = np.array([r[1] for r in ready])
        positions = []
        valid = []
        for samples in self._poses:
            stamps = np.array([s for s, _ in samples]) if samples else np.zeros(0)
            values = np.stack([p for _, p in samples]) if samples else np.zeros((0, 3))
            p, v = resample_positions(stamps, values, times, self.max_gap)
            positions.append(p)
            valid.append(v)
        pos = np.stack(positions)
        ok = np.stack(valid)
        first = self._next_index
        if self._previous is not None:  # one leading frame for the backward differences
            t0, s0, p0, v0 = self._previous
            block = features_from_resampled(
                np.concatenate([[t0], times]),
                np.concatenate([[s0], sums]),
                np.concatenate([p0[:, None], pos], axis=1),
                np.concatenate([v0[:, None], ok], axis=1),
                first_index=first - 1,
                names=self.names,
            )
            block = ActionFeatures(
                block.times[1:], block.values[1:], block.evidence[1:], self.names
            )
        else:
            block = features_from_resampled(times, sums, pos, ok, first, self.names)
        self._previous = (float(times[-1]), float(sums[-1]), pos[:, -1].copy(), ok[:, -1].copy())
        self._next_index += len(times)
        # Keep only the pose samples still needed: the last one at or before the newest
        # emitted stamp and everything after it.
        for samples in self._poses:
            while len(samples) > 1 and samples[1][0] <= times[-1]:
                samples.popleft()
        return block


def concatenate(blocks: Sequence[ActionFeatures]) -> ActionFeatures:
    names = blocks[0].names if blocks else ()
    return ActionFeatures(
        np.concatenate([b.times for b in blocks]),
        np.concatenate([b.values for b in blocks]),
        np.concatenate([b.evidence for b in blocks]),
        names,
    )


MOTION_REFERENCE_QUANTILE = 0.1
# Per-sequence normalisation (`SequenceNorm`): the joint sum's spread between these quantiles
# and the hand speed at this quantile are the units of the sequence.
JOINT_RANGE_QUANTILES = (0.05, 0.95)
SPEED_QUANTILE = 0.9


@dataclass(frozen=True)
class SequenceNorm:
    """Units of one sequence, so that its glove calibration and the person's speed do not matter.

    ``joint_range``: the spread of the joint-angle sum between its 5 % and 95 % quantiles (open
    hand to grasp: a glove reading gain x angle + offset changes the sum by a gain and an
    offset; the offset cancels in every proximity, the gain here). f0 and f1 are divided by it.
    ``speed``: the hand's 90 % speed quantile; speeds are divided by it, dot products of two
    velocities by its square (a person moving 1.6x faster gives the same columns).
    """

    joint_range: float
    speed: float

    @classmethod
    def of(cls, features: ActionFeatures) -> SequenceNorm:
        values, evidence = features.values, features.evidence
        joint = values[evidence[:, 0], 0]
        low, high = JOINT_RANGE_QUANTILES
        spread = float(np.quantile(joint, high) - np.quantile(joint, low)) if joint.size else 0.0
        speeds = values[evidence[:, 2], 2] if values.shape[1] > 3 else np.zeros(0)
        speed = float(np.quantile(speeds, SPEED_QUANTILE)) if speeds.size else 0.0
        return cls(spread if spread > 1e-9 else 1.0, speed if speed > 1e-9 else 1.0)

    def apply(self, values: FloatArray, n_objects: int) -> FloatArray:
        """Distances stay in metres: neither the glove nor the person's speed changes them."""
        out = values.astype(float, copy=True)
        out[:, :2] /= self.joint_range
        speeds = slice(2, 3 + n_objects)
        out[:, speeds] /= self.speed
        out[:, 3 + n_objects : -1 - n_objects] /= self.speed**2
        return out


def n_objects_of(n_columns: int) -> int:
    """Objects n from the column count D = 4 + 3 n + n (n - 1) / 2 (`feature_names`)."""
    n = 0
    while 4 + 3 * n + n * (n - 1) // 2 < n_columns:
        n += 1
    if 4 + 3 * n + n * (n - 1) // 2 != n_columns:
        raise ValueError(f"{n_columns} feature columns fit no number of objects")
    return n


def distance_columns(n_columns: int) -> slice:
    """The hand-object distances: the n columns before the frame index."""
    n = n_objects_of(n_columns)
    return slice(n_columns - 1 - n, n_columns - 1)


@dataclass(frozen=True)
class FeatureScaling:
    """Scaling learned on training features and stored in the model.

    With ``per_sequence`` (the default of new models), every sequence is first expressed in
    its own units (`SequenceNorm`: joint-sum spread, hand speed), so that another glove
    calibration or a faster person changes nothing (docs/clm.md has the measurement).
    The motion columns (speeds and dot products: every column but f0, f1 and the frame index)
    are then compressed, x -> sign(x) log(1 + |x| / r) with r their 10 % quantile of |x| in
    training: whether something moves matters more for "same action?" than how fast, and the
    squared differences of raw speeds are dominated by the fastest moments. Then every column
    is divided by its standard deviation over the frames with evidence; the frame index is
    multiplied by ``index_weight`` after that (0 turns its proximity off; docs/clm.md), the
    hand-object distances by ``distance_weight`` (0: the paper's columns alone).
    """

    scale: FloatArray  # (D,)
    reference: FloatArray  # (D,) compression reference r (1 where not compressed)
    index_weight: float = 0.0
    per_sequence: bool = False
    joint_weight: float = 1.0  # f0 and f1 multiplied by this after the scaling
    # The training sequences' mean units: the live node's until its window is full once.
    prior: SequenceNorm = SequenceNorm(1.0, 1.0)
    distance_weight: float = 0.0

    @staticmethod
    def motion_columns(n_columns: int) -> slice:
        return slice(2, n_columns - 1)

    @classmethod
    def fit(
        cls,
        features: Sequence[ActionFeatures],
        index_weight: float = 0.0,
        per_sequence: bool = False,
        joint_weight: float | None = None,
        distance_weight: float = 0.0,
    ) -> FeatureScaling:
        values = np.concatenate([_normalised(f, per_sequence) for f in features])
        evidence = np.concatenate([f.evidence for f in features])
        n_columns = values.shape[1]
        reference = np.ones(n_columns)
        motion = range(n_columns)[cls.motion_columns(n_columns)]
        for column in motion:
            kept = np.abs(values[evidence[:, column], column])
            r = float(np.quantile(kept, MOTION_REFERENCE_QUANTILE)) if kept.size else 0.0
            reference[column] = r if r > 1e-9 else max(float(kept.mean()) if kept.size else 0, 1e-6)
        compressed = _compress(values, reference, cls.motion_columns(n_columns))
        scale = np.ones(n_columns)
        for column in range(n_columns):
            kept = compressed[evidence[:, column], column]
            spread = float(np.std(kept)) if kept.size > 1 else 0.0
            scale[column] = spread if spread > 1e-12 else 1.0
        if joint_weight is None:  # balanced: f0, f1 weigh as much as all velocity columns
            velocity = len(motion) - n_objects_of(n_columns)
            joint_weight = float(np.sqrt(velocity / 2))
        norms = [SequenceNorm.of(f) for f in features]
        prior = SequenceNorm(
            float(np.mean([n.joint_range for n in norms])), float(np.mean([n.speed for n in norms]))
        )
        return cls(
            scale, reference, index_weight, per_sequence, joint_weight, prior, distance_weight
        )

    def apply(self, features: ActionFeatures, norm: SequenceNorm | None = None) -> FloatArray:
        """Scaled features; ``norm``: the sequence's units (default: measured on ``features``)."""
        n_columns = features.values.shape[1]
        if n_columns != len(self.scale):
            raise ValueError(
                f"features have {n_columns} columns, the model {len(self.scale)}"
                " (another number of objects?)"
            )
        values = _normalised(features, self.per_sequence, norm)
        scaled = _compress(values, self.reference, self.motion_columns(n_columns))
        scaled /= self.scale
        scaled[:, :2] *= self.joint_weight
        scaled[:, distance_columns(n_columns)] *= self.distance_weight
        scaled[:, -1] *= self.index_weight
        return scaled


def _normalised(
    features: ActionFeatures, per_sequence: bool, norm: SequenceNorm | None = None
) -> FloatArray:
    if not per_sequence:
        return features.values
    norm = norm or SequenceNorm.of(features)
    return norm.apply(features.values, n_objects_of(features.values.shape[1]))


def _compress(values: FloatArray, reference: FloatArray, columns: slice) -> FloatArray:
    out = values.astype(float, copy=True)
    part = out[:, columns]
    out[:, columns] = np.sign(part) * np.log1p(np.abs(part) / reference[columns])
    return out
