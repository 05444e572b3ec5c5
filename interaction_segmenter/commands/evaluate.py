"""`interaction-segmenter evaluate`: score a model's phases and constraints against labels.

    interaction-segmenter evaluate --scene S.yaml [--model M.json] --bag BAG --labels L.json
        [--scene ... --bag ... --labels ...]

Prints per-pair transition tables (like Table I of Baisero et al.: TP, FP, FN, precision,
recall, timing-error mean and std in ms), the constraint errors per object pair (Table II:
translation mm, rotation deg) and a summary. Without --model the shipped default is used.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from interaction_segmenter.commands.train import add_recording_arguments, recordings_from_args
from interaction_segmenter.core.pipeline import analyze_tracks
from interaction_segmenter.core.scoring import (
    ConstraintEvaluation,
    PairEvaluation,
    TransitionScore,
    evaluate_results,
)


def configure(parser: argparse.ArgumentParser) -> None:
    add_recording_arguments(parser)
    parser.add_argument("--model", type=Path, help="model JSON (default: the shipped model)")


def transition_table(pairs: list[PairEvaluation]) -> list[str]:
    lines = [
        f"{'pair':34s} {'TP':>4s} {'FP':>4s} {'FN':>4s} {'prec':>6s} {'recall':>6s} "
        f"{'mean ms':>8s} {'std ms':>7s}"
    ]
    for pair in pairs:
        s = pair.score
        lines.append(
            f"{pair.a + ' / ' + pair.b:34s} {s.true_positives:4d} {s.false_positives:4d} "
            f"{s.false_negatives:4d} {s.precision:6.2f} {s.recall:6.2f} "
            f"{s.timing_mean_ms:8.1f} {s.timing_std_ms:7.1f}"
        )
    return lines


def constraint_table(constraints: list[ConstraintEvaluation]) -> list[str]:
    lines = [f"{'parent / child':34s} {'found':>5s} {'trans mm':>9s} {'rot deg':>8s}"]
    for c in constraints:
        if c.found:
            lines.append(
                f"{c.parent + ' / ' + c.child:34s} {'yes':>5s} {c.translation_error * 1e3:9.2f} "
                f"{np.degrees(c.rotation_error):8.2f}"
            )
        else:
            lines.append(f"{c.parent + ' / ' + c.child:34s} {'no':>5s} {'-':>9s} {'-':>8s}")
    return lines


def summary_lines(
    pairs: list[PairEvaluation], constraints: list[ConstraintEvaluation]
) -> list[str]:
    lines = []
    for kind in ("hand", "finger", "object"):
        total = sum((p.score for p in pairs if p.kind == kind), TransitionScore())
        lines.append(
            f"{kind + '-object' if kind != 'object' else 'object-object':14s} "
            f"TP {total.true_positives:4d} FP {total.false_positives:4d} "
            f"FN {total.false_negatives:4d}  precision {total.precision:.3f}  "
            f"recall {total.recall:.3f}  timing std {total.timing_std_ms:.1f} ms"
        )
    found = [c for c in constraints if c.found]
    if found:
        t = np.array([c.translation_error for c in found]) * 1e3
        r = np.degrees([c.rotation_error for c in found])
        lines.append(
            f"constraints    {len(found)}/{len(constraints)} found  translation mm median "
            f"{np.median(t):.2f} max {t.max():.2f}  rotation deg median {np.median(r):.2f} "
            f"max {r.max():.2f}"
        )
    else:
        lines.append(f"constraints    0/{len(constraints)} found")
    return lines


def run(args: argparse.Namespace) -> int:
    from interaction_segmenter.io.model import default_model_path, load_model

    model = load_model(args.model or default_model_path())
    recordings = recordings_from_args(args)
    all_pairs: list[PairEvaluation] = []
    all_constraints: list[ConstraintEvaluation] = []
    for bag, recording in zip(args.bag, recordings, strict=True):
        results, _ = analyze_tracks(recording.tracks, recording.scene, model)
        times = recording.tracks.times
        # The last lag seconds are never decided; phases running into them are not "ended".
        span = (float(times[0]), float(times[-1]) - model.smoothing_lag_s)
        pairs, constraints = evaluate_results(results, recording.labels, recording.scene, span)
        print(f"\n== {bag}: transitions per pair")
        print("\n".join(transition_table(pairs)))
        print(f"\n== {bag}: constraints")
        print("\n".join(constraint_table(constraints)))
        all_pairs += pairs
        all_constraints += constraints
    print("\n== summary")
    print("\n".join(summary_lines(all_pairs, all_constraints)))
    return 0
