"""Echoes WrenchStamped from /relay/in to /relay/out: the DDS round-trip baseline of the
controller-node latency benchmark. Run as ``python -m support.wrench_relay``."""

from __future__ import annotations

import contextlib

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("wrench_relay")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    out = node.create_publisher(WrenchStamped, "/relay/out", qos)
    node.create_subscription(WrenchStamped, "/relay/in", out.publish, qos)
    with contextlib.suppress(KeyboardInterrupt, ExternalShutdownException):
        rclpy.spin(node)


if __name__ == "__main__":
    main()
