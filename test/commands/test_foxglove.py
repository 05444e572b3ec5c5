"""`interaction-segmenter foxglove`: a real WebSocket client (the `websockets` package,
Foxglove's protocol `foxglove.sdk.v1`) connects while a replay of a shipped bag publishes; the
channels it is offered carry the ROS 2 schemas, and the CDR it receives decodes (rosbags) to
the bag's own messages; the body transforms follow the poses."""

from __future__ import annotations

import json
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from support.ros_env import isolated_ros_env

from interaction_segmenter.common import paths
from interaction_segmenter.io.typestore import project_typestore

pytestmark = pytest.mark.ros  # joins a DDS graph (a replay and the bridge)

websockets_sync = pytest.importorskip("websockets.sync.client")

BAG = paths.bags_dir() / "glove_s2"
CLI = [sys.executable, "-m", "interaction_segmenter.cli"]
POSE = "/mocap/hand/pose"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _bag_stamps(topic: str) -> set[tuple[int, int]]:
    with AnyReader([Path(BAG)]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return {
            (m.header.stamp.sec, m.header.stamp.nanosec)
            for m in (
                reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections)
            )
        }


def test_a_websocket_client_receives_the_live_graph() -> None:
    env = isolated_ros_env()
    port = _free_port()
    replay = subprocess.Popen(
        [*CLI, "replay", str(BAG), "--loop", "--quiet"], env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    bridge = subprocess.Popen(
        [*CLI, "foxglove", "--port", str(port)], env=env, stdout=subprocess.PIPE, text=True
    )
    try:
        assert bridge.stdout is not None
        assert f"ws://127.0.0.1:{port}" in bridge.stdout.readline()  # listening
        with websockets_sync.connect(
            f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=30
        ) as client:
            channels: dict[str, dict] = {}
            deadline = time.monotonic() + 60
            # Channels are advertised as the bridge discovers the replay's topics.
            while not {POSE, "/foxglove/body_tf"} <= set(channels) and time.monotonic() < deadline:
                message = client.recv(timeout=30)
                if isinstance(message, str) and json.loads(message)["op"] == "advertise":
                    for channel in json.loads(message)["channels"]:
                        channels[channel["topic"]] = channel
            pose, body_tf = channels[POSE], channels["/foxglove/body_tf"]
            assert pose["encoding"] == "cdr" and pose["schemaEncoding"] == "ros2msg"
            assert pose["schemaName"] == "geometry_msgs/msg/PoseStamped"
            assert "geometry_msgs/Pose pose" in pose["schema"]
            client.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": pose["id"]}, {"id": 2, "channelId": body_tf["id"]},
            ]}))  # fmt: skip
            store = project_typestore()
            truth = _bag_stamps(POSE)
            poses, transforms = [], []
            while (len(poses) < 5 or not transforms) and time.monotonic() < deadline:
                frame = client.recv(timeout=30)
                if isinstance(frame, bytes) and frame[0] == 0x01:  # message data
                    subscription, _log_time = struct.unpack_from("<IQ", frame, 1)
                    payload = frame[13:]
                    if subscription == 1:
                        poses.append(
                            store.deserialize_cdr(payload, "geometry_msgs/msg/PoseStamped")
                        )
                    else:
                        transforms.append(payload)
            assert len(poses) >= 5 and transforms
            for message in poses:  # the bag's messages, byte for byte decoded
                assert (message.header.stamp.sec, message.header.stamp.nanosec) in truth
                assert message.header.frame_id == "world"
            # Each transform names the parent frame and one of the bag's bodies as the child.
            bodies = (b"hand", b"cup", b"box")
            for payload in transforms:
                assert b"world" in payload and sum(b in payload for b in bodies) == 1
    finally:
        for process in (bridge, replay):
            process.terminate()
            process.wait(timeout=30)


def test_run_foxglove_starts_the_bridge_beside_the_suite() -> None:
    import argparse

    from interaction_segmenter.commands import run

    def children(*argv: str) -> dict[str, tuple[str, ...]]:
        parser = argparse.ArgumentParser()
        run.configure(parser)
        return {c.name: c.command for c in run.build_children(parser.parse_args(argv))}

    scene = str(paths.bags_dir() / "glove_s2.scene.yaml")
    assert children("--scene", scene, "--foxglove")["foxglove"][-3:] == (
        "foxglove",
        "--port",
        "8765",
    )
    assert children("--scene", scene, "--foxglove", "9001")["foxglove"][-1] == "9001"
    assert "foxglove" not in children("--scene", scene)
