"""The live node publishes its constraints on /tf_static too (real DDS, node in its own process).

The truth is the node's own /constraints messages: every /constraints message comes with a
/tf_static message holding exactly its constraints (translation and quaternion) as the frames
PARENT/constraint/CHILD, latched like tf_static publishers: a subscriber that joins after the
constraint was learned still gets the current set.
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
from interaction_segmenter_msgs.msg import ConstraintArray
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context
from tf2_msgs.msg import TFMessage

from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.live_results import decode_constraint_array
from interaction_segmenter.phases.visualization import constraint_frame

pytestmark = pytest.mark.ros

RATE = 120.0
SCENE = Scene(
    rate_hz=RATE, pose_topic="/tfs/{body}/pose", hands={"hand": ("f1", "f2", "f3")},
    objects=("box", "plate"),
)  # fmt: skip
LATCHED = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def motion(seconds: float = 7.0) -> dict[str, np.ndarray]:
    """Positions per body: the hand carries the box from 1 s; the plate sits on it from 2 s."""
    t = np.arange(int(seconds * RATE)) / RATE
    hand = np.stack([0.3 * np.sin(1.5 * t), 0.2 * np.cos(t), 0.1 + 0.05 * np.sin(2 * t)], 1)
    box = np.where(
        (t >= 1.0)[:, None], hand + np.array([0.05, 0, 0]), hand[int(RATE)] + [0.05, 0, 0]
    )
    plate = np.where((t >= 2.0)[:, None], box + np.array([0, 0.06, 0.02]), [0.0, 0.5, 0.0])
    bodies = {
        f: hand + np.array([0.0, 0.01 * (i - 1), 0.02]) for i, f in enumerate(("f1", "f2", "f3"))
    }
    return {**bodies, "box": box, "plate": plate, "t": t + 200.0}


def test_constraints_go_out_on_tf_static_latched_as_the_constraints_topic(tmp_path: Path) -> None:
    scene_file = tmp_path / "scene.yaml"
    save_scene(SCENE, scene_file)
    env = isolated_ros_env()
    command = [VENV_PYTHON, "-m", "interaction_segmenter.phases.node", "--ros-args"]
    command += ["-p", f"scene_file:={scene_file}", "-p", "reliability:=reliable"]
    command += ["-p", "constraint_period:=0.5"]
    node = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    context = joined_context(env)
    constraints: list[bytes] = []
    statics: list[bytes] = []
    late: list[bytes] = []
    try:
        peer = rclpy.create_node("tf_static_peer", context=context)
        peer.create_subscription(
            ConstraintArray, "constraints", constraints.append, LATCHED, raw=True
        )
        peer.create_subscription(TFMessage, "/tf_static", statics.append, LATCHED, raw=True)
        qos = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        publishers = {
            b: peer.create_publisher(PoseStamped, SCENE.topic_of(b), qos) for b in SCENE.bodies
        }
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(peer)
        threading.Thread(target=executor.spin, daemon=True).start()
        deadline = time.monotonic() + 30
        while any(p.get_subscription_count() == 0 for p in publishers.values()):
            assert time.monotonic() < deadline, "the node never subscribed"
            assert node.poll() is None, node.stdout.read().decode()  # type: ignore[union-attr]
            time.sleep(0.1)
        time.sleep(1.0)  # discovery both ways
        poses = motion()
        for k, stamp in enumerate(poses["t"]):
            total = round(stamp * 1e9)
            for body in SCENE.bodies:
                msg = PoseStamped()
                msg.header.frame_id = "world"
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(total, 1_000_000_000)
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = poses[body][k]
                msg.pose.orientation.w = 1.0
                publishers[body].publish(msg)
            time.sleep(1.0 / (2 * RATE))  # twice real time
        time.sleep(2.0)
        assert node.poll() is None, "the node died"
        # A subscriber joining now gets the current set (transient local).
        peer.create_subscription(TFMessage, "/tf_static", late.append, LATCHED, raw=True)
        deadline = time.monotonic() + 10
        while not late and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        executor.shutdown(timeout_sec=2)
        context.try_shutdown()
        node.terminate()
        node.wait(timeout=20)

    assert len(constraints) >= 3, "the scenario must make the node learn a constraint"
    assert len(statics) == len(constraints)
    store = project_typestore()
    for raw_constraints, raw_tf in zip(constraints, statics, strict=True):
        learned, _order = decode_constraint_array(raw_constraints)
        tf = store.deserialize_cdr(raw_tf, "tf2_msgs/msg/TFMessage")
        header = store.deserialize_cdr(
            raw_constraints, "interaction_segmenter_msgs/msg/ConstraintArray"
        ).header
        assert [(c.parent, c.child) for c in learned] == [("box", "plate")]
        assert len(tf.transforms) == len(learned)
        for c, transform in zip(learned, tf.transforms, strict=True):
            assert transform.header.frame_id == c.parent
            assert transform.child_frame_id == constraint_frame(c.parent, c.child)
            assert (transform.header.stamp.sec, transform.header.stamp.nanosec) == (
                header.stamp.sec,
                header.stamp.nanosec,
            )
            t, r = transform.transform.translation, transform.transform.rotation
            np.testing.assert_array_equal([t.x, t.y, t.z], c.translation)
            np.testing.assert_array_equal([r.x, r.y, r.z, r.w], c.rotation)
        # The plate sits 6 cm beside and 2 cm above the box, unrotated: the constraint says so.
        np.testing.assert_allclose(learned[0].translation, [0.0, 0.06, 0.02], atol=1e-6)
    assert late == statics[-1:], "a late subscriber gets the last /tf_static message"
