"""The `main()` every node of the suite shares: init, spin, one-line errors, clean shutdown."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
import rclpy.executors

from interaction_segmenter.common.errors import UserFacingError


def run_node(make_node: Callable[[], Any], node_name: str, argv: Sequence[str] | None) -> int:
    """Spin the node `make_node()` builds until Ctrl-C or shutdown. A configuration error (a
    `UserFacingError` while building it, or arguments rcl cannot parse) is one line on stderr
    and exit code 2; never a traceback."""
    try:
        rclpy.init(args=list(sys.argv if argv is None else argv))
    except Exception as error:  # rclpy raises RCLError for unparsable --ros-args
        print(f"{node_name}: error: {str(error).splitlines()[0]}", file=sys.stderr)
        return 2
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (UserFacingError, OSError) as error:
        print(f"{node_name}: error: {error}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
