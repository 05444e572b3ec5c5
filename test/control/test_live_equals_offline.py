"""A held-out demonstration replayed through `run --controller` (real processes, DDS, sim time)
switches segments where the offline segmentation of that demonstration puts them.

The live side: `interaction-segmenter run --scene S --bag B --controller C --stop-after-replay`
(the controller node and the replay in their own processes); this process records `stiffness`.
The offline side: `control.runtime.segment_new_demo` on the same bag (banded DTW of the whole
demonstration to the reference). Stated tolerance: 0.25 s (the online tracker decides causally,
from the samples up to now; the offline alignment sees the whole demonstration).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from interaction_segmenter_msgs.msg import CartesianStiffness
from rclpy.qos import QoSProfile, ReliabilityPolicy
from support.kinesthetic_live import learned_setup
from support.ros_env import isolated_ros_env, joined_context

from interaction_segmenter.control.node_settings import NODE_NAME
from interaction_segmenter.control.recording import demo_from_recording
from interaction_segmenter.control.runtime import segment_new_demo
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.ros.graph import BackgroundSpinner

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TOLERANCE_S = 0.25


def test_live_segment_switches_equal_the_offline_segmentation(tmp_path: Path) -> None:
    setup = learned_setup(tmp_path, seed=41)
    recording, _ = read_recording(setup.held_out_bag, setup.sim.scene, warn=False)
    offline = [s.t_end for s in segment_new_demo(setup.model, demo_from_recording(recording, "b"))]
    offline = offline[:-1]
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({NODE_NAME: {"ros__parameters": {"reliability": "reliable"}}}))

    env = isolated_ros_env()
    context = joined_context(env)
    import rclpy

    recorder = rclpy.create_node("stiffness_recorder", context=context)
    received: list[CartesianStiffness] = []
    recorder.create_subscription(
        CartesianStiffness,
        "/stiffness",
        received.append,
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
    )
    spinner = BackgroundSpinner(recorder, context)
    command = [
        sys.executable,
        "-m",
        "interaction_segmenter.cli",
        "run",
        "--scene",
        str(setup.scene_file),
        "--bag",
        str(setup.held_out_bag),
        "--controller",
        str(setup.controller_file),
        "--params-file",
        str(params),
        "--stop-after-replay",
    ]
    try:
        deadline = time.monotonic() + 120
        suite = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        output, _ = suite.communicate(timeout=max(1.0, deadline - time.monotonic()))
        assert suite.returncode == 0, output.decode()
        time.sleep(0.3)
    finally:
        spinner.stop()
        context.try_shutdown()

    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in received])
    segments = np.array([m.segment_index for m in received])
    live = stamps > 0.0  # before the replay's first /clock the node's time is 0
    stamps, segments = stamps[live], segments[live]
    assert (np.diff(segments) >= 0).all()
    switches = stamps[1:][np.diff(segments) > 0]
    assert len(switches) == len(offline) == len(setup.held_out.boundaries)
    assert np.abs(switches - np.asarray(offline)).max() <= TOLERANCE_S
    print(
        f"\nlive switches {np.round(switches, 3)}, offline {np.round(offline, 3)}, "
        f"truth {np.round(setup.held_out.boundaries, 3)}"
    )
