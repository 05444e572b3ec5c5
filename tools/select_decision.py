"""Choose the decision thresholds of a trained model on its training seeds.

The CRF weights do not depend on the decision rule, so the start threshold and the release
threshold (hysteresis) are chosen afterwards by scoring hand-object transitions of the
training recordings on a grid. The grid is printed for the training seeds and, with --test,
for held-out seeds of another style as well (shown, never used to choose).

    .venv/bin/python tools/select_decision.py [--model config/default_model.json] [--test]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.common.intervals import states_to_intervals
from interaction_segmenter.common.types import PairPhases, Results
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.reporting import ratio
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.phases.voting import hysteresis
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly

TRAINING = ((11, "default"), (12, "default"), (13, "default"), (14, "default"), (15, "default"))
TRAINING += ((16, "default"),)
HELD_OUT = ((31, "hesitant"), (32, "hesitant"))
GRID = [(on, off) for on in (0.4, 0.5, 0.6) for off in (0.1, 0.2, 0.3, 0.4) if off <= on]


def hand_score(recordings, model, on: float, off: float) -> TransitionScore:
    total = TransitionScore()
    for sim, tracks, results, trace in recordings:
        layout = PairLayout.for_scene(sim.scene)
        fingers = layout.kind == 0
        lag = model.lag_frames(sim.scene.rate_hz)
        states = trace.states.copy()
        decided = hysteresis(trace.decided_probabilities[fingers], on, off)
        decided[:, max(tracks.n_frames - lag, 0) :] = False
        states[fingers] = decided
        hand_states = layout.hand_states(states, model.vote_rule)
        hands = set(layout.hand_pairs)
        phases = [p for p in results.phases if (p.a, p.b) not in hands]
        phases += [
            PairPhases(h, o, states_to_intervals(tracks.times, hand_states[i]))
            for i, (h, o) in enumerate(layout.hand_pairs)
        ]
        span = (float(tracks.times[0]), float(tracks.times[-1]) - model.smoothing_lag_s)
        scored, _ = evaluate_results(
            Results(phases, results.constraints, results.assembly_order),
            sim.labels,
            sim.scene,
            span,
        )
        for pair in scored:
            if pair.kind == "hand":
                total = total + pair.score
    return total


def analysed(seeds, model):
    out = []
    for seed, style in seeds:
        sim = simulate_assembly(seed, STYLES[style])
        tracks = tracks_from_samples(sim.scene.bodies, sim.samples, FrameClock(sim.scene.rate_hz))
        out.append((sim, tracks, *analyze_tracks(tracks, sim.scene, model)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=default_model_path())
    parser.add_argument("--test", action="store_true", help="also show the held-out seeds")
    args = parser.parse_args()
    model = dataclasses.replace(load_model(args.model), release_threshold=None)
    groups = {"training seeds 11-16": analysed(TRAINING, model)}
    if args.test:
        groups["held-out hesitant seeds 31-32"] = analysed(HELD_OUT, model)
    for name, recordings in groups.items():
        print(f"\nhand-object transitions, {name} (lag {model.smoothing_lag_s:g} s)")
        print("  start  release  precision  recall  timing std    TP  FP  FN")
        for on, off in GRID:
            s = hand_score(recordings, model, on, off)
            print(
                f"  {on:5.2f}  {off:7.2f}  {ratio(s.precision, 9)}  {ratio(s.recall, 6)}  "
                f"{s.timing_std_ms:7.1f} ms  {s.true_positives:4d} {s.false_positives:3d} "
                f"{s.false_negatives:3d}"
            )


if __name__ == "__main__":
    main()
