"""`interaction-segmenter evaluate`: score a model's phases and constraints against labels.

    interaction-segmenter evaluate --scene S.yaml [--model M.json] --bag BAG --labels L.json
        [--scene ... --bag ... --labels ...]

Prints per-pair transition tables (like Table I of Baisero et al.: TP, FP, FN, precision,
recall, timing-error mean and std in ms), the constraint errors per object pair (Table II:
translation mm, rotation deg) and a summary. Without --model the shipped default is used.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from interaction_segmenter.commands.arguments import add_recording_arguments
from interaction_segmenter.commands.train import training_recordings
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.reporting import constraint_table, summary_lines, transition_table
from interaction_segmenter.phases.scoring import (
    ConstraintEvaluation,
    PairEvaluation,
    evaluate_results,
)


def configure(parser: argparse.ArgumentParser) -> None:
    add_recording_arguments(parser)
    parser.add_argument("--model", type=Path, help="model JSON (default: the shipped model)")
    parser.add_argument(
        "--max-offset",
        type=float,
        default=1.0,
        metavar="SECONDS",
        help="a detected transition further than this from the true one is a false positive "
        "and a false negative (default 1.0; 0: the paper's block rule alone)",
    )


def run(args: argparse.Namespace) -> int:
    from interaction_segmenter.phases.model_file import default_model_path, load_model

    if not math.isfinite(args.max_offset) or args.max_offset < 0:
        raise UserFacingError(f"--max-offset must be >= 0 seconds, got {args.max_offset}")
    max_offset = args.max_offset if args.max_offset > 0 else None
    model = load_model(args.model or default_model_path())
    recordings = training_recordings(args)
    all_pairs: list[PairEvaluation] = []
    all_constraints: list[ConstraintEvaluation] = []
    for bag, recording in zip(args.bag, recordings, strict=True):
        results, _ = analyze_tracks(recording.tracks, recording.scene, model)
        times = recording.tracks.times
        # The last lag seconds are never decided; phases running into them are not "ended".
        span = (float(times[0]), float(times[-1]) - model.smoothing_lag_s)
        pairs, constraints = evaluate_results(
            results, recording.labels, recording.scene, span, max_offset_s=max_offset
        )
        print(f"\n== {bag}: transitions per pair")
        print("\n".join(transition_table(pairs)))
        print(f"\n== {bag}: constraints")
        print("\n".join(constraint_table(constraints)))
        all_pairs += pairs
        all_constraints += constraints
    rule = f"matches at most {max_offset:g} s apart" if max_offset else "block rule alone"
    print(f"\n== summary (transitions: {rule})")
    print("\n".join(summary_lines(all_pairs, all_constraints)))
    return 0
