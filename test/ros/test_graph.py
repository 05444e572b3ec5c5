"""Picking a ROS domain of its own for a replay into the suite (and the demo)."""

from __future__ import annotations

import subprocess
import time

import pytest
from support.ros_env import VENV_PYTHON, isolated_ros_env

from interaction_segmenter.ros.graph import domain_in_use, isolated_env

pytestmark = pytest.mark.ros


def test_a_running_participant_makes_its_domain_used_and_the_pick_avoids_it() -> None:
    env = isolated_ros_env()
    domain = int(env["ROS_DOMAIN_ID"])
    code = "import rclpy, time; rclpy.init(); n = rclpy.create_node('probe'); time.sleep(30)"
    probe = subprocess.Popen([VENV_PYTHON, "-c", code], env=env)
    try:
        deadline = time.monotonic() + 20
        while not domain_in_use(domain):
            assert time.monotonic() < deadline, "the participant never showed"
            time.sleep(0.1)
        for seed in range(20):  # whatever the shuffle, the used domain is never picked
            picked, note = isolated_env({}, seed=seed)
            assert picked["ROS_DOMAIN_ID"] != str(domain) and "free" in note
            assert picked["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    finally:
        probe.kill()
        probe.wait()


def test_an_explicit_domain_is_honoured() -> None:
    env, note = isolated_env({"ROS_DOMAIN_ID": "42", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert env["ROS_DOMAIN_ID"] == "42" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert "from ROS_DOMAIN_ID" in note
