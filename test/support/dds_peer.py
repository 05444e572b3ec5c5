"""A real rclpy node in its own process, for the cross-process message test.

python dds_peer.py publish   # publishes every sample message until killed
python dds_peer.py echo      # receives one of each, prints them as JSON, exits
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from support.msg_samples import SAMPLES, _rclpy_class, from_rclpy, to_rclpy

QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def publish() -> None:
    node = rclpy.create_node("sample_publisher")
    publishers = {
        name: node.create_publisher(
            _rclpy_class(f"interaction_segmenter_msgs/{name}"), f"/sample/{name}", QOS
        )
        for name in SAMPLES
    }
    while rclpy.ok():
        for name, values in SAMPLES.items():
            publishers[name].publish(to_rclpy(name, values))
        rclpy.spin_once(node, timeout_sec=0.2)


def echo(timeout_s: float = 30.0) -> int:
    node = rclpy.create_node("sample_echo")
    received: dict[str, object] = {}

    def keep(name: str):
        return lambda msg: received.setdefault(name, from_rclpy(msg))

    for name in SAMPLES:
        node.create_subscription(
            _rclpy_class(f"interaction_segmenter_msgs/{name}"), f"/sample/{name}", keep(name), QOS
        )
    deadline = time.monotonic() + timeout_s
    while len(received) < len(SAMPLES) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps(received))
    return 0 if len(received) == len(SAMPLES) else 1


if __name__ == "__main__":
    rclpy.init()
    try:
        if sys.argv[1] == "publish":
            publish()
            code = 0
        else:
            code = echo()
    except KeyboardInterrupt:
        code = 0
    finally:
        if rclpy.ok():
            rclpy.shutdown()
    sys.exit(code)
