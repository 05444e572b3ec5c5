"""Accuracy of the shipped model against the smoothing lag, with the detection latency each
lag costs (docs/crf.md, "Two speeds of truth"). Held-out simulator seeds of another style.

    .venv/bin/python tools/lag_table.py [--seeds 31 32] [--style hesitant]

Prints a Markdown table: per lag, hand- and finger-object transition precision, recall and
timing std, transitions matched at most 1 s apart. The detection latency of a confirmed event
is the lag itself (its provisional event comes at once, with lag 0's accuracy).
"""

from __future__ import annotations

import argparse
import dataclasses

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly

LAGS = (0.0, 0.25, 0.5, 1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[31, 32])
    parser.add_argument("--style", default="hesitant", choices=sorted(STYLES))
    args = parser.parse_args()
    shipped = load_model(default_model_path())
    demos = []
    for seed in args.seeds:
        sim = simulate_assembly(seed, STYLES[args.style])
        clock = FrameClock(sim.scene.rate_hz)
        demos.append((tracks_from_samples(sim.scene.bodies, sim.samples, clock), sim))
    print("| lag (s) | kind | TP | FP | FN | precision | recall | timing std (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    for lag in LAGS:
        model = dataclasses.replace(shipped, smoothing_lag_s=lag)
        totals: dict[str, TransitionScore] = {}
        for tracks, sim in demos:
            results, _ = analyze_tracks(tracks, sim.scene, model)
            span = (float(tracks.times[0]), float(tracks.times[-1]) - lag)
            pairs, _ = evaluate_results(results, sim.labels, sim.scene, span, max_offset_s=1.0)
            for pair in pairs:
                totals[pair.kind] = totals.get(pair.kind, TransitionScore()) + pair.score
        for kind in ("hand", "finger"):
            s = totals[kind]
            print(
                f"| {lag:g} | {kind}-object | {s.true_positives} | {s.false_positives} | "
                f"{s.false_negatives} | {s.precision:.3f} | {s.recall:.3f} | "
                f"{s.timing_std_ms:.0f} |"
            )


if __name__ == "__main__":
    main()
