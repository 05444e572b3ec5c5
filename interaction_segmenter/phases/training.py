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
    feature_transform: FeatureTransform = "sqrt",
    vote_rule: VoteRule = "majority",
    max_iterations: int = 200,
    progress: Any = None,
) -> InteractionModel:
    """Fit one CRF per pair kind on labelled recordings (features at each scene's own rate).

    Features are scaled by their standard deviation over every observed training frame, so
    the L2 penalty and the optimiser see comparable magnitudes; `progress(kind, iteration,
    objective)` is called once per L-BFGS iteration.
    """
    if not recordings:
        raise ValueError("no training recordings")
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
