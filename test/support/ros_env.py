"""Environment for test processes that join a DDS graph.

Each test run gets its own ROS domain, kept on this machine, so parallel runs (and other
engineers' runs on the same machine) never see each other's topics.
"""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

VENV_PYTHON = sys.executable
REPO = Path(__file__).resolve().parents[2]


def isolated_ros_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(random.Random(os.getpid() ^ id(extra)).randint(1, 100))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


GRAPH_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")


def joined_context(env: dict[str, str]):  # -> rclpy.Context
    """An initialised rclpy context on the graph that processes started with `env` join."""
    import rclpy

    saved = {key: os.environ.get(key) for key in GRAPH_VARIABLES}
    os.environ.update({key: env[key] for key in GRAPH_VARIABLES})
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
