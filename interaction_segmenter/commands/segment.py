"""`interaction-segmenter segment`: split a glove recording into actions with the CLM.

Writes into --out (all of it into a staging folder first, moved in when complete):
  segments.json   times, labels per glove frame, segments; metadata (schema_version, t0, ...)
  segments.mcap   one MCAP file for Foxglove: the bag's glove, pose and wrench messages as
                  recorded, the segments (ActionSegmentArray on /action_segments, growing at
                  each segment's end) and the action per glove frame (std_msgs/String on
                  /action_label), all on the bag's clock
  segments.png    features, segments and labels
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.files import load_model, read_labels, segments_dict
from interaction_segmenter.actions.layers import label_accuracy, permutation_accuracy
from interaction_segmenter.actions.messages import (
    ACTION_SEGMENT_ARRAY,
    SEGMENTS_TOPIC,
    segment_array,
)
from interaction_segmenter.actions.plots import plot_segments
from interaction_segmenter.actions.recording import features_of_recording
from interaction_segmenter.commands.arguments import add_allow_damaged
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.label_exchange import check_label_span
from interaction_segmenter.io.labels import results_metadata
from interaction_segmenter.io.outputs import check_output_dir, staged_outputs, write_text_atomic
from interaction_segmenter.io.scene import load_scene, scene_next_to
from interaction_segmenter.io.timeline_file import Extra, write_timeline
from interaction_segmenter.io.typestore import project_typestore

DEFAULT_MODEL = "default_clm_model.json"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene", type=Path, help="scene YAML of the recording (default: the one next to the bag)"
    )
    parser.add_argument("--bag", required=True, type=Path, help="rosbag2 folder or .mcap")
    parser.add_argument(
        "--model", type=Path, help=f"CLM model JSON (default: config/{DEFAULT_MODEL})"
    )
    parser.add_argument("--labels", type=Path, help="glove labels JSON: plot and score against it")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--force", action="store_true", help="write into a non-empty --out")
    add_allow_damaged(parser)


def run(args: argparse.Namespace) -> int:
    check_output_dir(args.out, args.force)
    model = load_model(args.model or paths.config_path(DEFAULT_MODEL))
    scene_path = args.scene or scene_next_to(args.bag)
    scene = load_scene(scene_path)
    recording, _ = read_recording(args.bag, scene, allow_damaged=args.allow_damaged)
    features = features_of_recording(recording, scene)
    try:
        segmentation = clm.segment(model, features)
    except ValueError as error:
        raise UserFacingError(str(error)) from error
    labels = None
    if args.labels:
        times = features.times
        check_label_span(args.labels, float(times[0]), float(times[-1]))
        labels = read_labels(args.labels, times)
    content = segments_dict(segmentation)
    content["metadata"] = {
        **results_metadata(
            float(features.times[0]),
            bag=args.bag.name,
            scene=scene_path.name,
            model=args.model.name if args.model else f"{DEFAULT_MODEL} (shipped)",
        ),
        "units": {"time": "s on the bag's header clock (t0: the first glove frame)"},
    }
    with staged_outputs(args.out) as staging:
        write_text_atomic(staging / "segments.json", json.dumps(content, indent=1) + "\n")
        write_timeline(
            staging / "segments.mcap",
            [(args.bag, _input_topics(scene))],
            _segment_messages(segmentation, features.times),
            allow_damaged=args.allow_damaged,
        )
        plot_segments(staging / "segments.png", features, segmentation, labels)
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


LABEL_TOPIC = "/action_label"


def _input_topics(scene: Scene) -> list[str]:
    streams = (scene.joint_state_topic, scene.wrench_topic, scene.tactile_topic, scene.tf_topic)
    return [*(scene.topic_of(b) for b in scene.tracked_bodies), *(t for t in streams if t)]


def _segment_messages(segmentation: clm.Segmentation, times: np.ndarray) -> list[Extra]:
    """The segments so far at each segment's end, and the action of every glove frame."""
    store = project_typestore()
    stamps = times.tolist()
    out: list[Extra] = []
    for k, segment in enumerate(segmentation.segments):
        message = segment_array(stamps[segment.end], segmentation.segments[: k + 1], stamps)
        data = bytes(store.serialize_cdr(message, ACTION_SEGMENT_ARRAY))
        out.append((SEGMENTS_TOPIC, ACTION_SEGMENT_ARRAY, round(stamps[segment.end] * 1e9), data))
    string = store.types["std_msgs/msg/String"]
    for stamp, label in zip(stamps, segmentation.labels, strict=True):
        data = bytes(store.serialize_cdr(string(data=label), "std_msgs/msg/String"))
        out.append((LABEL_TOPIC, "std_msgs/msg/String", round(stamp * 1e9), data))
    return out
