"""Environment for test processes that join a DDS graph.

Each test run gets its own ROS domain, kept on this machine, so parallel runs (and other
engineers' runs on the same machine) never see each other's topics.
"""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

from interaction_segmenter.ros.graph import (  # noqa: F401 (tests import joined_context here)
    isolated_env,
    joined_context,
)

VENV_PYTHON = sys.executable
REPO = Path(__file__).resolve().parents[2]


def isolated_ros_env(**extra: str) -> dict[str, str]:
    """A domain no participant on this machine uses right now (test runs of other worktrees
    included), in random order so that simultaneous picks rarely meet, kept on this host."""
    base = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    env, _ = isolated_env(base, seed=random.SystemRandom().randrange(2**32))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env
