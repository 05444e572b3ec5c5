"""The one phase / constraint pipeline that the live node and the offline analysis both run.

`InteractionTracker(scene, model).update(positions, quaternions, valid, stamp)` takes one frame
of the frame clock and returns a `FrameResult`: the filtered probability p(x_t = 1 | y_1..t)
and state of every finger-object and object-object pair, the hand-object states by finger vote,
the constraints established or updated this frame and the current assembly order. All pairs
are vectorised and every step is O(1) per frame (ring-buffer features, one forward step).

`analyze_tracks(tracks, scene, model)` computes the same over a whole recording with the batch
code paths (batch features, vectorised forward recursion, summed constraint statistics); it is
tested equal to feeding the frames one by one to the tracker, so a live run and an offline run
of the same bag give the same phases and constraints.

Pairs: every (finger, object) and every (object, object) with the first object earlier in the
scene's object list; each kind has its own CRF parameters in the model. A frame's state is 1
when its decided probability (filtered, or fixed-lag smoothed with model.smoothing_lag_s)
exceeds the threshold. With decimation d the CRF steps on every d-th frame (features still see
every frame) and the states are held in between. Object-object pairs are decided by the CRF
or, in 'rigid' mode (the default model), by `RigidAttachmentTracker` (docs/crf.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from interaction_segmenter.core.constraint_timeline import (
    ConstraintUpdate,
    PublicationSchedule,
    constraint_snapshots,
    publication_frames,
)
from interaction_segmenter.core.constraints import (
    ConstraintAccumulator,
    RigidAttachmentTracker,
    assembly_order,
)
from interaction_segmenter.core.crf import CrfParameters, OnlineFilter, filter_and_smooth
from interaction_segmenter.core.features import (
    FEATURES_PER_WINDOW,
    StreamingPairFeatures,
    batch_pair_features,
    pair_feature_blocks,
    pair_signals,
    window_samples,
)
from interaction_segmenter.core.types import (
    BoolArray,
    ConstraintEstimate,
    FloatArray,
    PairPhases,
    PoseTracks,
    Results,
    Scene,
)
from interaction_segmenter.core.voting import (
    hand_probability,
    hysteresis,
    hysteresis_step,
    states_to_intervals,
    vote,
)

PAIR_KINDS = ("finger_object", "object_object")
OBJECT_PHASE_MODES = ("crf", "rigid")


@dataclass(frozen=True)
class AttachmentSettings:
    """Parameters of `RigidAttachmentTracker` (object_phases = 'rigid')."""

    position_tolerance_m: float = 0.004
    angle_tolerance_rad: float = 0.05
    patience_s: float = 0.1  # how long the pose must stay off before a run breaks
    joint_motion_m: float = 0.03


FEATURE_TRANSFORMS = ("identity", "sqrt")


@dataclass(frozen=True)
class InteractionModel:
    """A trained phase model: feature definition and scaling, and one CRF per pair kind."""

    windows_s: tuple[float, ...]
    feature_scale: FloatArray  # (K,) features are divided by this before the transform
    crfs: dict[str, CrfParameters]  # PAIR_KINDS -> parameters
    feature_transform: str = "identity"  # after scaling; 'sqrt': sqrt(1 + x) - 1
    decimation: int = 1
    vote_rule: str = "majority"
    threshold: float = 0.5  # a phase starts when the decided probability exceeds this
    # ... and ends when it falls below this (hysteresis); None: the threshold itself.
    release_threshold: float | None = None
    smoothing_lag_s: float = 0.0  # > 0: decide frame t - lag from p(x_{t-lag} | y_1..t)
    # Object-object phases: 'crf' (the object_object CRF, decided like the finger pairs) or
    # 'rigid' (RigidAttachmentTracker: constant relative pose since s and moved together).
    object_phases: str = "crf"
    attachment: AttachmentSettings = field(default_factory=AttachmentSettings)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {self.decimation}")
        if self.smoothing_lag_s < 0:
            raise ValueError(f"smoothing_lag_s must be >= 0, got {self.smoothing_lag_s}")
        if self.smoothing_lag_s > 0 and self.decimation != 1:
            raise ValueError("fixed-lag smoothing needs decimation 1")
        if self.feature_transform not in FEATURE_TRANSFORMS:
            raise ValueError(f"unknown feature transform {self.feature_transform!r}")
        if self.object_phases not in OBJECT_PHASE_MODES:
            raise ValueError(f"unknown object_phases mode {self.object_phases!r}")
        if not 0.0 <= self.release <= self.threshold:
            raise ValueError(
                f"release_threshold must be in [0, threshold], got {self.release_threshold}"
            )

    @property
    def release(self) -> float:
        """The probability below which a phase ends."""
        return self.threshold if self.release_threshold is None else self.release_threshold

    def lag_frames(self, rate_hz: float) -> int:
        return round(self.smoothing_lag_s * rate_hz)

    @property
    def n_features(self) -> int:
        return FEATURES_PER_WINDOW * len(self.windows_s)

    def prepare(self, raw_features: FloatArray, columns: slice = slice(None)) -> FloatArray:
        """Raw window features (..., K) to the CRF's inputs (scaled, transformed); or those of
        some `columns` of the K features only."""
        scaled = np.asarray(raw_features / self.feature_scale[columns])
        if self.feature_transform == "sqrt":
            # Compresses the heavy tail of variances / speeds; smooth at 0 (unlike sqrt(x)),
            # so rounding-level differences in near-zero features stay rounding-level.
            # sqrt(1 + |x|) - 1, in place: whole recordings pass through here.
            np.abs(scaled, out=scaled)
            scaled += 1.0
            np.sqrt(scaled, out=scaled)
            scaled -= 1.0
        return scaled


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
        )

    @cached_property
    def _finger_groups(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(hand rows, their finger pair indices (R, c)) per distinct finger count c."""
        groups = []
        for count in np.unique(self.hand_finger_count):
            rows = np.flatnonzero(self.hand_finger_count == count)
            groups.append((rows, self.hand_fingers[rows, :count]))
        return groups

    def hand_states(self, states: BoolArray, rule: str) -> BoolArray:
        """Hand-object states (H, ...) from pair states (P, ...): vote over the hand's fingers."""
        out = np.zeros((len(self.hand_pairs), *states.shape[1:]), dtype=bool)
        for rows, fingers in self._finger_groups:
            out[rows] = vote(states[fingers], rule, axis=1)
        return out

    def hand_probabilities(self, probabilities: FloatArray) -> FloatArray:
        out = np.zeros((len(self.hand_pairs), *probabilities.shape[1:]))
        for rows, fingers in self._finger_groups:
            out[rows] = hand_probability(probabilities[fingers], axis=1)
        return out


@dataclass
class FrameResult:
    """What one frame changed. Pair order: `InteractionTracker.layout` (names / hand_pairs).

    Without smoothing the decisions are for this frame (`decided_stamp == stamp`); with a
    smoothing lag L they are for the frame L earlier, and None until L frames have passed.
    In 'rigid' object mode the object-object entries of `states` are the attachment states of
    the decided frame as known at that frame (a phase is reported when the parts first move
    together; its start, back-dated to the placement, is in
    `constraints_established[i].time_established`, and in the results). Constraints are
    reported at `stamp`, without the lag.
    """

    stamp: float
    probabilities: FloatArray  # (P,) filtered p(x_t = 1) of finger-object / object-object pairs
    decided_stamp: float | None  # the frame that the states below describe
    decided_probabilities: FloatArray  # (P,) filtered (no lag) or fixed-lag smoothed
    states: BoolArray  # (P,) at decided_stamp
    hand_probabilities: FloatArray  # (H,) mean of the fingers' probabilities (display only)
    hand_states: BoolArray  # (H,) by vote, at decided_stamp
    constraints_established: list[ConstraintEstimate]  # first sample this frame
    constraints_updated: list[tuple[str, str]]  # (parent, child) that got a sample this frame
    assembly_order: list[str]


class InteractionTracker:
    """Online phases and constraints of every pair of a scene, one frame at a time."""

    def __init__(self, scene: Scene, model: InteractionModel, rate_hz: float | None = None):
        self.scene = scene
        self.model = model
        self.rate_hz = float(rate_hz if rate_hz is not None else scene.rate_hz)
        self.layout = PairLayout.for_scene(scene)
        layout = self.layout
        n_pairs = len(layout.pair_a)
        self.features = StreamingPairFeatures(
            len(layout.bodies),
            layout.pair_a,
            layout.pair_b,
            window_samples(model.windows_s, self.rate_hz),
            self.rate_hz,
        )
        self._kind_pairs = [np.flatnonzero(layout.kind == k) for k in range(len(PAIR_KINDS))]
        self._weights = [model.crfs[name].state_weights for name in PAIR_KINDS]
        self.lag = model.lag_frames(self.rate_hz)
        # In 'rigid' mode the object CRF only supplies the displayed (filtered) probability,
        # so it needs no smoothing.
        self._kind_lags = [
            0 if (name == "object_object" and model.object_phases == "rigid") else self.lag
            for name in PAIR_KINDS
        ]
        self._filters = [
            OnlineFilter(len(pairs), model.crfs[name].transition, lag=kind_lag)
            for name, pairs, kind_lag in zip(
                PAIR_KINDS, self._kind_pairs, self._kind_lags, strict=True
            )
        ]
        self.probabilities = np.zeros(n_pairs)
        self.decided_probabilities = np.zeros(n_pairs)
        self.states = np.zeros(n_pairs, dtype=bool)
        self._decisions = np.zeros(n_pairs, dtype=bool)  # hysteresis state of the CRF pairs
        # Ring of the last lag + 1 frames' stamps and object relative poses, so constraints
        # take the samples of the frame that was decided.
        n_objects = len(layout.object_pairs)
        self._ring_stamp = np.zeros(self.lag + 1)
        self._ring_position = np.zeros((self.lag + 1, n_objects, 3))
        self._ring_quaternion = np.zeros((self.lag + 1, n_objects, 4))
        self._ring_valid = np.zeros((self.lag + 1, n_objects), dtype=bool)
        self._ring_attached = np.zeros((self.lag + 1, n_objects), dtype=bool)
        objects = layout.object_pairs
        self.constraints = ConstraintAccumulator(
            [layout.bodies[a] for a in layout.pair_a[objects]],
            [layout.bodies[b] for b in layout.pair_b[objects]],
        )
        self._object_names = [
            (layout.bodies[a], layout.bodies[b])
            for a, b in zip(layout.pair_a[objects], layout.pair_b[objects], strict=True)
        ]
        self.attachments: RigidAttachmentTracker | None = None
        if model.object_phases == "rigid":
            self.attachments = _attachment_tracker(
                self._object_names, model.attachment, self.rate_hz
            )
        self.frames = 0
        self._cached_order: list[str] | None = None

    def update(
        self,
        positions: FloatArray,
        quaternions: FloatArray,
        valid: BoolArray,
        stamp: float,
    ) -> FrameResult:
        """One frame: positions (B, 3), quaternions (B, 4), valid (B,) in scene.bodies order."""
        raw = self.features.update(
            np.asarray(positions, dtype=np.float64),
            np.asarray(quaternions, dtype=np.float64),
            np.asarray(valid, dtype=bool),
        )
        objects = self.layout.object_pairs
        slot = self.frames % (self.lag + 1)
        self._ring_stamp[slot] = stamp
        self._ring_position[slot] = self.features.last_relative_positions[objects]
        self._ring_quaternion[slot] = self.features.last_relative_quaternions[objects]
        self._ring_valid[slot] = self.features.last_pair_valid[objects]
        if self.frames % self.model.decimation == 0:
            prepared = self.model.prepare(raw)
            for pairs, weights, online in zip(
                self._kind_pairs, self._weights, self._filters, strict=True
            ):
                if pairs.size == 0:
                    continue
                score = prepared[pairs] @ weights
                unary = np.stack([np.zeros_like(score), score], axis=1)
                self.probabilities[pairs] = online.step(unary)
                if online.lag:
                    self.decided_probabilities[pairs] = online.smoothed()
                else:
                    self.decided_probabilities[pairs] = self.probabilities[pairs]
            if self.frames >= self.lag:  # decisions start with the first decided frame
                self._decisions = hysteresis_step(
                    self._decisions,
                    self.decided_probabilities,
                    self.model.threshold,
                    self.model.release,
                )
            self.states = self._decisions.copy()
        decided = self.frames >= self.lag
        self.frames += 1
        if not decided:
            self.states = np.zeros_like(self.states)
            established = updated = np.zeros(len(objects), dtype=bool)
            decided_stamp = None
        else:
            old = (slot - self.lag) % (self.lag + 1)
            decided_stamp = float(self._ring_stamp[old])
            if self.attachments is None:
                established, updated = self.constraints.add(
                    self.states[objects] & self._ring_valid[old],
                    self._ring_position[old],
                    self._ring_quaternion[old],
                    decided_stamp,
                )
        constraint_source = self.constraints
        if self.attachments is not None:
            # Object pairs: phases as known now (their starts are retroactive, see
            # RigidAttachmentTracker), independent of the CRF lag.
            pair_a = self.layout.pair_a[objects]
            pair_b = self.layout.pair_b[objects]
            established, updated = self.attachments.update(
                self.features.last_pair_valid[objects],
                self.features.last_relative_positions[objects],
                self.features.last_relative_quaternions[objects],
                np.asarray(positions, dtype=np.float64)[pair_a],
                np.asarray(positions, dtype=np.float64)[pair_b],
                float(stamp),
            )
            # The states describe the decided frame: hold the object states for the lag too.
            self._ring_attached[slot] = self.attachments.in_phase
            if decided_stamp is not None:
                self.states[objects] = self._ring_attached[(slot - self.lag) % (self.lag + 1)]
            constraint_source = self.attachments.accumulator
        return FrameResult(
            stamp=float(stamp),
            probabilities=self.probabilities.copy(),
            decided_stamp=decided_stamp,
            decided_probabilities=self.decided_probabilities.copy(),
            states=self.states.copy(),
            hand_probabilities=self.layout.hand_probabilities(self.decided_probabilities),
            hand_states=self.layout.hand_states(self.states, self.model.vote_rule),
            constraints_established=[
                constraint_source.estimate(int(k)) for k in np.flatnonzero(established)
            ],
            constraints_updated=[self._object_names[k] for k in np.flatnonzero(updated)],
            assembly_order=self._order_after(bool(established.any())),
        )

    def _order_after(self, changed: bool) -> list[str]:
        # The order only changes when a constraint is established: recompute only then.
        if changed or self._cached_order is None:
            self._cached_order = self.assembly_order()
        return list(self._cached_order)

    def assembly_order(self) -> list[str]:
        first = (
            self.constraints.time_established
            if self.attachments is None
            else self.attachments.first_phase
        )
        return assembly_order(self.scene.objects, self._object_names, first)

    def current_constraints(self) -> list[ConstraintEstimate]:
        if self.attachments is not None:
            return self.attachments.estimates()
        return self.constraints.estimates()

    def object_phase_intervals(self) -> list[list[tuple[float, float]]] | None:
        """Per object pair, its phases so far ('rigid' mode; None in 'crf' mode)."""
        if self.attachments is None:
            return None
        return [self.attachments.phase_intervals(k) for k in range(len(self._object_names))]


def _attachment_tracker(
    names: list[tuple[str, str]], settings: AttachmentSettings, rate_hz: float
) -> RigidAttachmentTracker:
    return RigidAttachmentTracker(
        [a for a, _ in names],
        [b for _, b in names],
        position_tolerance_m=settings.position_tolerance_m,
        angle_tolerance_rad=settings.angle_tolerance_rad,
        patience=max(1, round(settings.patience_s * rate_hz)),
        joint_motion_m=settings.joint_motion_m,
    )


@dataclass
class PhaseTrace:
    """Per-frame output of a whole recording (for plots, bags and tests)."""

    times: FloatArray  # (T,)
    pairs: list[tuple[str, str]]  # finger-object and object-object pairs
    probabilities: FloatArray  # (P, T) filtered
    decided_probabilities: FloatArray  # (P, T) filtered, or fixed-lag smoothed (0: undecided)
    states: BoolArray  # (P, T)
    hand_pairs: list[tuple[str, str]]
    hand_probabilities: FloatArray  # (H, T)
    hand_states: BoolArray  # (H, T)
    # What the live node would publish on `constraints`, in order (see PublicationSchedule).
    constraint_updates: list[ConstraintUpdate] = field(default_factory=list)
    # (P, T) both bodies of the pair seen (the messages' `observed`); empty when not set.
    observed: BoolArray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))


def scene_tracks(tracks: PoseTracks, scene: Scene) -> PoseTracks:
    """The tracks reordered to scene.bodies (missing bodies: never valid)."""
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


def model_scores(
    tracks: PoseTracks, scene: Scene, model: InteractionModel, rate_hz: float | None = None
) -> tuple[PairLayout, FloatArray]:
    """CRF unary scores w . phi (P, T') of every pair at every CRF step of a recording.

    Only the scores are needed, and the raw features of a long recording are large (105 pairs
    x 10 min x 120 Hz x 18 features is 1.1 GB): they are scored block by block as they are
    made. The transform is per feature, so the score is a sum over the windows' columns.
    """
    rate = float(rate_hz if rate_hz is not None else scene.rate_hz)
    tracks = scene_tracks(tracks, scene)
    layout = PairLayout.for_scene(scene)
    step = model.decimation
    scores = np.zeros((len(layout.pair_a), len(range(0, tracks.n_frames, step))))
    weights = np.stack([model.crfs[name].state_weights for name in PAIR_KINDS])[layout.kind]
    for block in pair_feature_blocks(
        tracks.positions,
        tracks.quaternions,
        tracks.valid,
        layout.pair_a,
        layout.pair_b,
        window_samples(model.windows_s, rate),
        rate,
    ):
        first = -(-block.frames.start // step)  # the first CRF step in the block
        offset = first * step - block.frames.start
        prepared = model.prepare(block.values[:, offset::step], block.columns)
        columns = slice(first, first + prepared.shape[1])
        scores[block.pairs, columns] += np.einsum(
            "ptk,pk->pt", prepared, weights[block.pairs, block.columns]
        )
    return layout, scores


def _crf_decisions(
    tracks: PoseTracks, scene: Scene, model: InteractionModel, rate_hz: float | None
) -> tuple[FloatArray, FloatArray]:
    """Filtered and decided (filtered or fixed-lag smoothed) p(x = 1), both (P, T)."""
    layout, scores = model_scores(tracks, scene, model, rate_hz)
    n_pairs, n_frames = len(layout.pair_a), tracks.n_frames
    lag = model.lag_frames(float(rate_hz if rate_hz is not None else scene.rate_hz))
    filtered = np.zeros((n_pairs, n_frames))
    decided = np.zeros((n_pairs, n_frames))
    for kind, name in enumerate(PAIR_KINDS):
        pairs = np.flatnonzero(layout.kind == kind)
        if pairs.size == 0 or n_frames == 0:
            continue
        params = model.crfs[name]
        kind_lag = 0 if (name == "object_object" and model.object_phases == "rigid") else lag
        kind_filtered, kind_decided = filter_and_smooth(scores[pairs], params.transition, kind_lag)
        # Hold each decision until the next CRF step, as the tracker does.
        filtered[pairs] = np.repeat(kind_filtered, model.decimation, axis=1)[:, :n_frames]
        decided[pairs] = np.repeat(kind_decided, model.decimation, axis=1)[:, :n_frames]
    return filtered, decided


@dataclass
class _ObjectPhases:
    """Object-object outcome of a recording: per-frame states (Q, T), phases, constraints."""

    states: BoolArray
    intervals: list[list[tuple[float, float]]] | None  # None: from the states
    constraints: list[ConstraintEstimate]
    first_times: FloatArray
    updates: list[ConstraintUpdate]


def _object_pair_signals(ordered: PoseTracks, layout: PairLayout) -> tuple[FloatArray, BoolArray]:
    """Relative signals (Q, T, 7) of the object-object pairs and their validity (Q, T)."""
    objects = layout.object_pairs
    _, rel_signal, pair_valid = pair_signals(
        ordered.positions,
        ordered.quaternions,
        ordered.valid,
        layout.pair_a[objects],
        layout.pair_b[objects],
    )
    return rel_signal, pair_valid


def _rigid_object_phases(
    ordered: PoseTracks,
    layout: PairLayout,
    scene: Scene,
    model: InteractionModel,
    rate: float,
    constraint_period_s: float,
) -> _ObjectPhases:
    """The tracker's sequential attachment detector fed frame by frame, with its
    constraint publications on the node's schedule."""
    objects = layout.object_pairs
    names = [layout.names[p] for p in objects]
    rel_signal, pair_valid = _object_pair_signals(ordered, layout)
    times = ordered.times
    attachments = _attachment_tracker(names, model.attachment, rate)
    pos_a = ordered.positions[layout.pair_a[objects]]
    pos_b = ordered.positions[layout.pair_b[objects]]
    schedule = PublicationSchedule(constraint_period_s)
    states = np.zeros((len(objects), len(times)), dtype=bool)
    updates: list[ConstraintUpdate] = []
    for t in range(len(times)):
        established, updated = attachments.update(
            pair_valid[:, t],
            rel_signal[:, t, :3],
            rel_signal[:, t, 3:],
            pos_a[:, t],
            pos_b[:, t],
            float(times[t]),
        )
        states[:, t] = attachments.in_phase
        if schedule.due(float(times[t]), bool(established.any()), bool(updated.any())):
            order = assembly_order(scene.objects, names, attachments.first_phase)
            updates.append(ConstraintUpdate(float(times[t]), attachments.estimates(), order))
    return _ObjectPhases(
        states=states,
        intervals=[attachments.phase_intervals(k) for k in range(len(objects))],
        constraints=attachments.estimates(),
        first_times=attachments.first_phase,
        updates=updates,
    )


def _crf_object_constraints(
    ordered: PoseTracks,
    layout: PairLayout,
    scene: Scene,
    states: BoolArray,
    lag: int,
    constraint_period_s: float,
) -> _ObjectPhases:
    """Constraints over the frames the object CRF decided in phase ('crf' mode)."""
    objects = layout.object_pairs
    names = [layout.names[p] for p in objects]
    rel_signal, pair_valid = _object_pair_signals(ordered, layout)
    times = ordered.times
    n_frames = len(times)
    rel_pos, rel_quat = rel_signal[..., :3], rel_signal[..., 3:]
    in_phase = states & pair_valid
    accumulator = ConstraintAccumulator([a for a, _ in names], [b for _, b in names])
    unit_quat = rel_quat / np.linalg.norm(rel_quat, axis=-1, keepdims=True)
    weight = in_phase.astype(np.float64)
    accumulator.count = in_phase.sum(axis=1).astype(np.int64)
    accumulator.sum_translation = np.einsum("qt,qtd->qd", weight, rel_pos)
    accumulator.sum_squared_norm = np.einsum("qt,qt->q", weight, np.sum(rel_pos**2, axis=-1))
    accumulator.sum_outer = np.einsum("qt,qti,qtj->qij", weight, unit_quat, unit_quat)
    first = np.argmax(in_phase, axis=1)
    accumulator.time_established = np.where(in_phase.any(axis=1), times[first], np.nan)
    # Live, frame s reaches the accumulator when it is decided, at frame s + lag.
    decided_frames = max(n_frames - lag, 0)
    frames = publication_frames(times[lag:], in_phase[:, :decided_frames], constraint_period_s)
    snapshots = constraint_snapshots(
        [a for a, _ in names], [b for _, b in names], times, in_phase, rel_pos, rel_quat, frames
    )
    updates = []
    for frame, estimates in zip(frames, snapshots, strict=True):
        order = assembly_order(
            scene.objects,
            [(c.parent, c.child) for c in estimates],
            np.array([c.time_established for c in estimates]),
        )
        updates.append(ConstraintUpdate(float(times[frame + lag]), estimates, order))
    return _ObjectPhases(
        states=states,
        intervals=None,
        constraints=accumulator.estimates(),
        first_times=accumulator.time_established,
        updates=updates,
    )


def analyze_tracks(
    tracks: PoseTracks,
    scene: Scene,
    model: InteractionModel,
    rate_hz: float | None = None,
    constraint_period_s: float = 1.0,
) -> tuple[Results, PhaseTrace]:
    """Phases, constraints and assembly order of a recording, plus the per-frame trace.

    `constraint_period_s` is the live node's `constraint_period`: the trace's
    constraint_updates are the publications the node would make with it.
    """
    rate = float(rate_hz if rate_hz is not None else scene.rate_hz)
    layout = PairLayout.for_scene(scene)
    ordered = scene_tracks(tracks, scene)
    times = tracks.times
    n_pairs, n_frames = len(layout.pair_a), tracks.n_frames
    lag = model.lag_frames(rate)
    objects = layout.object_pairs
    object_names = [layout.names[p] for p in objects]
    rigid: _ObjectPhases | None = None
    filtered, decided = _crf_decisions(tracks, scene, model, rate_hz)
    if model.object_phases == "rigid" and objects.size:
        rigid = _rigid_object_phases(ordered, layout, scene, model, rate, constraint_period_s)
    states = hysteresis(decided, model.threshold, model.release)
    states[:, max(n_frames - lag, 0) :] = False  # never decided (no lag successors)
    hand_states = layout.hand_states(states, model.vote_rule)
    hand_probabilities = layout.hand_probabilities(decided)
    if rigid is not None:
        outcome: _ObjectPhases | None = rigid
        states[objects] = rigid.states
    elif objects.size:
        outcome = _crf_object_constraints(
            ordered, layout, scene, states[objects], lag, constraint_period_s
        )
    else:
        outcome = None

    names = layout.names
    phases: list[PairPhases] = []
    object_row = {int(p): k for k, p in enumerate(objects)}
    for p in range(n_pairs):
        a, b = names[p]
        if outcome is not None and outcome.intervals is not None and p in object_row:
            intervals = outcome.intervals[object_row[p]]
        else:
            intervals = states_to_intervals(times, states[p])
        phases.append(PairPhases(a, b, intervals))
    for h, (hand, obj) in enumerate(layout.hand_pairs):
        phases.append(PairPhases(hand, obj, states_to_intervals(times, hand_states[h])))
    first_times = outcome.first_times if outcome is not None else np.zeros(0)
    results = Results(
        phases=phases,
        constraints=outcome.constraints if outcome is not None else [],
        assembly_order=assembly_order(scene.objects, object_names, first_times),
    )
    trace = PhaseTrace(
        times=times,
        pairs=names,
        probabilities=filtered,
        decided_probabilities=decided,
        states=states,
        hand_pairs=list(layout.hand_pairs),
        hand_probabilities=hand_probabilities,
        hand_states=hand_states,
        constraint_updates=outcome.updates if outcome is not None else [],
        observed=ordered.valid[layout.pair_a] & ordered.valid[layout.pair_b],
    )
    return results, trace


def results_of_tracker(
    tracker: InteractionTracker, times: FloatArray, states: BoolArray, hand_states: BoolArray
) -> Results:
    """Results from per-frame tracker states (P, T) / (H, T) collected by a caller."""
    names = tracker.layout.names
    phases = [
        PairPhases(a, b, states_to_intervals(times, states[p])) for p, (a, b) in enumerate(names)
    ]
    object_intervals = tracker.object_phase_intervals()
    if object_intervals is not None:
        for k, p in enumerate(tracker.layout.object_pairs):
            phases[int(p)] = PairPhases(*names[int(p)], object_intervals[k])
    phases += [
        PairPhases(hand, obj, states_to_intervals(times, hand_states[h]))
        for h, (hand, obj) in enumerate(tracker.layout.hand_pairs)
    ]
    return Results(phases, tracker.current_constraints(), tracker.assembly_order())


# --------------------------------------------------------------------------- training


def label_states(layout: PairLayout, labels: Results, times: FloatArray) -> BoolArray:
    """Per-frame truth (P, T) of every pair of the layout from a labels file's phases.

    Object pairs are matched regardless of order (labels list them in assembly order);
    pairs the labels do not mention are never in a phase.
    """
    from interaction_segmenter.core.voting import intervals_to_states

    by_pair: dict[frozenset[str], list[tuple[float, float]]] = {}
    for phase in labels.phases:
        by_pair.setdefault(frozenset((phase.a, phase.b)), []).extend(phase.intervals)
    states = np.zeros((len(layout.pair_a), len(times)), dtype=bool)
    for p, (a, b) in enumerate(layout.names):
        intervals = by_pair.get(frozenset((a, b)))
        if intervals:
            states[p] = intervals_to_states(times, intervals)
    return states


@dataclass(frozen=True)
class TrainingRecording:
    tracks: PoseTracks
    scene: Scene
    labels: Results


def _raw_features(recording: TrainingRecording, windows_s: tuple[float, ...]) -> FloatArray:
    rate = float(recording.scene.rate_hz)
    tracks = scene_tracks(recording.tracks, recording.scene)
    layout = PairLayout.for_scene(recording.scene)
    return batch_pair_features(
        tracks.positions,
        tracks.quaternions,
        tracks.valid,
        layout.pair_a,
        layout.pair_b,
        window_samples(windows_s, rate),
        rate,
    )


def train_model(
    recordings: list[TrainingRecording],
    windows_s: tuple[float, ...] = (0.25,),
    decimation: int = 1,
    l2: float = 1e-4,
    feature_transform: str = "sqrt",
    vote_rule: str = "majority",
    max_iterations: int = 200,
    progress: Any = None,
) -> InteractionModel:
    """Fit one CRF per pair kind on labelled recordings (features at each scene's own rate).

    Features are scaled by their standard deviation over every observed training frame, so
    the L2 penalty and the optimiser see comparable magnitudes; `progress(kind, iteration,
    objective)` is called once per L-BFGS iteration.
    """
    from interaction_segmenter.core.crf import TrainingSet, train

    if not recordings:
        raise ValueError("no training recordings")
    if feature_transform not in FEATURE_TRANSFORMS:
        raise ValueError(f"unknown feature transform {feature_transform!r}")
    per_kind: list[list[tuple[FloatArray, np.ndarray]]] = [[] for _ in PAIR_KINDS]
    raw_all: list[FloatArray] = []
    for recording in recordings:
        layout = PairLayout.for_scene(recording.scene)
        raw = _raw_features(recording, windows_s)[:, ::decimation]
        truth = label_states(layout, recording.labels, recording.tracks.times)[:, ::decimation]
        raw_all.append(raw.reshape(-1, raw.shape[-1]))
        for kind in range(len(PAIR_KINDS)):
            pairs = np.flatnonzero(layout.kind == kind)
            if pairs.size:
                per_kind[kind].append((raw[pairs], truth[pairs].astype(np.int64)))
    stacked = np.concatenate(raw_all)
    observed = stacked[np.any(stacked != 0.0, axis=1)]
    scale = observed.std(axis=0) if observed.size else np.ones(stacked.shape[1])
    scale = np.where(scale > 0, scale, 1.0)
    template = InteractionModel(
        windows_s=tuple(windows_s),
        feature_scale=scale,
        crfs={},
        feature_transform=feature_transform,
        decimation=decimation,
        vote_rule=vote_rule,
    )
    crfs: dict[str, CrfParameters] = {}
    reports: dict[str, Any] = {}
    for kind, name in enumerate(PAIR_KINDS):
        if not per_kind[kind]:
            crfs[name] = CrfParameters(np.zeros(stacked.shape[1]), np.zeros((2, 2)))
            continue
        data = TrainingSet.from_sequences([(template.prepare(f), y) for f, y in per_kind[kind]])

        def report(iteration: int, value: float, kind_name: str = name) -> None:
            if progress is not None:
                progress(kind_name, iteration, value)

        params, training = train(data, l2=l2, max_iterations=max_iterations, progress=report)
        crfs[name] = params
        reports[name] = {
            "frames": data.n_frames,
            "iterations": training.iterations,
            "objective": training.objective,
            "converged": training.converged,
        }
    return InteractionModel(
        windows_s=tuple(windows_s),
        feature_scale=scale,
        crfs=crfs,
        feature_transform=feature_transform,
        decimation=decimation,
        vote_rule=vote_rule,
        metadata={"training": reports},
    )
