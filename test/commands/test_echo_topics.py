"""`echo` and `topics` on a real DDS graph (no ros2 CLI in the venv): a replay of a shipped
bag publishes, and what `echo` prints is what the bag holds (read with rosbags)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader
from support.ros_env import isolated_ros_env

from interaction_segmenter.common import paths

pytestmark = pytest.mark.ros  # joins a DDS graph (a replay, echo and topics)

BAG = paths.bags_dir() / "glove_s2"
CLI = [sys.executable, "-m", "interaction_segmenter.cli"]


def _bag_poses(topic: str) -> set[tuple[int, int, float]]:
    with AnyReader([Path(BAG)]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return {
            (m.header.stamp.sec, m.header.stamp.nanosec, m.pose.position.x)
            for m in (
                reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections)
            )
        }


def test_echo_and_topics_show_what_a_replay_publishes() -> None:
    env = isolated_ros_env()
    replay = subprocess.Popen(
        [*CLI, "replay", str(BAG), "--loop", "--quiet"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        echoed = subprocess.run(
            [*CLI, "echo", "/mocap/hand/pose", "--count", "3", "--timeout", "60"],
            env=env, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert echoed.returncode == 0, echoed.stderr
        messages = [m for m in yaml.safe_load_all(echoed.stdout) if m]
        assert len(messages) >= 3
        truth = _bag_poses("/mocap/hand/pose")
        for m in messages:
            stamp = m["header"]["stamp"]
            assert (stamp["sec"], stamp["nanosec"], m["pose"]["position"]["x"]) in truth
        listed = subprocess.run(
            [*CLI, "topics", "--wait", "3"], env=env, capture_output=True, text=True, timeout=120
        )
        assert listed.returncode == 0
        assert "/glove/joint_states  [sensor_msgs/msg/JointState]  1 publisher(s)" in listed.stdout
    finally:
        replay.terminate()
        replay.wait(timeout=30)


def test_echo_of_a_topic_nobody_publishes_is_one_line() -> None:
    quiet = subprocess.run(
        [*CLI, "echo", "/nobody", "--timeout", "1"],
        env=isolated_ros_env(), capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert quiet.returncode == 2
    assert "no publisher seen within 1 s" in quiet.stderr and "Traceback" not in quiet.stderr
