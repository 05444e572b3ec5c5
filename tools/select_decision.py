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
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.reporting import ratio
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly

TRAINING = ((11, "default"), (12, "default"), (13, "default"), (14, "default"), (15, "default"))
TRAINING += ((16, "default"), (61, "realistic"), (62, "realistic"))
HELD_OUT = ((31, "hesitant"), (32, "hesitant"), (71, "realistic"), (72, "realistic"))
GRID = [(on, off) for on in (0.4, 0.5, 0.6) for off in (0.1, 0.2, 0.3, 0.4) if off <= on]
MAX_OFFSET_S = 1.0  # transitions match when at most this far apart


def hand_score(recordings, model, on: float, off: float) -> TransitionScore:
    """Hand-object transitions with the decision (on, off): the whole pipeline (hysteresis,
    still-hand gate, vote) re-run on the recordings."""
    decision = dataclasses.replace(model, threshold=on, release_threshold=off)
    total = TransitionScore()
    for sim, tracks in recordings:
        results, _ = analyze_tracks(tracks, sim.scene, decision)
        span = (float(tracks.times[0]), float(tracks.times[-1]) - model.smoothing_lag_s)
        scored, _ = evaluate_results(
            results, sim.labels, sim.scene, span, max_offset_s=MAX_OFFSET_S
        )
        for pair in scored:
            if pair.kind == "hand":
                total = total + pair.score
    return total


def analysed(seeds):
    out = []
    for seed, style in seeds:
        sim = simulate_assembly(seed, STYLES[style])
        tracks = tracks_from_samples(sim.scene.bodies, sim.samples, FrameClock(sim.scene.rate_hz))
        out.append((sim, tracks))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=default_model_path())
    parser.add_argument("--test", action="store_true", help="also show the held-out seeds")
    args = parser.parse_args()
    model = load_model(args.model)
    groups = {"training seeds (default 11-16, realistic 61-62)": analysed(TRAINING)}
    if args.test:
        groups["held-out seeds (hesitant 31-32, realistic 71-72)"] = analysed(HELD_OUT)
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
