"""Glove features and labels from the simulator (ground truth) for the action tests."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from interaction_segmenter.actions.features import ActionFeatures, compute_features
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.sim.glove import (
    GLOVE_STYLES,
    HAND,
    JOINT_STATE_TOPIC,
    SimulatedGlove,
    simulate_glove,
)

JOINT_STATE = "sensor_msgs/msg/JointState"


def features_of(sim: SimulatedGlove) -> ActionFeatures:
    joints = sim.streams[JOINT_STATE_TOPIC]
    objects = [b for b in sim.scene.objects if b != HAND]
    bodies = [HAND, *objects]
    return compute_features(
        joints.stamps,
        joints.values,
        [sim.samples[b].stamps for b in bodies],
        [sim.samples[b].positions for b in bodies],
        objects,
    )


def labelled(seed: int, style: str) -> tuple[ActionFeatures, list[str]]:
    sim = simulate_glove(seed, GLOVE_STYLES[style])
    return features_of(sim), list(sim.frame_labels)


def rewrite_joint_states(
    source: Path, target: Path, edit: Callable[[int, Any], Any | None]
) -> Path:
    """A copy of a glove bag whose k-th JointState message is ``edit(k, message)`` (None drops
    it); every other message is copied as it is, in the same order and receive time."""
    return rewrite_messages(source, target, lambda c: c.msgtype == JOINT_STATE, edit)


def rewrite_messages(
    source: Path,
    target: Path,
    chosen: Callable[[Any], bool],
    edit: Callable[[int, Any], Any | None],
) -> Path:
    """A copy of a bag whose k-th message on the connections ``chosen(connection)`` picks is
    ``edit(k, message)`` (None drops it); every other message is copied as it is, in the same
    order and receive time."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    store = project_typestore()
    with (
        Reader(source) as reader,
        Writer(target, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP) as writer,
    ):
        out = {
            c.topic: writer.add_connection(c.topic, c.msgtype, typestore=store)
            for c in reader.connections
        }
        k = 0
        for connection, receive_ns, raw in reader.messages():
            if chosen(connection):
                message = edit(k, store.deserialize_cdr(raw, connection.msgtype))
                k += 1
                if message is None:
                    continue
                raw = bytes(store.serialize_cdr(message, connection.msgtype))
            writer.write(out[connection.topic], receive_ns, raw)
    return target


def bag_messages(bag: Path) -> list[tuple[str, int, Any]]:
    """(topic, receive ns, decoded message) of every message in bag order."""
    from rosbags.rosbag2 import Reader

    store = project_typestore()
    with Reader(bag) as reader:
        return [
            (c.topic, t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages()
        ]
