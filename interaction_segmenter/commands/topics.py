"""`interaction-segmenter topics`: the topics of the live graph, their types and endpoints."""

from __future__ import annotations

import argparse
import sys

from interaction_segmenter.common.errors import UserFacingError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--wait", type=float, default=2.0, help="seconds of discovery before listing (default 2)"
    )


def run(args: argparse.Namespace) -> int:
    from interaction_segmenter.commands.echo import graph_context
    from interaction_segmenter.ros.echo import graph_topics

    if not args.wait > 0:
        raise UserFacingError("--wait must be > 0 seconds")
    context = graph_context()
    try:
        rows = graph_topics(context, args.wait)
    finally:
        context.try_shutdown()  # type: ignore[attr-defined]
    for row in rows:
        print(
            f"{row.name}  [{', '.join(row.types)}]  {row.publishers} publisher(s), "
            f"{row.subscribers} subscriber(s)"
        )
    if not rows:
        print("no topics (is anything running on this ROS_DOMAIN_ID?)", file=sys.stderr)
    return 0
