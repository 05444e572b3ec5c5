"""The one phase / constraint pipeline that the live node and the offline analysis both run.

`InteractionTracker(scene, model).update(positions, quaternions, valid, stamp)` takes one frame
of the frame clock and returns a `FrameResult`: the filtered probability p(x_t = 1 | y_1..t)
and state of every finger-object and object-object pair, the hand-object states by finger vote,
the constraints established or updated this frame and the current assembly order. All pairs
are vectorised and every step is O(1) per frame (ring-buffer features, one forward step).

The offline counterpart is `phases.analysis.analyze_tracks`, tested equal to this tracker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.intervals import states_to_intervals
from interaction_segmenter.common.types import (
    BoolArray,
    ConstraintEstimate,
    FloatArray,
    PairPhases,
    Results,
    Scene,
)
from interaction_segmenter.phases import attachment, crf, stillness, voting
from interaction_segmenter.phases.attachment import RigidAttachmentTracker
from interaction_segmenter.phases.constraints import ConstraintAccumulator, assembly_order
from interaction_segmenter.phases.crf import MORE_PROBABLE, FixedLagViterbi, OnlineFilter
from interaction_segmenter.phases.features import window_samples
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.model import PAIR_KINDS, AttachmentSettings, InteractionModel
from interaction_segmenter.phases.stillness import GateFrames, StillnessGate
from interaction_segmenter.phases.streaming_features import StreamingPairFeatures
from interaction_segmenter.phases.voting import hysteresis_step


@dataclass
class FrameResult:
    """What one frame changed. Pair order: `InteractionTracker.layout` (names / hand_pairs).

    Without smoothing the decisions are for this frame (`decided_stamp == stamp`); with a
    smoothing lag L they are for the frame L earlier, and None until L frames have passed.
    The 'viterbi' decoder decides frame t - L as the MAP sequence of frames 0..t has it
    (`crf.FixedLagViterbi`); 'marginal' by its more probable state (`decided_probabilities`
    > 0.5); 'threshold' by hysteresis on `decided_probabilities`.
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
    # The online truth at `stamp` (no lag): hysteresis on `probabilities` (the 'marginal'
    # decoder: p > 0.5; 'viterbi': the MAP decision at lag 0, the best state of this frame);
    # object pairs in 'rigid' mode their attachment state as known now. Hands: the vote of
    # those.
    filtered_states: BoolArray  # (P,)
    filtered_hand_states: BoolArray  # (H,)
    # (P,) for object pairs in 'rigid' mode: the back-dated start of a phase under way at the
    # decided frame (NaN elsewhere), the dated time of its start.
    dated_starts: FloatArray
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
        # The compiled steps, before a node subscribes (the features': below).
        crf.warm_up()
        voting.warm_up()
        if model.object_phases == "rigid":
            attachment.warm_up()
        if model.stillness is not None:
            stillness.warm_up()
        n_pairs = len(layout.pair_a)
        self.features = StreamingPairFeatures(
            len(layout.bodies),
            *layout.feature_pairs,
            window_samples(model.windows_s, self.rate_hz),
            self.rate_hz,
            point=layout.point,
        )
        self._kind_pairs = [np.flatnonzero(layout.kind == k) for k in range(len(PAIR_KINDS))]
        self._weights = [model.crfs[name].state_weights for name in PAIR_KINDS]
        self.lag = model.lag_frames(self.rate_hz)
        self._kind_lags = [model.kind_lag_frames(name, self.rate_hz) for name in PAIR_KINDS]
        self._filters = [
            OnlineFilter(len(pairs), model.crfs[name].transition, lag=kind_lag)
            for name, pairs, kind_lag in zip(
                PAIR_KINDS, self._kind_pairs, self._kind_lags, strict=True
            )
        ]
        # The 'viterbi' decoder: per kind, the MAP decision with the kind's lag (the lag-0
        # decision, `now`, for the filtered states).
        self._map_decoders: list[FixedLagViterbi] | None = None
        if model.decoder == "viterbi":
            self._map_decoders = [
                FixedLagViterbi(len(pairs), model.crfs[name].transition, lag=kind_lag)
                for name, pairs, kind_lag in zip(
                    PAIR_KINDS, self._kind_pairs, self._kind_lags, strict=True
                )
            ]
        self._map_now = np.zeros(n_pairs, dtype=bool)
        self.probabilities = np.zeros(n_pairs)
        self.decided_probabilities = np.zeros(n_pairs)
        self.states = np.zeros(n_pairs, dtype=bool)
        self._decisions = np.zeros(n_pairs, dtype=bool)  # hysteresis state of the CRF pairs
        self._filtered_decisions = np.zeros(n_pairs, dtype=bool)  # the same, without the lag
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
            self.attachments = attachment_tracker(
                self._object_names, model.attachment, self.rate_hz
            )
        self.frames = 0
        self._cached_order: list[str] | None = None
        # Still hands (phases.stillness): finger-object phases gated on object motion.
        self._finger_pairs = self._kind_pairs[0]
        self._object_rows = np.asarray(
            [layout.bodies.index(o) for o in scene.objects], dtype=np.int64
        )
        self.stillness: StillnessGate | None = None
        if model.stillness is not None:
            object_row = {int(row): k for k, row in enumerate(self._object_rows)}
            self.stillness = StillnessGate(
                np.asarray([object_row[int(b)] for b in layout.pair_b[self._finger_pairs]]),
                finger_hands(layout, self._finger_pairs),
                len(self._object_rows),
                GateFrames.at_rate(model.stillness, self.rate_hz, self.lag),
            )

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
        if self.attachments is None:  # the constraints of the decided frame need its poses
            self._ring_position[slot] = self.features.last_relative_positions[objects]
            self._ring_quaternion[slot] = self.features.last_relative_quaternions[objects]
            self._ring_valid[slot] = self.features.last_pair_valid[objects]
        if self.frames % self.model.decimation == 0:
            for kind, (pairs, weights, online) in enumerate(
                zip(self._kind_pairs, self._weights, self._filters, strict=True)
            ):
                if pairs.size == 0:
                    continue
                score = self.model.frame_score(raw[pairs], weights)
                self.probabilities[pairs] = online.step(score)
                self.decided_probabilities[pairs] = online.smoothed()
                if self._map_decoders is not None:
                    decoder = self._map_decoders[kind]
                    self._decisions[pairs] = decoder.step(score)
                    self._map_now[pairs] = decoder.now
            if self._map_decoders is not None:
                self._filtered_decisions = self._map_now.copy()
            elif self.model.decoder == "marginal":
                self._filtered_decisions = self.probabilities > MORE_PROBABLE
                if self.frames >= self.lag:
                    self._decisions = self.decided_probabilities > MORE_PROBABLE
            else:
                self._threshold_decisions()
            self.states = self._decisions.copy()
        decided = self.frames >= self.lag
        if self.stillness is not None:
            fingers = self._finger_pairs
            self.states[fingers] = self.stillness.update(
                self._decisions[fingers] if decided else None,
                np.asarray(positions, dtype=np.float64)[self._object_rows],
                np.asarray(valid, dtype=bool)[self._object_rows],
            )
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
        filtered_states = self._filtered_decisions.copy()
        dated_starts = np.full(len(self.states), np.nan)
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
            filtered_states[objects] = self.attachments.in_phase
            dated_starts[objects] = np.where(
                self.states[objects], self.attachments.run_start, np.nan
            )
            constraint_source = self.attachments.accumulator
        return FrameResult(
            stamp=float(stamp),
            probabilities=self.probabilities.copy(),
            decided_stamp=decided_stamp,
            decided_probabilities=self.decided_probabilities.copy(),
            states=self.states.copy(),
            hand_probabilities=self.layout.hand_probabilities(self.decided_probabilities),
            hand_states=self.layout.hand_states(self.states, self.model.vote_rule),
            filtered_states=filtered_states,
            filtered_hand_states=self.layout.hand_states(filtered_states, self.model.vote_rule),
            dated_starts=dated_starts,
            constraints_established=[
                constraint_source.estimate(int(k)) for k in np.flatnonzero(established)
            ],
            constraints_updated=[self._object_names[k] for k in np.flatnonzero(updated)],
            assembly_order=self._order_after(bool(established.any())),
        )

    def _threshold_decisions(self) -> None:
        """The 'threshold' decoder: hysteresis on the filtered and on the decided marginals."""
        self._filtered_decisions = hysteresis_step(
            self._filtered_decisions,
            self.probabilities,
            self.model.threshold,
            self.model.release,
        )
        if self.frames >= self.lag:  # decisions start with the first decided frame
            self._decisions = hysteresis_step(
                self._decisions,
                self.decided_probabilities,
                self.model.threshold,
                self.model.release,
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


def finger_hands(layout: PairLayout, pairs: np.ndarray) -> np.ndarray:
    """The hand (row of layout.hand_pairs' hands, in scene order) of each finger pair."""
    hand_of = {}
    for h, (hand, _obj) in enumerate(layout.hand_pairs):
        for p in layout.hand_fingers[h, : layout.hand_finger_count[h]]:
            hand_of[int(p)] = hand
    names = sorted(set(hand_of.values()))
    return np.asarray([names.index(hand_of[int(p)]) for p in pairs], dtype=np.int64)


def attachment_tracker(
    names: list[tuple[str, str]], settings: AttachmentSettings, rate_hz: float
) -> RigidAttachmentTracker:
    return RigidAttachmentTracker(
        [a for a, _ in names],
        [b for _, b in names],
        position_tolerance_m=settings.position_tolerance_m,
        angle_tolerance_rad=settings.angle_tolerance_rad,
        patience=attachment_patience(settings, rate_hz),
        joint_motion_m=settings.joint_motion_m,
    )


def attachment_patience(settings: AttachmentSettings, rate_hz: float) -> int:
    """The attachment patience in frames at this rate."""
    return max(1, round(settings.patience_s * rate_hz))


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
