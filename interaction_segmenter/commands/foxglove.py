"""`interaction-segmenter foxglove [--port P]`: serve the live graph to Foxglove (WebSocket).

Connect Foxglove with *Open connection* -> *Foxglove WebSocket* -> ``ws://127.0.0.1:8765``.
`run --foxglove` does the same beside the suite it starts.
"""

from __future__ import annotations

import argparse

from interaction_segmenter.common.errors import UserFacingError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", type=int, default=8765, help="WebSocket port (default 8765)")
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (0.0.0.0: every interface)"
    )
    parser.add_argument("--topics", nargs="+", help="serve only these topics (default: all)")


def serve(env: dict[str, str], port: int, host: str, topics: list[str] | None) -> None:
    """Serve until Ctrl-C / SIGTERM on the graph processes started with `env` join."""
    from interaction_segmenter.ros.foxglove_bridge import FoxgloveBridge
    from interaction_segmenter.ros.graph import joined_context

    context = joined_context(env)
    try:
        bridge = FoxgloveBridge(context, port=port, host=host, topics=topics)
    except ImportError as error:
        context.try_shutdown()
        raise UserFacingError(
            f"serving Foxglove needs foxglove-sdk ({error}): pip install foxglove-sdk"
        ) from None
    print(f"foxglove: serving the graph on ws://{host}:{bridge.port}", flush=True)
    try:
        while context.ok():
            bridge.spin_once(0.1)
    finally:
        bridge.close()
        context.try_shutdown()


def run(args: argparse.Namespace) -> int:
    import os

    if not 0 <= args.port <= 65535:
        raise UserFacingError(f"--port {args.port}: 0 to 65535")
    serve(dict(os.environ), args.port, args.host, args.topics)
    return 0
