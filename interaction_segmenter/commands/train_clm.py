"""`interaction-segmenter train-clm`: learn CLM interactions from labelled glove bags."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.files import read_labels, save_model
from interaction_segmenter.actions.recording import features_of_recording
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.outputs import check_output_file
from interaction_segmenter.io.scene import load_scene


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene",
        action="append",
        required=True,
        type=Path,
        help="scene YAML (once per --bag, or once for all)",
    )
    parser.add_argument(
        "--bag",
        action="append",
        required=True,
        type=Path,
        help="glove bag (rosbag2 folder or .mcap); repeat for more",
    )
    parser.add_argument(
        "--labels",
        action="append",
        required=True,
        type=Path,
        help="glove labels JSON, one per --bag",
    )
    parser.add_argument(
        "--prototypes",
        type=int,
        default=clm.ClmSettings.prototypes,
        help="K, the number of prototypes (default %(default)s)",
    )
    parser.add_argument(
        "--lam",
        type=float,
        default=None,
        help="lambda (default: 5 %% of the way from its lower to its upper bound)",
    )
    parser.add_argument(
        "--interactions",
        choices=("binary", "binary01", "continuous"),
        default=clm.ClmSettings.interactions,
    )
    parser.add_argument(
        "--anchor-weight",
        type=float,
        default=clm.ClmSettings.anchor_weight,
        help="weight of the training anchors clamped in their label's layer; 0: the plain "
        "CLM (default %(default)s; docs/clm.md)",
    )
    parser.add_argument(
        "--global-units",
        action="store_true",
        help="scale the features with the training data's units instead of each sequence's own",
    )
    parser.add_argument(
        "--distance-weight",
        type=float,
        default=clm.ClmSettings.distance_weight,
        help="weight of the hand-object distance columns; 0: the paper's columns alone "
        "(default %(default)s; docs/clm.md)",
    )
    parser.add_argument(
        "--balanced-pairs",
        action="store_true",
        help="give every label pair the same weight in the cell statistics instead of counting "
        "every frame pair once (an option, off by default; docs/clm.md)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, type=Path, help="model JSON to write")


def run(args: argparse.Namespace) -> int:
    check_output_file(args.out, force=True)  # writable before the work (it is replaced)
    bags, labels = args.bag, args.labels
    scenes = args.scene if len(args.scene) > 1 else args.scene * len(bags)
    if not (len(scenes) == len(bags) == len(labels)):
        raise UserFacingError("give one --labels (and one --scene, or a single one) per --bag")
    if args.prototypes < 2:
        raise UserFacingError("--prototypes must be at least 2")
    if not (math.isfinite(args.anchor_weight) and args.anchor_weight >= 0):
        raise UserFacingError("--anchor-weight must be a finite number >= 0")
    if not (math.isfinite(args.distance_weight) and args.distance_weight >= 0):
        raise UserFacingError("--distance-weight must be a finite number >= 0")
    sequences = []
    for scene_path, bag, label_path in zip(scenes, bags, labels, strict=True):
        scene = load_scene(scene_path)
        recording, _report = read_recording(bag, scene)
        features = features_of_recording(recording, scene)
        sequences.append((features, read_labels(label_path, features.times)))
        print(f"{bag}: {features.n_frames} glove frames")
    settings = clm.ClmSettings(
        prototypes=args.prototypes,
        lam=args.lam,
        interactions=args.interactions,
        seed=args.seed,
        per_sequence=not args.global_units,
        anchor_weight=args.anchor_weight,
        distance_weight=args.distance_weight,
        balanced_pairs=args.balanced_pairs,
    )
    try:
        model = clm.train(sequences, settings)
    except ValueError as error:
        raise UserFacingError(str(error)) from error
    low, high = model.lam_bounds
    print(
        f"lambda bounds ({low:.4g}, {high:.4g}); lambda = {model.lam:.4g}; "
        f"K = {len(model.prototypes)}; labels {list(model.labels)}; {model.n_layers} layers"
    )
    if not low < model.lam < high:
        print("warning: lambda is outside its bounds")
    save_model(model, args.out)
    print(f"wrote {args.out}")
    return 0
