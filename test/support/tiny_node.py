"""A minimal rclpy node standing in for a suite node in the `run` tests.

Run as ``python -m support.tiny_node --ros-args -p mode:=...``. Modes:
* ``listen``: subscribes to the pose topic of every body of `scene_file` and prints
  ``received N now=T`` every 10 messages (T: the node clock in ns, i.e. /clock with
  use_sim_time);
* ``crash``: exits with code 3 after `crash_after` seconds;
* ``stubborn``: ignores SIGINT and SIGTERM (only SIGKILL ends it).
It prints ``ready name=... mode=... greeting=... scene=... use_sim_time=...`` once running and
``stopped on SIGINT`` / ``stopped on shutdown`` when it ends cleanly.
"""

from __future__ import annotations

import signal
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from interaction_segmenter.io.scene import load_scene


class TinyNode(Node):
    def __init__(self) -> None:
        super().__init__("tiny_node")
        self.mode = self.declare_parameter("mode", "listen").value
        self.crash_after = self.declare_parameter("crash_after", 1.0).value
        greeting = self.declare_parameter("greeting", "").value
        scene_file = self.declare_parameter("scene_file", "").value
        self.received = 0
        if self.mode == "listen" and scene_file:
            scene = load_scene(scene_file)
            # Reliable and deep: the tests count every message, even on a loaded machine.
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            for body in scene.bodies:
                self.create_subscription(PoseStamped, scene.topic_of(body), self.on_pose, qos)
        sim_time = self.get_parameter("use_sim_time").value
        print(
            f"ready name={self.get_name()} mode={self.mode} greeting={greeting} "
            f"scene={scene_file} use_sim_time={sim_time}",
            flush=True,
        )
        self.started = time.monotonic()

    def on_pose(self, _msg: PoseStamped) -> None:
        self.received += 1
        if self.received % 10 == 0:
            print(f"received {self.received} now={self.get_clock().now().nanoseconds}", flush=True)


def main() -> int:
    rclpy.init(args=sys.argv)
    node = TinyNode()
    if node.mode == "stubborn":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.05)
            if node.mode == "crash" and time.monotonic() - node.started > node.crash_after:
                print("crashing on purpose", flush=True)
                return 3
    except KeyboardInterrupt:
        print("stopped on SIGINT", flush=True)
        return 0
    except ExternalShutdownException:
        pass
    print("stopped on shutdown", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
