"""Arguments that several subcommands share: labelled recordings as (scene, bag, labels)."""

from __future__ import annotations

import argparse
from pathlib import Path

from interaction_segmenter.common.errors import UserFacingError


def add_recording_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene",
        action="append",
        required=True,
        type=Path,
        help="scene YAML (once for all bags, or once per bag)",
    )
    parser.add_argument(
        "--bag",
        action="append",
        required=True,
        type=Path,
        help="rosbag2 folder or .mcap / .db3 (repeatable)",
    )
    parser.add_argument(
        "--labels",
        action="append",
        required=True,
        type=Path,
        help="labels JSON of the bag (one per --bag)",
    )


def recording_triples(args: argparse.Namespace) -> list[tuple[Path, Path, Path]]:
    """(scene, bag, labels) per --bag: one --labels per bag; one --scene for all, or one each."""
    bags, labels, scenes = args.bag, args.labels, args.scene
    if len(labels) != len(bags):
        raise UserFacingError(f"{len(bags)} --bag but {len(labels)} --labels: give one per bag")
    if len(scenes) not in (1, len(bags)):
        raise UserFacingError(
            f"{len(scenes)} --scene for {len(bags)} --bag: give one scene, or one per bag"
        )
    if len(scenes) == 1:
        scenes = scenes * len(bags)
    return list(zip(scenes, bags, labels, strict=True))


def add_allow_damaged(parser: argparse.ArgumentParser) -> None:
    """`--allow-damaged`, which the bag reader's message for a damaged bag suggests."""
    parser.add_argument(
        "--allow-damaged",
        action="store_true",
        help="read a damaged bag (fewer readable messages than its index lists): the rest, "
        "with the loss counted",
    )
