"""Environment for test processes that join a DDS graph.

Each test run gets its own ROS domain, kept on this machine, so parallel runs (and other
engineers' runs on the same machine) never see each other's topics.
"""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

from interaction_segmenter.ros.graph import joined_context  # noqa: F401 (tests import it here)

VENV_PYTHON = sys.executable
REPO = Path(__file__).resolve().parents[2]


def isolated_ros_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(random.Random(os.getpid() ^ id(extra)).randint(1, 100))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env
