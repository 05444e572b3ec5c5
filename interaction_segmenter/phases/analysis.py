"""Offline analysis of a whole recording with the batch code paths.

`analyze_tracks(tracks, scene, model)` computes what `phases.tracker.InteractionTracker` computes
frame by frame (batch features, vectorised forward recursion, summed constraint statistics),
tested equal to it, so a live run and an offline run of the same bag give the same phases and
constraints. The 'marginal' and 'viterbi' decoders decide offline with the whole recording
(exact inference) unless asked for the tracker's decision at the lag (`exact=False`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from interaction_segmenter.common.forked import Beside, can_fork, shared_zeros
from interaction_segmenter.common.intervals import states_to_intervals
from interaction_segmenter.common.types import (
    BoolArray,
    ConstraintEstimate,
    FloatArray,
    PairPhases,
    PoseTracks,
    Results,
    Scene,
)
from interaction_segmenter.phases.attachment import AttachmentSettingsFrames
from interaction_segmenter.phases.attachment_batch import attachment_history, publication_updates
from interaction_segmenter.phases.constraint_timeline import (
    ConstraintUpdate,
    PublicationSchedule,
    constraint_snapshots,
    publication_frames,
)
from interaction_segmenter.phases.constraints import ConstraintAccumulator, assembly_order
from interaction_segmenter.phases.crf import (
    MORE_PROBABLE,
    filter_and_smooth,
    fixed_lag_viterbi,
    posterior_rows,
    viterbi_rows,
)
from interaction_segmenter.phases.features import SIGNAL_DIMS, pair_feature_rows, window_samples
from interaction_segmenter.phases.layout import PairLayout, scene_tracks
from interaction_segmenter.phases.model import PAIR_KINDS, InteractionModel
from interaction_segmenter.phases.stillness import GateFrames, gate_still_phases
from interaction_segmenter.phases.tracker import (
    attachment_patience,
    finger_hands,
)
from interaction_segmenter.phases.voting import hysteresis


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


def model_scores(
    tracks: PoseTracks,
    scene: Scene,
    model: InteractionModel,
    rate_hz: float | None = None,
    relative_out: FloatArray | None = None,
    relative_row: np.ndarray | None = None,
    pairs: np.ndarray | None = None,
) -> tuple[PairLayout, FloatArray]:
    """CRF unary scores w . phi (P, T') of every pair (or of `pairs`, indices into the
    scene's layout, in that order) at every CRF step of a recording.

    Only the scores are needed, and the raw features of a long recording are large (105 pairs
    x 10 min x 120 Hz x 18 features is 1.1 GB): they are scored block by block as they are
    made. The transform is per feature, so the score is a sum over the windows' columns.
    `relative_out` / `relative_row` (one row per scored pair): keep relative signals (see
    `pair_feature_rows`).
    """
    rate = float(rate_hz if rate_hz is not None else scene.rate_hz)
    tracks = scene_tracks(tracks, scene)
    layout = PairLayout.for_scene(scene)
    chosen = np.arange(len(layout.pair_a)) if pairs is None else np.asarray(pairs, np.int64)
    step = model.decimation
    scores = np.zeros((chosen.size, len(range(0, tracks.n_frames, step))))
    weights = [model.crfs[name].state_weights for name in PAIR_KINDS]
    for rows in pair_feature_rows(
        tracks.positions,
        tracks.quaternions,
        tracks.valid,
        layout.feature_pairs[0][chosen],
        layout.feature_pairs[1][chosen],
        window_samples(model.windows_s, rate),
        rate,
        relative_out,
        relative_row,
        point=layout.point,
    ):
        first = -(-rows.frames.start // step)  # the first CRF step in the block
        offset = first * step - rows.frames.start
        values = rows.values[:, :, offset::step]
        valid = rows.valid[:, offset::step]
        columns = slice(first, first + values.shape[2])
        kinds = layout.kind[chosen[rows.pairs]]
        for kind in np.unique(kinds):
            mine = kinds == kind
            block = values if mine.all() else values[:, mine]
            rows_of_block = np.arange(rows.pairs.start, rows.pairs.stop)[mine]
            score = model.feature_score(block, rows.columns, weights[int(kind)][rows.columns])
            # A frame without both bodies carries no evidence: exactly 0 (as the tracker's).
            scores[rows_of_block, columns] += np.where(valid[mine], score, 0.0)
    return layout, scores


def _pair_decisions(
    tracks: PoseTracks,
    scene: Scene,
    model: InteractionModel,
    rate: float,
    pairs: np.ndarray,
    filtered: FloatArray,
    decided: FloatArray,
    step: Callable[[str], None],
    relative_out: FloatArray | None = None,
    relative_row: np.ndarray | None = None,
    decoded: BoolArray | None = None,
    exact: bool = True,
) -> None:
    """Filtered and decided (filtered or fixed-lag smoothed) p(x = 1) of `pairs`, into their
    rows of `filtered` and `decided` (P, T); with `relative_out`, their relative signals too
    (see `pair_feature_rows`). One feature pass over all of them (the bodies' statistics are
    made once per pass), then each kind's CRF. With `decoded` (the 'marginal' and 'viterbi'
    decoders) their states too: with the whole recording (`exact`) or with the kind's lag,
    as live."""
    n_frames = tracks.n_frames
    if pairs.size == 0 or n_frames == 0:
        return
    step("features and CRF scores")
    layout, scores = model_scores(
        tracks, scene, model, rate, relative_out, relative_row, pairs=pairs
    )
    step("CRF filtering and smoothing")
    kinds = layout.kind[pairs]
    for kind in np.unique(kinds):
        mine = kinds == kind
        name = PAIR_KINDS[int(kind)]
        lag = model.kind_lag_frames(name, rate)
        kind_filtered, kind_decided = filter_and_smooth(
            scores[mine], model.crfs[name].transition, lag
        )
        rows = pairs[mine]
        outputs: list[tuple[np.ndarray, np.ndarray]] = [
            (filtered, kind_filtered),
            (decided, kind_decided),
        ]
        if decoded is not None:
            kind_states = _decoded_states(
                model, scores[mine], model.crfs[name].transition, kind_decided, lag, exact
            )
            outputs.append((decoded, kind_states))
        for out, values in outputs:
            if model.decimation == 1:
                out[rows] = values
            else:  # hold each decision until the next CRF step, as the tracker does
                out[rows] = np.repeat(values, model.decimation, axis=1)[:, :n_frames]


def _decoded_states(
    model: InteractionModel,
    score: FloatArray,
    transition: FloatArray,
    decided: FloatArray,
    lag: int,
    exact: bool,
) -> BoolArray:
    """The states (n, T) the 'marginal' or 'viterbi' decoder gives pairs of one kind: with the
    whole recording (`exact`) or with `lag`, as the tracker (from their decided marginals)."""
    if model.decoder == "viterbi":
        return (
            viterbi_rows(score, transition) if exact else fixed_lag_viterbi(score, transition, lag)
        )
    if exact:
        return np.asarray(posterior_rows(score, transition) > MORE_PROBABLE)
    return np.asarray(decided > MORE_PROBABLE)


@dataclass
class _ObjectPhases:
    """Object-object outcome of a recording: per-frame states (Q, T), phases, constraints."""

    states: BoolArray
    intervals: list[list[tuple[float, float]]] | None  # None: from the states
    constraints: list[ConstraintEstimate]
    first_times: FloatArray
    updates: list[ConstraintUpdate]


def _rigid_object_phases(
    ordered: PoseTracks,
    layout: PairLayout,
    scene: Scene,
    model: InteractionModel,
    rate: float,
    constraint_period_s: float,
    rel_signal: FloatArray,
    pair_valid: BoolArray,
) -> _ObjectPhases:
    """The tracker's sequential attachment detector over the recording
    (`phases.attachment_batch`), with its constraint publications on the node's schedule.
    rel_signal (Q, T, 7) and pair_valid (Q, T): the object pairs' relative poses (as
    `pair_signals`)."""
    objects = layout.object_pairs
    names = [layout.names[p] for p in objects]
    times = ordered.times
    settings = model.attachment
    history = attachment_history(
        pair_valid,
        rel_signal,
        ordered.positions,
        layout.pair_a[objects],
        layout.pair_b[objects],
        times,
        AttachmentSettingsFrames(
            settings.position_tolerance_m,
            settings.angle_tolerance_rad,
            attachment_patience(settings, rate),
            settings.joint_motion_m,
        ),
    )
    schedule = PublicationSchedule(constraint_period_s)
    established: list[bool] = np.asarray(history.established.any(axis=0)).tolist()
    updated: list[bool] = np.asarray(history.updated.any(axis=0)).tolist()
    due = [
        t
        for t, stamp in enumerate(times.tolist())
        if schedule.due(stamp, established[t], updated[t])
    ]
    last = len(times) - 1
    published = publication_updates(history, names, scene.objects, times, [*due, last])
    updates = [
        ConstraintUpdate(float(times[t]), estimates, order)
        for t, estimates, order in published[: len(due)]
    ]
    return _ObjectPhases(
        states=history.in_phase,
        intervals=history.intervals,
        constraints=published[-1][1],
        first_times=history.first_phase,
        updates=updates,
    )


def _crf_object_constraints(
    ordered: PoseTracks,
    layout: PairLayout,
    scene: Scene,
    states: BoolArray,
    lag: int,
    constraint_period_s: float,
    rel_signal: FloatArray,
    pair_valid: BoolArray,
) -> _ObjectPhases:
    """Constraints over the frames the object CRF decided in phase ('crf' mode)."""
    objects = layout.object_pairs
    names = [layout.names[p] for p in objects]
    times = ordered.times
    n_frames = len(times)
    rel_pos, rel_quat = rel_signal[..., :3], rel_signal[..., 3:]
    in_phase = states & pair_valid
    accumulator = ConstraintAccumulator([a for a, _ in names], [b for _, b in names])
    accumulator.add_recording(in_phase, times, rel_pos, rel_quat)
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


def _decided_states(decided: FloatArray, model: InteractionModel, lag: int) -> BoolArray:
    """Hysteresis states (P, T) of decided probabilities; the last `lag` frames, never
    decided (no lag successors), are out of phase."""
    states = hysteresis(decided, model.threshold, model.release)
    states[:, max(decided.shape[1] - lag, 0) :] = False
    return states


def _finger_states(
    layout: PairLayout,
    scene: Scene,
    model: InteractionModel,
    ordered: PoseTracks,
    decided: FloatArray,
    fingers: np.ndarray,
    rate: float,
    decoded: BoolArray | None,
) -> BoolArray:
    """States (F, T) of the finger pairs (rows `fingers` of decided (P, T)): hysteresis (or
    the decoder's states, rows of `decoded`, for 'marginal' and 'viterbi'), then the
    stillness gate (when the model has one) as the tracker applies them."""
    lag = model.lag_frames(rate)
    if decoded is not None:
        states = np.array(decoded[fingers], dtype=bool)
    else:
        states = _decided_states(decided[fingers], model, lag)
    if model.stillness is None:
        return states
    object_rows = np.asarray([layout.bodies.index(o) for o in scene.objects], dtype=np.int64)
    object_row = {int(row): k for k, row in enumerate(object_rows)}
    return gate_still_phases(
        states,
        np.asarray([object_row[int(b)] for b in layout.pair_b[fingers]]),
        finger_hands(layout, fingers),
        ordered.positions[object_rows],
        ordered.valid[object_rows],
        GateFrames.at_rate(model.stillness, rate, lag),
    )


def analyze_tracks(
    tracks: PoseTracks,
    scene: Scene,
    model: InteractionModel,
    rate_hz: float | None = None,
    constraint_period_s: float = 1.0,
    progress: Callable[[str], None] | None = None,
    processes: int = 1,
    exact: bool = True,
) -> tuple[Results, PhaseTrace]:
    """Phases, constraints and assembly order of a recording, plus the per-frame trace.

    `constraint_period_s` is the live node's `constraint_period`: the trace's
    constraint_updates are the publications the node would make with it. `progress(label)`
    is called as each stage begins (the analyze benchmark prints the time of each).
    `processes` >= 2: the finger pairs are worked on in a forked process beside the object
    pairs here (the same results; `common.forked`). With the 'marginal' and 'viterbi'
    decoders the CRF pairs are decided with the whole recording (`exact`: the posterior
    marginals, the MAP sequence), or as the live tracker decides them with the model's lag
    (`exact=False`). The trace's decided probabilities stay the fixed-lag ones.
    """
    step = progress or (lambda label: None)
    rate = float(rate_hz if rate_hz is not None else scene.rate_hz)
    layout = PairLayout.for_scene(scene)
    ordered = scene_tracks(tracks, scene)
    times = tracks.times
    n_pairs, n_frames = len(layout.pair_a), tracks.n_frames
    lag = model.lag_frames(rate)
    objects = layout.object_pairs
    object_names = [layout.names[p] for p in objects]
    rigid: _ObjectPhases | None = None
    fingers = np.flatnonzero(layout.kind == 0)
    # Two passes over the pairs: most finger pairs; then the object pairs with the other finger
    # pairs, so that the two have about as many pairs once the rigid attachments (which need
    # the object pairs' signals, and cost about as much as two pairs) follow the second. With
    # two processes a forked child runs the first pass beside the second. The passes are the
    # same either way, so the numbers are the same by construction (each pair's are also
    # independent of the pairs it shares a pass or a feature block with); the stillness gate
    # then runs here over all finger pairs (it couples the hands).
    split = processes > 1 and objects.size > 0 and fingers.size > 0 and can_fork()
    kept = max(0, (fingers.size - objects.size) // 2 - 2) if objects.size else 0
    lent, own = fingers[: fingers.size - kept], fingers[fingers.size - kept :]
    new_array = shared_zeros if split else np.zeros
    filtered = new_array((n_pairs, n_frames))
    decided = new_array((n_pairs, n_frames))
    states = np.zeros((n_pairs, n_frames), bool)
    decoded = new_array((n_pairs, n_frames), bool) if model.decoder != "threshold" else None
    # The object pairs' relative poses, kept from the feature pass for their constraints.
    object_signals = np.empty((objects.size, n_frames, SIGNAL_DIMS))
    object_valid = ordered.valid[layout.pair_a[objects]] & ordered.valid[layout.pair_b[objects]]

    def finger_pass() -> None:
        quiet = split  # a child must not draw the parent's progress bar
        _pair_decisions(
            tracks,
            scene,
            model,
            rate,
            lent,
            filtered,
            decided,
            (lambda _: None) if quiet else step,
            decoded=decoded,
            exact=exact,
        )

    with Beside(finger_pass, fork=split) as finger_task:
        if not split:
            finger_task.result()
        # The object pairs and the finger pairs kept here in one pass; the object pairs'
        # relative signals kept (row -1: not kept).
        here = np.concatenate([objects, own])
        rows = np.concatenate([np.arange(objects.size), np.full(own.size, -1)])
        _pair_decisions(
            tracks,
            scene,
            model,
            rate,
            here,
            filtered,
            decided,
            step,
            object_signals,
            rows,
            decoded,
            exact,
        )
        if model.object_phases == "rigid" and objects.size:
            step("rigid attachments")
            rigid = _rigid_object_phases(
                ordered,
                layout,
                scene,
                model,
                rate,
                constraint_period_s,
                object_signals,
                object_valid,
            )
        if split:
            step("waiting for the finger pairs' process")
        finger_task.result()
    if fingers.size:
        step("finger states: hysteresis, stillness gate")
        states[fingers] = _finger_states(
            layout, scene, model, ordered, decided, fingers, rate, decoded
        )
    step("votes, constraints")
    hand_states = layout.hand_states(states, model.vote_rule)
    hand_probabilities = layout.hand_probabilities(decided)
    if rigid is not None:
        outcome: _ObjectPhases | None = rigid
        states[objects] = rigid.states
    elif objects.size:
        if decoded is not None:
            states[objects] = decoded[objects]
        else:
            states[objects] = _decided_states(decided[objects], model, lag)
        outcome = _crf_object_constraints(
            ordered,
            layout,
            scene,
            states[objects],
            lag,
            constraint_period_s,
            object_signals,
            object_valid,
        )
    else:
        outcome = None

    step("results and trace")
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
