"""Benchmark: 32 bodies at 120 Hz replayed over DDS into the live interaction node.

The bag is replayed by `interaction-segmenter replay` (its own process) into the node (its own
process) on an isolated localhost graph, with the node's default, best-effort input QoS.
Reported, against the offline frame clock of the same bag as the baseline:
* frames the node published vs frames in the recording (target: none dropped by the node);
* samples lost in transport (best effort) vs samples the node dropped itself;
* latency from the arrival of the sample that completes a frame to the publication of its
  phases (the node's own measurement, /diagnostics): mean, p99 (target <= 10 ms), max;
* the node's CPU use over the replay (from /proc), and per-frame processing time.

Run: ``make bench`` or ``.venv/bin/python -m pytest test/bench/test_bench_live.py -s``
"""

from __future__ import annotations

import os
import subprocess
import threading
import time
from pathlib import Path

import rclpy.executors
from support.bench_data import write_benchmark_bag
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.io.bag_reader import read_tracks
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases.recorder import PhaseRecorder

BODIES = 32
DURATION_S = 30.0
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime + stime


def test_live_node_keeps_up_with_32_bodies(tmp_path: Path) -> None:
    bag, scene_file = write_benchmark_bag(tmp_path / "data", BODIES, DURATION_S)
    scene = load_scene(scene_file)
    tracks, report = read_tracks(bag, scene, warn=False)
    published = sum(c.kept for c in report.bodies.values())

    env = isolated_ros_env()
    command = [VENV_PYTHON, "-m", "interaction_segmenter.phases.node", "--ros-args"]
    command += ["-p", f"scene_file:={scene_file}", "-p", "diagnostics_period:=1.0"]
    node = subprocess.Popen(command, env=env)
    context = joined_context(env)
    recorder = PhaseRecorder("bench_recorder", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    threading.Thread(target=executor.spin, daemon=True).start()
    try:
        topics = [scene.topic_of(b) for b in scene.bodies]
        replay = [VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay", str(bag)]
        replay += ["--wait-for-subscribers", "60", "--wait-topics", *topics]
        player = subprocess.Popen(
            replay, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        while not recorder.phases and player.poll() is None:
            time.sleep(0.01)
        cpu_start, wall_start = cpu_seconds(node.pid), time.monotonic()
        output = player.communicate(timeout=DURATION_S * 4 + 120)[0]
        cpu_used, wall = cpu_seconds(node.pid) - cpu_start, time.monotonic() - wall_start
        time.sleep(2.5)  # the last diagnostics report
        assert node.poll() is None, "the node died"
        status = recorder.health
        assert status, "no /diagnostics report from the node"
    finally:
        executor.shutdown(timeout_sec=2)
        context.try_shutdown()
        node.terminate()
        node.wait(timeout=20)

    emitted = int(status["frames"])
    accepted = int(status["samples_accepted"])
    print(f"\nreplay: {output.strip().splitlines()[-1]}")
    print(f"frames in the recording (offline clock)   {tracks.n_frames}")
    print(
        f"frames published by the node              {emitted} "
        f"({tracks.n_frames - emitted} not emitted; the last ~0.1 s wait for completion)"
    )
    print(f"frames released by max_frame_skew         {status['frames_emitted_by_skew']}")
    print(
        f"samples in the bag / accepted by the node {published} / {accepted} "
        f"(lost in transport: {published - accepted - int(status['samples_late'])})"
    )
    print(f"samples late (frame already out)          {status['samples_late']}")
    print(
        f"latency ms: mean {status['latency_ms_mean']}, p99 {status['latency_ms_p99']}, "
        f"max {status['latency_ms_max']}  (target p99 <= 10)"
    )
    print(
        f"processing ms per frame: mean {status['processing_ms_mean']}, "
        f"p99 {status['processing_ms_p99']}"
    )
    print(f"node CPU: {cpu_used:.1f} s over {wall:.1f} s = {100 * cpu_used / wall:.0f} % of a core")
    assert emitted > 0
