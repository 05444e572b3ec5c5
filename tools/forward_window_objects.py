"""Object-object phases by a CRF on the paper's forward-reaching window, against the rigid
attachment tracker (docs/crf.md, object-object phases).

Baisero et al. give object pairs a window from t to the end of the demonstration: two parts
attached at t stay attached, so their relative pose is constant over [t, end] exactly from the
attachment on. The shipped object CRF was trained on 0.1 s windows, so an object CRF is trained
here on forward-window features (`features.forward_window_features`, scaled and transformed as
the shipped model does) of the shipped model's training seeds, then decided by its MAP
sequence on held-out seeds of every style; the rigid tracker (the shipped default) runs on the
same recordings beside it.

    .venv/bin/python tools/forward_window_objects.py [--seeds 91 92] [--styles ...]

Prints per style: object-object precision / recall (block rule and <= 1 s), phases found per
true attachment, constraints found and their worst error, for both methods.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.common.intervals import states_to_intervals
from interaction_segmenter.common.types import PairPhases, PoseTracks, Results, Scene
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.constraints import ConstraintAccumulator
from interaction_segmenter.phases.crf import CrfParameters, viterbi_rows
from interaction_segmenter.phases.crf_training import TrainingSet, train
from interaction_segmenter.phases.features import forward_window_features
from interaction_segmenter.phases.layout import PairLayout, scene_tracks
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.phases.training import label_states
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly
from interaction_segmenter.sim.real_patterns import simulate_real_patterns

# The shipped model's training seeds (docs/models.md).
TRAINING = [(s, "default") for s in range(11, 17)] + [(61, "realistic"), (62, "realistic")]
L2 = 1e-4
Recording = tuple[PoseTracks, Scene, Results]


def simulated(seed: int, style: str) -> Recording:
    sim = simulate_real_patterns(seed) if style == "real_patterns" else None
    sim = sim or simulate_assembly(seed, STYLES[style])
    clock = FrameClock(sim.scene.rate_hz)
    return tracks_from_samples(sim.scene.bodies, sim.samples, clock), sim.scene, sim.labels


def object_features(recording: Recording) -> tuple[PairLayout, np.ndarray, PoseTracks]:
    """Forward-window features (Q, T, 18) of the object pairs."""
    tracks, scene, _ = recording
    layout = PairLayout.for_scene(scene)
    ordered = scene_tracks(tracks, scene)
    objects = layout.object_pairs
    features = forward_window_features(
        ordered.positions,
        ordered.quaternions,
        ordered.valid,
        layout.pair_a[objects],
        layout.pair_b[objects],
        scene.rate_hz,
    )
    return layout, features, ordered


def prepared(features: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The shipped model's transform: divided by the scale, then sqrt(1 + |x|) - 1."""
    return np.sqrt(np.abs(features / scale) + 1.0) - 1.0


def train_forward_crf(recordings: list[Recording]) -> tuple[CrfParameters, np.ndarray]:
    sequences, raw = [], []
    for recording in recordings:
        layout, features, _ = object_features(recording)
        truth = label_states(layout, recording[2], recording[0].times)[layout.object_pairs]
        sequences.append((features, truth.astype(np.int64)))
        raw.append(features.reshape(-1, features.shape[-1]))
    scale = np.concatenate(raw).std(axis=0)
    scale[scale == 0] = 1.0
    data = TrainingSet.from_sequences([(prepared(f, scale), y) for f, y in sequences])
    params, _ = train(data, l2=L2)
    return params, scale


def forward_crf_results(recording: Recording, params: CrfParameters, scale) -> Results:
    """Object phases by the MAP sequence of the forward-window CRF, constraints over them."""
    tracks = recording[0]
    layout, features, ordered = object_features(recording)
    objects = layout.object_pairs
    states = viterbi_rows(prepared(features, scale) @ params.state_weights, params.transition)
    a, b = layout.pair_a[objects], layout.pair_b[objects]
    seen = ordered.valid[a] & ordered.valid[b]
    rot_a = Rotation.from_quat(ordered.quaternions[a].reshape(-1, 4) + ~seen.reshape(-1, 1) * 1.0)
    rot_b = Rotation.from_quat(ordered.quaternions[b].reshape(-1, 4) + ~seen.reshape(-1, 1) * 1.0)
    offset = (ordered.positions[b] - ordered.positions[a]).reshape(-1, 3)
    rel_pos = rot_a.inv().apply(offset).reshape(*seen.shape, 3)
    rel_quat = (rot_a.inv() * rot_b).as_quat().reshape(*seen.shape, 4)
    names = [layout.names[p] for p in objects]
    accumulator = ConstraintAccumulator([n[0] for n in names], [n[1] for n in names])
    accumulator.add_recording(states & seen, tracks.times, rel_pos, rel_quat)
    phases = [
        PairPhases(*names[k], states_to_intervals(tracks.times, states[k]))
        for k in range(len(objects))
    ]
    return Results(phases, accumulator.estimates(), [])


def score(results_and_recordings) -> str:
    totals = {"block": TransitionScore(), "<=1s": TransitionScore()}
    found = true = most = 0
    constraints_found = constraints_true = 0
    worst_mm = worst_deg = 0.0
    for results, (tracks, scene, labels) in results_and_recordings:
        span = (float(tracks.times[0]), float(tracks.times[-1]) - 1.0)
        for rule, offset in (("block", None), ("<=1s", 1.0)):
            pairs, constraints = evaluate_results(results, labels, scene, span, max_offset_s=offset)
            totals[rule] = sum((p.score for p in pairs if p.kind == "object"), totals[rule])
        detected = {frozenset((p.a, p.b)): p.intervals for p in results.phases}
        for phase in labels.phases:
            if phase.a not in scene.objects:
                continue
            mine = detected.get(frozenset((phase.a, phase.b)), [])
            for start, end in phase.intervals:
                true += 1
                most = max(most, sum(s < end and e > start for s, e in mine))
        found += sum(len(p.intervals) for p in results.phases if p.a in scene.objects)
        constraints_true += len(constraints)
        for c in constraints:
            if c.found:
                constraints_found += 1
                worst_mm = max(worst_mm, c.translation_error * 1000)
                worst_deg = max(worst_deg, math.degrees(c.rotation_error))
    b, m = totals["block"], totals["<=1s"]
    return (
        f"{b.precision:.3f} / {b.recall:.3f} | {m.precision:.3f} / {m.recall:.3f} | "
        f"{found} / {true} ({most}) | {constraints_found} / {constraints_true}, "
        f"{worst_mm:.2f} mm / {worst_deg:.2f} deg |"
    )


def main(cached: dict[tuple[int, str], Recording] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[91, 92])
    styles = [*sorted(STYLES), "real_patterns"]
    parser.add_argument("--styles", nargs="+", default=styles, choices=styles)
    args = parser.parse_args()
    cached = cached or {}

    def recording(seed: int, style: str) -> Recording:
        return cached.get((seed, style)) or simulated(seed, style)

    params, scale = train_forward_crf([recording(s, style) for s, style in TRAINING])
    print(f"forward-window object CRF: weights {np.round(params.state_weights, 2).tolist()}")
    rigid = load_model(default_model_path())
    rigid = dataclasses.replace(rigid, object_phases="rigid")
    print(
        "| style | method | object-object P / R (block) | P / R (<= 1 s) | phases found / true "
        "(most per true) | constraints found / true, worst error |"
    )
    print("|---|---|---|---|---|---|")
    for style in args.styles:
        held_out = [recording(seed, style) for seed in args.seeds]
        forward = [(forward_crf_results(r, params, scale), r) for r in held_out]
        tracked = [(analyze_tracks(r[0], r[1], rigid)[0], r) for r in held_out]
        print(f"| {style} | forward-window CRF (Viterbi) | {score(forward)}")
        print(f"| {style} | rigid attachment tracker | {score(tracked)}", flush=True)


if __name__ == "__main__":
    main()
