"""`interaction-segmenter segment`: split a glove recording into actions with the CLM."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.files import load_model, read_labels, segments_dict
from interaction_segmenter.actions.layers import label_accuracy, permutation_accuracy
from interaction_segmenter.actions.messages import write_segments_bag
from interaction_segmenter.actions.plots import plot_segments
from interaction_segmenter.actions.recording import features_of_recording
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.outputs import check_output_dir, write_text_atomic
from interaction_segmenter.io.scene import load_scene

DEFAULT_MODEL = "default_clm_model.json"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", required=True, type=Path, help="scene YAML of the recording")
    parser.add_argument("--bag", required=True, type=Path, help="rosbag2 folder or .mcap")
    parser.add_argument(
        "--model", type=Path, help=f"CLM model JSON (default: config/{DEFAULT_MODEL})"
    )
    parser.add_argument("--labels", type=Path, help="glove labels JSON: plot and score against it")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--force", action="store_true", help="write into a non-empty --out")


def run(args: argparse.Namespace) -> int:
    check_output_dir(args.out, args.force)
    model = load_model(args.model or paths.config_path(DEFAULT_MODEL))
    scene = load_scene(args.scene)
    recording, _ = read_recording(args.bag, scene)
    features = features_of_recording(recording, scene)
    try:
        segmentation = clm.segment(model, features)
    except ValueError as error:
        raise UserFacingError(str(error)) from error
    labels = read_labels(args.labels, features.times) if args.labels else None
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(
        args.out / "segments.json", json.dumps(segments_dict(segmentation), indent=1) + "\n"
    )
    bag_path = args.out / "segments.mcap"
    write_segments_bag(
        bag_path, float(features.times[-1]), segmentation.segments, features.times.tolist()
    )
    plot_segments(args.out / "segments.png", features, segmentation, labels)
    print(
        f"{features.n_frames} glove frames, {len(segmentation.segments)} segments, "
        f"{segmentation.result.iterations} sweeps"
    )
    for s in segmentation.segments:
        print(
            f"  {features.times[s.start]:8.2f} - {features.times[s.end]:8.2f} s  "
            f"layer {s.layer}  {s.label:<10} confidence {s.confidence:.2f}"
        )
    if labels is not None:
        accuracy = permutation_accuracy(segmentation.winners, labels, model.n_layers)
        named = label_accuracy(segmentation.labels, labels)
        print(
            f"accuracy after the optimal permutation {accuracy:.3f}; with the layer names "
            f"{named:.3f}"
        )
    print(f"wrote {args.out}/segments.json, segments.mcap, segments.png")
    return 0
