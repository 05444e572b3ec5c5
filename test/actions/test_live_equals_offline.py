"""The action node on a live DDS graph gives what `segment` gives offline on the same bag.

`interaction-segmenter run --scene` starts the node suite (with the action node, since the
scene has a glove) and `replay` plays the shipped glove bag into it, each in its own process
on a test-isolated graph; this process records the node's `action_segments`. After the replay
the node segments the frames still waiting (idle flush) and publishes the final window, which
covers the whole 385-frame bag (window 400). Input QoS reliable (as in the interaction node's
live test), so that a loaded machine drops no glove message. Tolerance: the same frames, and
at least 97 % of them in corresponding layers after the optimal matching of layer ids (the
live run is warm-started window by window, the offline run starts cold: boundary frames may
differ).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.ros_env import isolated_ros_env, joined_context

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.files import load_model
from interaction_segmenter.actions.layers import permutation_accuracy
from interaction_segmenter.actions.recording import features_of_recording
from interaction_segmenter.common import paths
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.scene import load_scene

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BAG = "glove_s2"


def test_live_action_segments_equal_offline(tmp_path: Path) -> None:
    import rclpy
    from interaction_segmenter_msgs.msg import ActionSegmentArray
    from rclpy.executors import SingleThreadedExecutor

    bag = paths.bags_dir() / BAG
    scene_path = paths.bags_dir() / f"{BAG}.scene.yaml"
    scene = load_scene(scene_path)
    recording, _ = read_recording(bag, scene)
    features = features_of_recording(recording, scene)
    offline = clm.segment(load_model(paths.config_path("default_clm_model.json")), features)

    env = isolated_ros_env()
    context = joined_context(env)
    node = rclpy.create_node("action_test_recorder", context=context)
    received: list[ActionSegmentArray] = []
    lock = threading.Lock()

    def keep(msg: ActionSegmentArray) -> None:
        with lock:
            received.append(msg)

    node.create_subscription(ActionSegmentArray, "/action_segments", keep, 50)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    cli = [sys.executable, "-m", "interaction_segmenter.cli"]
    # Reliable input: a replay on one machine then loses nothing, so both sides see every frame.
    params = tmp_path / "params.yaml"
    params.write_text(
        yaml.safe_dump({"action_node": {"ros__parameters": {"reliability": "reliable"}}})
    )
    run = [*cli, "run", "--scene", str(scene_path), "--params-file", str(params)]
    suite = subprocess.Popen(run, env=env)
    try:
        topics = [
            scene.joint_state_topic or "",
            *(scene.topic_of(b) for b in ("hand", "cup", "box")),
        ]
        replay = [*cli, "replay", str(bag), "--wait-for-subscribers", "60", "--quiet"]
        assert subprocess.call([*replay, "--wait-topics", *topics], env=env, timeout=180) == 0
        last_frame = features.n_frames - 1
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            with lock:
                done = bool(received) and received[-1].segments[-1].end_frame == last_frame
            if done:
                break
            time.sleep(0.1)
    finally:
        suite.send_signal(signal.SIGINT)
        try:
            suite.wait(timeout=30)
        except subprocess.TimeoutExpired:
            suite.kill()
        executor.shutdown(timeout_sec=2)
        node.destroy_node()
        context.try_shutdown()

    assert received, "the action node published nothing"
    final = received[-1]
    assert final.segments[-1].end_frame == features.n_frames - 1
    assert final.segments[0].start_frame == 0
    live = np.zeros(features.n_frames, dtype=np.intp)
    for segment in final.segments:
        live[segment.start_frame : segment.end_frame + 1] = segment.layer
        stamp = segment.start.sec + segment.start.nanosec * 1e-9
        assert stamp == pytest.approx(features.times[segment.start_frame], abs=1e-6)
    agreement = permutation_accuracy(
        live, [str(w) for w in offline.winners], offline.result.n_layers
    )
    assert agreement >= 0.97
    # One update every 10 frames; the recorder may still be discovering the node for the first
    # few (they are published before it matched), so only most of them are required.
    assert len(received) >= features.n_frames // 10 // 2
