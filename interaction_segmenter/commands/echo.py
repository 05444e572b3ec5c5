"""`interaction-segmenter echo TOPIC` / `topics`: watch the live graph from a terminal.

The venv's ROS 2 wheels carry no ros2 CLI; these stand in for ``ros2 topic echo`` and
``ros2 topic list -v`` on the graph of this shell (its ROS_DOMAIN_ID, discovery range and
static peers).
"""

from __future__ import annotations

import argparse

from interaction_segmenter.common.errors import UserFacingError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", help="topic name, e.g. /hand_phases")
    parser.add_argument(
        "--count", type=int, default=0, help="stop after N messages (default: until Ctrl-C)"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        help="seconds to wait for a publisher of the topic (default 10)",
    )


def graph_context() -> object:
    import os

    from interaction_segmenter.ros.graph import joined_context

    return joined_context(dict(os.environ))


def run(args: argparse.Namespace) -> int:
    from interaction_segmenter.ros.echo import echo

    if args.count < 0 or not args.timeout > 0:
        raise UserFacingError("--count must be >= 0 and --timeout > 0")
    context = graph_context()
    try:
        echo(context, args.topic, args.count, args.timeout, lambda text: print(text, flush=True))
    except TimeoutError as error:
        raise UserFacingError(str(error)) from None
    finally:
        context.try_shutdown()  # type: ignore[attr-defined]
    return 0
