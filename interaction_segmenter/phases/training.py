"""Training of the interaction-phase model from labelled recordings (maximum likelihood)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from interaction_segmenter.common.intervals import intervals_to_states
from interaction_segmenter.common.types import (
    BoolArray,
    FloatArray,
    PoseTracks,
    Results,
    Scene,
)
from interaction_segmenter.phases.crf import CrfParameters
from interaction_segmenter.phases.crf_training import TrainingSet, train
from interaction_segmenter.phases.features import batch_pair_features, window_samples
from interaction_segmenter.phases.hand_labels import (
    TrainingTargets,
    constrained_finger_labels,
    training_targets,
)
from interaction_segmenter.phases.layout import PairLayout, scene_tracks
from interaction_segmenter.phases.model import (
    PAIR_KINDS,
    FeatureTransform,
    InteractionModel,
)
from interaction_segmenter.phases.voting import VoteRule


def label_states(layout: PairLayout, labels: Results, times: FloatArray) -> BoolArray:
    """Per-frame truth (P, T) of every pair of the layout from a labels file's phases.

    Object pairs are matched regardless of order (labels list them in assembly order);
    pairs the labels do not mention are never in a phase.
    """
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
        *layout.feature_pairs,
        window_samples(windows_s, rate),
        rate,
        point=layout.point,
    )


@dataclass(frozen=True)
class LabelCounts:
    """How many training frames of each pair kind are labelled in a phase (after EM, latent
    ones included), and how many of those came from hand-level labels."""

    kind: str
    frames: int
    in_phase: int
    latent_in_phase: int


def train_model(
    recordings: list[TrainingRecording],
    windows_s: tuple[float, ...] = (0.25,),
    decimation: int = 1,
    l2: float = 1e-4,
    feature_transform: FeatureTransform = "sqrt",
    vote_rule: VoteRule = "majority",
    max_iterations: int = 200,
    progress: Any = None,
    em_iterations: int = 0,
) -> InteractionModel:
    """Fit one CRF per pair kind on labelled recordings (features at each scene's own rate).

    Features are scaled by their standard deviation over every observed training frame, so
    the L2 penalty and the optimiser see comparable magnitudes; `progress(kind, iteration,
    objective)` is called once per L-BFGS iteration. Hand-object pairs labelled only at the
    hand level get every finger of the hand in a phase wherever the hand is; with
    `em_iterations` > 0 they are then refined by at most that many rounds of hard EM
    (`phases.hand_labels`, docs/crf.md for why this is not the default). The model's metadata
    records the rounds and the label counts.
    """
    if not recordings:
        raise ValueError("no training recordings")
    raws: list[FloatArray] = []
    targets: list[TrainingTargets] = []
    layouts: list[PairLayout] = []
    raw_all: list[FloatArray] = []
    for recording in recordings:
        layout = PairLayout.for_scene(recording.scene)
        raw = _raw_features(recording, windows_s)[:, ::decimation]
        times = recording.tracks.times[::decimation]
        target = training_targets(layout, recording.labels, times, recording.scene.hands)
        layouts.append(layout)
        raws.append(raw)
        targets.append(target)
        raw_all.append(raw.reshape(-1, raw.shape[-1]))
    if not any(target.states.any() for target in targets):
        raise ValueError("no frame of any pair is labelled in a phase: nothing to learn")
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
    prepared = [template.prepare(raw) for raw in raws]
    del raws, raw_all, stacked, observed
    crfs: dict[str, CrfParameters] = {}
    reports: dict[str, Any] = {}
    for kind, name in enumerate(PAIR_KINDS):
        kind_pairs = [np.flatnonzero(layout.kind == kind) for layout in layouts]
        if not any(pairs.size for pairs in kind_pairs):
            crfs[name] = CrfParameters(np.zeros(template.n_features), np.zeros((2, 2)))
            continue

        def report(iteration: int, value: float, kind_name: str = name) -> None:
            if progress is not None:
                progress(kind_name, iteration, value)

        params: CrfParameters | None = None
        rounds = 0
        while True:
            data = TrainingSet.from_sequences(
                [
                    (features[pairs], target.states[pairs].astype(np.int64))
                    for features, target, pairs in zip(prepared, targets, kind_pairs, strict=True)
                    if pairs.size
                ]
            )
            params, training = train(
                data, l2=l2, max_iterations=max_iterations, progress=report, initial=params
            )
            has_latent = kind == 0 and any(target.latent for target in targets)
            if not has_latent or rounds >= em_iterations:
                break
            rounds += 1
            changed = sum(
                _refit_latent(features, target, params, vote_rule)
                for features, target in zip(prepared, targets, strict=True)
            )
            if progress is not None:
                progress(f"{name} EM", rounds, float(changed))
            if changed == 0:
                break
        crfs[name] = params
        reports[name] = {
            "frames": data.n_frames,
            "iterations": training.iterations,
            "objective": training.objective,
            "converged": training.converged,
            "em_rounds": rounds,
        }
    counts = label_counts(layouts, targets)
    return InteractionModel(
        windows_s=tuple(windows_s),
        feature_scale=scale,
        crfs=crfs,
        feature_transform=feature_transform,
        decimation=decimation,
        vote_rule=vote_rule,
        metadata={
            "training": reports,
            "labelled_frames": {
                c.kind: {
                    "frames": c.frames,
                    "in_phase": c.in_phase,
                    "latent_in_phase": c.latent_in_phase,
                }
                for c in counts
            },
        },
    )


def _refit_latent(
    features: FloatArray, target: TrainingTargets, params: CrfParameters, rule: VoteRule
) -> int:
    """E step of hard EM: the latent finger labels of one recording from the current CRF;
    returns how many frame labels changed."""
    changed = 0
    for group in target.latent:
        scores = features[group.fingers] @ params.state_weights  # (G, c, T)
        labels = constrained_finger_labels(scores, params.transition, group.inside, rule)
        changed += int(np.count_nonzero(labels != target.states[group.fingers]))
        target.states[group.fingers] = labels
    return changed


def label_counts(layouts: list[PairLayout], targets: list[TrainingTargets]) -> list[LabelCounts]:
    """Frames and in-phase frames per pair kind over the training recordings."""
    counts = []
    for kind, name in enumerate(PAIR_KINDS):
        frames = in_phase = latent = 0
        for layout, target in zip(layouts, targets, strict=True):
            pairs = np.flatnonzero(layout.kind == kind)
            frames += int(target.states[pairs].size)
            in_phase += int(np.count_nonzero(target.states[pairs]))
            latent_pairs = np.intersect1d(target.latent_pairs, pairs)
            latent += int(np.count_nonzero(target.states[latent_pairs]))
        counts.append(LabelCounts(name, frames, in_phase, latent))
    return counts
