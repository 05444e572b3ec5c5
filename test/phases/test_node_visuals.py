"""With `publish_tf` and `publish_markers` on, the live node puts world -> body on /tf and a
marker per body on body_markers (real DDS, node in its own process); off by default.

The truth is what the test sent: each /tf message is one frame's poses of the bodies seen in
it, parent `world_frame`, stamped with the frame's time, and the frame times are the sent
stamps on the scene clock.
"""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import rclpy.executors
from geometry_msgs.msg import PoseStamped
from interaction_segmenter_msgs.msg import InteractionPhaseArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.io.typestore import project_typestore

pytestmark = pytest.mark.ros

RATE = 60.0
SCENE = Scene(
    rate_hz=RATE, pose_topic="/vis/{body}/pose", hands={"hand": ("f1",)}, objects=("box",)
)
FRAMES = 90


def wait_until(condition, timeout_s: float, node: subprocess.Popen, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert node.poll() is None, node.stdout.read().decode()  # type: ignore[union-attr]
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def position(body: str, k: int) -> tuple[float, float, float]:
    return (0.01 * k, 0.5 if body == "box" else -0.5, 0.1)


@pytest.mark.parametrize("on", [True, False])
def test_tf_and_markers_follow_the_poses_when_asked(tmp_path: Path, on: bool) -> None:
    scene_file = tmp_path / "scene.yaml"
    save_scene(SCENE, scene_file)
    env = isolated_ros_env()
    command = [VENV_PYTHON, "-m", "interaction_segmenter.phases.node", "--ros-args"]
    command += ["-p", f"scene_file:={scene_file}", "-p", "reliability:=reliable"]
    if on:
        command += ["-p", "publish_tf:=true", "-p", "publish_markers:=true"]
        command += ["-p", "world_frame:=mocap"]
    node = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    context = joined_context(env)
    tf: list[bytes] = []
    markers: list[bytes] = []
    phases: list[object] = []
    try:
        peer = rclpy.create_node("visuals_peer", context=context)
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        peer.create_subscription(TFMessage, "/tf", tf.append, reliable, raw=True)
        peer.create_subscription(MarkerArray, "body_markers", markers.append, 10, raw=True)
        peer.create_subscription(
            InteractionPhaseArray, "interaction_phases_filtered", phases.append, reliable
        )
        publishers = {
            b: peer.create_publisher(PoseStamped, SCENE.topic_of(b), reliable) for b in SCENE.bodies
        }
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(peer)
        threading.Thread(target=executor.spin, daemon=True).start()
        wait_until(
            lambda: all(p.get_subscription_count() > 0 for p in publishers.values()),
            60,
            node,
            "the node never subscribed",
        )
        if on:
            wait_until(lambda: peer.count_publishers("/tf") > 0, 30, node, "no /tf publisher")
        # Paced by the node's own output: a frame is sent once the one before was computed, so
        # nothing is lost however busy the machine is.
        for k in range(FRAMES):
            stamp = 300.0 + k / RATE
            for body, publisher in publishers.items():
                msg = PoseStamped()
                msg.header.frame_id = "mocap"
                msg.header.stamp.sec = int(stamp)
                msg.header.stamp.nanosec = round((stamp - int(stamp)) * 1e9)
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position(body, k)
                msg.pose.orientation.w = 1.0
                publisher.publish(msg)
            wait_until(lambda k=k: len(phases) >= k, 30, node, f"frame {k - 1} never came")
        wait_until(lambda: len(phases) >= FRAMES - 1, 30, node, "the last frames never came")
        if on:
            wait_until(lambda: len(tf) >= len(phases), 30, node, "fewer /tf than frames")
            wait_until(lambda: len(markers) >= 1, 30, node, "no markers")
        assert node.poll() is None, "the node died"
    finally:
        executor.shutdown(timeout_sec=2)
        context.try_shutdown()
        node.terminate()
        node.wait(timeout=20)

    if not on:
        assert tf == [] and markers == []
        return
    store = project_typestore()
    for raw in tf:
        message = store.deserialize_cdr(raw, "tf2_msgs/msg/TFMessage")
        assert {t.child_frame_id for t in message.transforms} == set(SCENE.bodies)
        for transform in message.transforms:
            assert transform.header.frame_id == "mocap"
            stamp = transform.header.stamp.sec + 1e-9 * transform.header.stamp.nanosec
            k = round((stamp - 300.0) * RATE)
            assert abs(stamp - (300.0 + k / RATE)) < 1e-6
            t = transform.transform.translation
            np.testing.assert_allclose(
                (t.x, t.y, t.z), position(transform.child_frame_id, k), atol=1e-9
            )
    marker_array = store.deserialize_cdr(markers[0], "visualization_msgs/msg/MarkerArray")
    assert {m.header.frame_id for m in marker_array.markers} == set(SCENE.bodies)
