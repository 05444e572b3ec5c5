"""Watching the graph from a terminal without the ros2 CLI (the PyPI wheels carry no ros2cli).

API
---
``graph_topics(context, wait_s) -> list[TopicRow]``
    The topics the graph has after `wait_s` seconds of discovery: name, types, publisher and
    subscriber counts.
``echo(context, topic, count, timeout_s, write) -> int``
    Subscribe to `topic` with a QoS every publisher of it is compatible with (best effort; a
    transient-local topic such as `constraints` or `/tf_static` also transient local, so the
    last message arrives late), and `write` each message as a YAML document until `count`
    have arrived (0: until interrupted). Returns how many arrived; the type comes from the
    graph, so the topic must have a publisher within `timeout_s`.
``to_plain(message)``
    A ROS message (rclpy class) as plain Python data (dicts, lists, numbers, strings).
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import yaml


@dataclass(frozen=True)
class TopicRow:
    name: str
    types: tuple[str, ...]
    publishers: int
    subscribers: int


def message_class(msgtype: str) -> Any:
    """The rclpy class of ``pkg/msg/Name`` (imported from the installed interface package)."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def to_plain(message: Any) -> Any:
    if hasattr(message, "get_fields_and_field_types"):
        return {
            field: to_plain(getattr(message, field))
            for field in message.get_fields_and_field_types()
        }
    if isinstance(message, list | tuple):
        return [to_plain(v) for v in message]
    if hasattr(message, "tolist"):  # numpy arrays and array.array
        return message.tolist()
    if isinstance(message, bytes):
        return list(message)
    return message


def _node(context: Any, name: str) -> tuple[Any, Any]:
    """A node and an executor of its own on `context` (not rclpy's global one)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    node = rclpy.create_node(name, context=context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    return node, executor


def graph_topics(context: Any, wait_s: float = 2.0) -> list[TopicRow]:
    node, executor = _node(context, "interaction_segmenter_topics")
    try:
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:  # discovery runs while the node spins
            executor.spin_once(timeout_sec=0.1)
        return [
            TopicRow(
                name,
                tuple(types),
                node.count_publishers(name),
                node.count_subscribers(name),
            )
            for name, types in sorted(node.get_topic_names_and_types())
        ]
    finally:
        executor.shutdown()
        node.destroy_node()


def _subscription_qos(node: Any, topic: str) -> Any:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    infos = node.get_publishers_info_by_topic(topic)
    latched = bool(infos) and all(
        info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for info in infos
    )
    return QoSProfile(
        depth=100,
        reliability=ReliabilityPolicy.BEST_EFFORT,  # matches reliable and best-effort writers
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def echo(
    context: Any,
    topic: str,
    count: int = 0,
    timeout_s: float = 10.0,
    write: Callable[[str], None] = print,
) -> int:
    import rclpy

    node, executor = _node(context, "interaction_segmenter_echo")
    try:
        deadline = time.monotonic() + timeout_s
        types: list[str] = []
        while not types:
            types = dict(node.get_topic_names_and_types()).get(topic, [])
            if types or time.monotonic() > deadline:
                break
            executor.spin_once(timeout_sec=0.1)
        if not types:
            raise TimeoutError(f"{topic}: no publisher seen within {timeout_s:g} s")
        received = 0

        def on_message(message: Any) -> None:
            nonlocal received
            received += 1
            write("---\n" + yaml.safe_dump(to_plain(message), sort_keys=False).rstrip())

        node.create_subscription(
            message_class(types[0]), topic, on_message, _subscription_qos(node, topic)
        )
        while rclpy.ok(context=context) and (count == 0 or received < count):
            executor.spin_once(timeout_sec=0.1)
        return received
    finally:
        executor.shutdown()
        node.destroy_node()
