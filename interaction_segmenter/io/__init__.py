"""Generic input and output: bags (rosbags, one type store), CDR decoding, scene and label files.

Knows no method: it reads a bag into `common.Recording` / `common.PoseTracks` for a scene,
writes pose samples and streams as bags, and reads and writes the design's scene (YAML) and
labels / results (JSON) contracts. Imports `common` only.
"""

from interaction_segmenter.io.bag_reader import ReadReport, TopicCounts, read_recording, read_tracks
from interaction_segmenter.io.bag_source import BagInfo, describe_bag, open_bag, read_messages
from interaction_segmenter.io.bag_writer import write_bag
from interaction_segmenter.io.cdr import decode_pose_stamped, decode_stamped_doubles
from interaction_segmenter.io.labels import (
    check_against_scene,
    check_label_times,
    labels_for_scene,
    load_results,
    parse_results,
    results_to_dict,
    save_results,
)
from interaction_segmenter.io.scene import load_scene, parse_scene, read_scene, save_scene
from interaction_segmenter.io.typestore import project_typestore

__all__ = [
    "BagInfo",
    "ReadReport",
    "TopicCounts",
    "check_against_scene",
    "check_label_times",
    "decode_pose_stamped",
    "decode_stamped_doubles",
    "describe_bag",
    "labels_for_scene",
    "load_results",
    "load_scene",
    "open_bag",
    "parse_results",
    "parse_scene",
    "project_typestore",
    "read_messages",
    "read_recording",
    "read_scene",
    "read_tracks",
    "results_to_dict",
    "save_results",
    "save_scene",
    "write_bag",
]
