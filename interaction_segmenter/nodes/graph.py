"""Joining the DDS graph of child processes from this process.

`interaction-segmenter run`, the demo and the tests start nodes as child processes with an
environment that picks their graph (domain id, discovery range, static peers). A recorder in
this process must join the same graph: its rclpy context is created with those variables set
for the moment of initialisation, and this process's environment is restored afterwards.
"""

from __future__ import annotations

import os
from typing import Any

GRAPH_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS")


def joined_context(env: dict[str, str]) -> Any:  # rclpy.Context (rclpy imported lazily)
    """An initialised rclpy context on the graph that processes started with `env` join."""
    import rclpy

    saved = {key: os.environ.get(key) for key in GRAPH_VARIABLES}
    os.environ.update({key: env[key] for key in GRAPH_VARIABLES if key in env})
    try:
        context = rclpy.Context()
        rclpy.init(context=context)
        return context
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
