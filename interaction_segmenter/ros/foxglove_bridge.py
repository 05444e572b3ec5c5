"""The live graph served to Foxglove over its WebSocket protocol (foxglove-sdk), no ROS tools.

API
---
``FoxgloveBridge(context, port=8765, host="127.0.0.1", topics=None)``
    Starts a foxglove-sdk WebSocket server and, every `DISCOVERY_PERIOD_S`, subscribes to the
    topics of the graph (all, or those in `topics`) whose types this install has: poses,
    `/tf`, `/tf_static`, markers, the phases, constraints, action segments, stiffness,
    /diagnostics. Each is one Foxglove channel with the ROS 2 message definition as schema
    (``ros2msg``) and the CDR bytes as they arrive (``cdr``), logged at the message's arrival
    time. Every ``geometry_msgs/PoseStamped`` topic also feeds a world -> body transform on
    ``/foxglove/body_tf`` (`foxglove.FrameTransform`, child frame = the topic's body: the
    segment before ``/pose``), so the 3D panel shows the bodies without a tf publisher.
    ``spin_once(timeout_s)`` / ``close()``; ``port`` is the port bound (0 asks for a free one).

Connect Foxglove with *Open connection* -> *Foxglove WebSocket* -> ``ws://HOST:PORT``.
"""

from __future__ import annotations

import time
from collections.abc import Collection
from typing import Any

from interaction_segmenter.io.typestore import project_typestore

DISCOVERY_PERIOD_S = 1.0
BODY_TF_TOPIC = "/foxglove/body_tf"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
SKIPPED = {"/parameter_events", "/rosout"}


def body_of(topic: str) -> str:
    """``/mocap/handle/pose`` -> ``handle``; a topic without a ``/pose`` end: its last part."""
    parts = [p for p in topic.split("/") if p]
    if len(parts) >= 2 and parts[-1] in ("pose", "pose_stamped"):
        return parts[-2]
    return parts[-1] if parts else topic


class FoxgloveBridge:
    def __init__(
        self,
        context: Any,
        port: int = 8765,
        host: str = "127.0.0.1",
        topics: Collection[str] | None = None,
    ) -> None:
        import foxglove
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._foxglove = foxglove
        self._store = project_typestore()
        self._wanted = set(topics) if topics is not None else None
        self.server = foxglove.start_server(name="interaction_segmenter", host=host, port=port)
        self.port = int(self.server.port)
        self.node = rclpy.create_node(
            "interaction_segmenter_foxglove", context=context, start_parameter_services=False
        )
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.channels: dict[str, Any] = {}
        self._subscriptions: list[Any] = []
        self._body_tf = foxglove.channels.FrameTransformChannel(BODY_TF_TOPIC)
        self._last_discovery = -DISCOVERY_PERIOD_S
        self.counts: dict[str, int] = {}

    def _definition(self, msgtype: str) -> bytes | None:
        try:
            text, _ = self._store.generate_msgdef(msgtype, ros_version=2)
        except Exception:  # a type the project type store does not know: not served
            return None
        return text.encode("utf-8")

    def _discover(self) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from interaction_segmenter.ros.echo import message_class

        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.channels or topic in SKIPPED or not types:
                continue
            if self._wanted is not None and topic not in self._wanted:
                continue
            msgtype = types[0]
            definition = self._definition(msgtype)
            if definition is None:
                continue
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            latched = bool(infos) and all(
                i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
            )
            qos = QoSProfile(
                depth=100,
                reliability=ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            channel = self._foxglove.Channel(
                topic,
                message_encoding="cdr",
                schema=self._foxglove.Schema(name=msgtype, encoding="ros2msg", data=definition),
            )
            self.channels[topic] = channel
            self.counts[topic] = 0
            self._subscriptions.append(
                self.node.create_subscription(
                    cls, topic, self._callback(topic, msgtype, channel), qos, raw=True
                )
            )

    def _callback(self, topic: str, msgtype: str, channel: Any) -> Any:
        def on_message(raw: bytes) -> None:
            now = time.time_ns()
            channel.log(bytes(raw), log_time=now)
            self.counts[topic] += 1
            if msgtype == POSE_STAMPED:
                self._log_body_tf(topic, bytes(raw), now)

        return on_message

    def _log_body_tf(self, topic: str, raw: bytes, now: int) -> None:
        from foxglove.messages import FrameTransform, Quaternion, Timestamp, Vector3

        try:
            message: Any = self._store.deserialize_cdr(raw, POSE_STAMPED)
        except Exception:  # a malformed message is served as it is, without a transform
            return
        p, q = message.pose.position, message.pose.orientation
        self._body_tf.log(
            FrameTransform(
                timestamp=Timestamp(
                    sec=message.header.stamp.sec, nsec=message.header.stamp.nanosec
                ),
                parent_frame_id=message.header.frame_id or "world",
                child_frame_id=body_of(topic),
                translation=Vector3(x=p.x, y=p.y, z=p.z),
                rotation=Quaternion(x=q.x, y=q.y, z=q.z, w=q.w),
            ),
            log_time=now,
        )

    def spin_once(self, timeout_s: float = 0.1) -> None:
        if time.monotonic() - self._last_discovery >= DISCOVERY_PERIOD_S:
            self._last_discovery = time.monotonic()
            self._discover()
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.server.stop()
