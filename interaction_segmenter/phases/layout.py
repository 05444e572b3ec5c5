"""Which bodies of a scene form which pairs (finger-object, object-object, hand-object).

Position-only bodies (scene ``markers: point``, a finger tracked as one marker) have no
orientation: the features take their quaternion as the identity (so their own orientation
terms are zero), the pair's relative orientation terms are zero (`ORIENTATION_FREE` columns:
no evidence, as for a missing body), and a finger-object pair whose finger is a point is
turned round for the features (`feature_pairs`): its relative position is the finger's in the
object's frame instead of the object's in the finger's. Object-object pairs keep their order
(their relative pose also serves the constraints); with a point body first, the relative
position is in world axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from interaction_segmenter.common.types import (
    BoolArray,
    FloatArray,
    PoseTracks,
    Scene,
)
from interaction_segmenter.phases.voting import VoteRule, hand_probability, vote


@dataclass(frozen=True)
class PairLayout:
    """Which bodies form which pairs, for one scene (indices into scene.bodies)."""

    bodies: tuple[str, ...]
    pair_a: np.ndarray  # (P,) body index
    pair_b: np.ndarray  # (P,)
    kind: np.ndarray  # (P,) index into PAIR_KINDS
    hand_pairs: tuple[tuple[str, str], ...]  # (hand, object)
    hand_fingers: np.ndarray  # (H, F_max) pair indices of that hand's fingers, -1 padded
    hand_finger_count: np.ndarray  # (H,)
    object_pairs: np.ndarray  # (Q,) pair indices of the object-object pairs
    point: np.ndarray  # (B,) position-only bodies (scene markers: point)

    @property
    def names(self) -> list[tuple[str, str]]:
        pairs = zip(self.pair_a, self.pair_b, strict=True)
        return [(self.bodies[a], self.bodies[b]) for a, b in pairs]

    @classmethod
    def for_scene(cls, scene: Scene) -> PairLayout:
        bodies = scene.bodies
        index = {name: i for i, name in enumerate(bodies)}
        pair_a: list[int] = []
        pair_b: list[int] = []
        kind: list[int] = []
        for finger in scene.fingers:
            for obj in scene.objects:
                pair_a.append(index[finger])
                pair_b.append(index[obj])
                kind.append(0)
        for i, first in enumerate(scene.objects):
            for second in scene.objects[i + 1 :]:
                pair_a.append(index[first])
                pair_b.append(index[second])
                kind.append(1)
        pair_of = {(a, b): p for p, (a, b) in enumerate(zip(pair_a, pair_b, strict=True))}
        hand_pairs = []
        rows = []
        for hand, fingers in scene.hands.items():
            for obj in scene.objects:
                hand_pairs.append((hand, obj))
                rows.append([pair_of[index[f], index[obj]] for f in fingers])
        width = max((len(r) for r in rows), default=0)
        hand_fingers = np.full((len(rows), width), -1, dtype=np.int64)
        for h, row in enumerate(rows):
            hand_fingers[h, : len(row)] = row
        return cls(
            bodies=bodies,
            pair_a=np.asarray(pair_a, dtype=np.int64),
            pair_b=np.asarray(pair_b, dtype=np.int64),
            kind=np.asarray(kind, dtype=np.int64),
            hand_pairs=tuple(hand_pairs),
            hand_fingers=hand_fingers,
            hand_finger_count=np.asarray([len(r) for r in rows], dtype=np.int64),
            object_pairs=np.flatnonzero(np.asarray(kind) == 1),
            point=np.asarray([name in scene.point_bodies for name in bodies], dtype=bool),
        )

    @cached_property
    def feature_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """(a, b) body indices per pair as the features take them: a point finger with a
        rigid object turned round (see the module docstring), every other pair as it is."""
        turn = (self.kind == 0) & self.point[self.pair_a] & ~self.point[self.pair_b]
        return np.where(turn, self.pair_b, self.pair_a), np.where(turn, self.pair_a, self.pair_b)

    @cached_property
    def _finger_groups(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(hand rows, their finger pair indices (R, c)) per distinct finger count c."""
        groups = []
        for count in np.unique(self.hand_finger_count):
            rows = np.flatnonzero(self.hand_finger_count == count)
            groups.append((rows, self.hand_fingers[rows, :count]))
        return groups

    def hand_states(self, states: BoolArray, rule: VoteRule) -> BoolArray:
        """Hand-object states (H, ...) from pair states (P, ...): vote over the hand's fingers."""
        out = np.zeros((len(self.hand_pairs), *states.shape[1:]), dtype=bool)
        for rows, fingers in self._finger_groups:
            out[rows] = vote(states[fingers], rule, axis=1)
        return out

    def hand_observed(self, pair_observed: BoolArray) -> BoolArray:
        """(P, ...) -> (H, ...): a hand-object pair is observed when one of its finger pairs
        is (one numpy call per finger count, not one per hand: this runs twice a frame)."""
        out = np.zeros((len(self.hand_pairs), *pair_observed.shape[1:]), dtype=bool)
        for rows, fingers in self._finger_groups:
            out[rows] = pair_observed[fingers].any(axis=1)
        return out

    def hand_probabilities(self, probabilities: FloatArray) -> FloatArray:
        out = np.zeros((len(self.hand_pairs), *probabilities.shape[1:]))
        for rows, fingers in self._finger_groups:
            out[rows] = hand_probability(probabilities[fingers], axis=1)
        return out


def scene_tracks(tracks: PoseTracks, scene: Scene) -> PoseTracks:
    """The tracks reordered to scene.bodies (missing bodies: never valid); the tracks
    themselves when they are in that order already (not a copy)."""
    if tuple(tracks.bodies) == tuple(scene.bodies):
        return tracks
    n_frames = tracks.n_frames
    index = {name: i for i, name in enumerate(tracks.bodies)}
    bodies = scene.bodies
    positions = np.zeros((len(bodies), n_frames, 3))
    quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (len(bodies), n_frames, 1))
    valid = np.zeros((len(bodies), n_frames), dtype=bool)
    for row, name in enumerate(bodies):
        if name in index:
            positions[row] = tracks.positions[index[name]]
            quaternions[row] = tracks.quaternions[index[name]]
            valid[row] = tracks.valid[index[name]]
    return PoseTracks(bodies, tracks.times, positions, quaternions, valid)
