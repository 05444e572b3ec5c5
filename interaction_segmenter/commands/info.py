"""`interaction-segmenter info`: what this install is made of."""

from __future__ import annotations

import argparse
import sys

from interaction_segmenter import __version__
from interaction_segmenter.common import paths


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-ros", action="store_true", help="do not import rclpy")


def run(args: argparse.Namespace) -> int:
    print(f"interaction_segmenter {__version__}")
    print(f"python      {sys.version.split()[0]} ({sys.prefix})")
    print(f"share dir   {paths.share_dir()}")
    if not args.no_ros:
        from interaction_segmenter.ros.graph import rmw_identifier

        print(f"rmw         {rmw_identifier()}")
        import interaction_segmenter_msgs.msg as msgs

        names = sorted(n for n in dir(msgs) if n[0].isupper())
        print(f"messages    {', '.join(names)}")
    return 0
