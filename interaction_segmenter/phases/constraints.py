"""Geometric constraints between objects and the assembly order (Baisero et al., section V).

The constraint of an object pair (parent, child) is the average pose of the child in the
parent's frame over the frames of their detected interaction phases: translation mean and
the rotation mean of `scipy.spatial.transform.Rotation.mean` (the chordal L2 mean: the unit
quaternion q maximising sum_i (q . q_i)^2, the top eigenvector of sum_i q_i q_i^T).

`ConstraintAccumulator` keeps, per pair, the running sums that define exactly those means
(sum of translations, of |t|^2, of q q^T), so the live tracker updates every pair in O(1)
per frame and the offline run, which feeds the same frames, gets the same numbers.

Spreads: translation RMS deviation from the mean; rotation spread 2 acos(sqrt(lambda_max / n))
with lambda_max the top eigenvalue of sum q q^T — mean cos^2(theta_i / 2) = lambda_max / n,
so to second order this is the RMS angle from the mean, and it needs only the running sum.

Assembly order: objects sorted by their earliest detected interaction with any other object
(ties, e.g. the two parts of the first attachment, in scene order).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import BoolArray, ConstraintEstimate, FloatArray


def estimate_constraint(
    parent: str,
    child: str,
    relative_positions: FloatArray,
    relative_quaternions: FloatArray,
    time_established: float = 0.0,
) -> ConstraintEstimate:
    """Constraint from (N, 3) / (N, 4) samples of the child's pose in the parent's frame."""
    if relative_positions.shape[0] == 0:
        raise ValueError(f"no samples for the constraint {parent} -> {child}")
    rotations = Rotation.from_quat(relative_quaternions)
    mean_rotation = rotations.mean()
    translation = relative_positions.mean(axis=0)
    deviation = relative_positions - translation
    translation_spread = float(np.sqrt(np.mean(np.sum(deviation * deviation, axis=1))))
    quats = rotations.as_quat()
    cos_half = np.abs(quats @ mean_rotation.as_quat())
    rotation_spread = 2.0 * float(np.arccos(min(1.0, np.sqrt(np.mean(cos_half**2)))))
    return ConstraintEstimate(
        parent=parent,
        child=child,
        translation=np.asarray(translation, dtype=np.float64),
        rotation=np.asarray(mean_rotation.as_quat(), dtype=np.float64),
        translation_spread=translation_spread,
        rotation_spread=rotation_spread,
        sample_count=int(relative_positions.shape[0]),
        time_established=float(time_established),
    )


class ConstraintAccumulator:
    """Running constraint estimates of many object pairs, updated one frame at a time."""

    def __init__(self, parents: Sequence[str], children: Sequence[str]):
        if len(parents) != len(children):
            raise ValueError("parents and children must have the same length")
        self.parents = tuple(parents)
        self.children = tuple(children)
        n_pairs = len(self.parents)
        self.count = np.zeros(n_pairs, dtype=np.int64)
        self.sum_translation = np.zeros((n_pairs, 3))
        self.sum_squared_norm = np.zeros(n_pairs)
        self.sum_outer = np.zeros((n_pairs, 4, 4))
        self.time_established = np.full(n_pairs, np.nan)

    def add(
        self,
        in_phase: BoolArray,
        relative_positions: FloatArray,
        relative_quaternions: FloatArray,
        stamp: float,
    ) -> tuple[BoolArray, BoolArray]:
        """Add the frame's samples of the pairs in phase (both bodies seen).

        Returns (established, updated): pairs whose first sample this is, and pairs that got one.
        """
        updated = np.asarray(in_phase, dtype=bool)
        established = updated & (self.count == 0)
        if not updated.any():
            return established, updated
        index = np.flatnonzero(updated)
        positions = relative_positions[index]
        quats = relative_quaternions[index]
        quats = quats / np.linalg.norm(quats, axis=1, keepdims=True)
        self.count[index] += 1
        self.sum_translation[index] += positions
        self.sum_squared_norm[index] += np.sum(positions * positions, axis=1)
        self.sum_outer[index] += quats[:, :, None] * quats[:, None, :]
        self.time_established[established] = stamp
        return established, updated

    def add_rows(
        self, rows: np.ndarray, relative_positions: FloatArray, unit_quaternions: FloatArray
    ) -> None:
        """Add one frame's samples (N, 3) / (N, 4) of the pairs `rows` (N distinct indices),
        for the per-frame loop of `phases.attachment.RigidAttachmentTracker`. Quaternions must
        be unit and already on one side (q ~ -q). Establishment times are the caller's."""
        self.count[rows] += 1
        self.sum_translation[rows] += relative_positions
        self.sum_squared_norm[rows] += np.einsum("ij,ij->i", relative_positions, relative_positions)
        self.sum_outer[rows] += unit_quaternions[:, :, None] * unit_quaternions[:, None, :]

    def add_recording(
        self,
        in_phase: BoolArray,
        times: FloatArray,
        relative_positions: FloatArray,
        relative_quaternions: FloatArray,
    ) -> None:
        """Add every frame of a recording at once: in_phase (Q, T), times (T,), relative
        positions (Q, T, 3) and quaternions (Q, T, 4). Equal to calling `add` frame by frame."""
        unit = relative_quaternions / np.linalg.norm(relative_quaternions, axis=-1, keepdims=True)
        weight = in_phase.astype(np.float64)
        fresh = (self.count == 0) & in_phase.any(axis=1)
        self.count += in_phase.sum(axis=1).astype(np.int64)
        self.sum_translation += np.einsum("qt,qtd->qd", weight, relative_positions)
        self.sum_squared_norm += np.einsum(
            "qt,qt->q", weight, np.sum(relative_positions**2, axis=-1)
        )
        self.sum_outer += np.einsum("qt,qti,qtj->qij", weight, unit, unit)
        first = np.argmax(in_phase, axis=1)
        self.time_established[fresh] = times[first[fresh]]

    def reset(self, pairs: BoolArray) -> None:
        """Forget every sample of the pairs in `pairs` (Q,): they start again unestablished."""
        self.count[pairs] = 0
        self.sum_translation[pairs] = 0.0
        self.sum_squared_norm[pairs] = 0.0
        self.sum_outer[pairs] = 0.0
        self.time_established[pairs] = np.nan

    def estimate(self, pair: int) -> ConstraintEstimate:
        """The current estimate of one pair (it must have at least one sample)."""
        n = int(self.count[pair])
        if n == 0:
            raise ValueError(f"no samples yet for {self.parents[pair]} -> {self.children[pair]}")
        translation = self.sum_translation[pair] / n
        mean_square = self.sum_squared_norm[pair] / n - float(translation @ translation)
        eigenvalues, eigenvectors = np.linalg.eigh(self.sum_outer[pair])
        quat = eigenvectors[:, -1]
        quat = quat if quat[3] >= 0 else -quat
        cos_half_sq = min(1.0, max(0.0, float(eigenvalues[-1]) / n))
        return ConstraintEstimate(
            parent=self.parents[pair],
            child=self.children[pair],
            translation=np.asarray(translation, dtype=np.float64),
            rotation=np.asarray(quat, dtype=np.float64),
            translation_spread=float(np.sqrt(max(mean_square, 0.0))),
            rotation_spread=2.0 * float(np.arccos(np.sqrt(cos_half_sq))),
            sample_count=n,
            time_established=float(self.time_established[pair]),
        )

    def estimates(self) -> list[ConstraintEstimate]:
        """Every established constraint, in order of establishment (then pair order)."""
        established = np.flatnonzero(self.count > 0)
        order = established[np.argsort(self.time_established[established], kind="stable")]
        return [self.estimate(int(pair)) for pair in order]


def assembly_order(
    objects: Sequence[str], pair_objects: Sequence[tuple[str, str]], first_times: FloatArray
) -> list[str]:
    """Objects by their earliest interaction with any other object (NaN: none yet; left out).

    pair_objects[k] names the two objects of pair k, first_times[k] its first phase time.
    """
    earliest = dict.fromkeys(objects, np.inf)
    for (a, b), time in zip(pair_objects, first_times, strict=True):
        if np.isfinite(time):
            earliest[a] = min(earliest[a], float(time))
            earliest[b] = min(earliest[b], float(time))
    rank = {name: index for index, name in enumerate(objects)}
    involved = [name for name in objects if np.isfinite(earliest[name])]
    return sorted(involved, key=lambda name: (earliest[name], rank[name]))
