"""Soak test (`make soak`, not in `make test`): the live suite for a long run with faults.

32 bodies at 120 Hz go through `interaction-segmenter run --bag B --loop` (the interaction node
and the bag player in their own processes, an isolated localhost graph) for --minutes (default
15). The bag carries injected faults: poses stamped a day ahead (outliers), NaN poses, bytes
that are not a PoseStamped, and a jump of the header stamps 30 s back in the middle (a new
segment every pass; --loop also sends /clock back at every pass). Half-way the bag player is
killed (SIGKILL) and a new replay is started by hand.

Printed, from the node's /diagnostics and /proc:
* RSS of the node after warm-up (the first 20 %) and at the end: growth (target < 5 %);
* the longest pose callback (target <= 50 ms) and latency percentiles;
* frames published vs frames expected from the replayed time, and samples dropped per cause
  vs the injected faults (target: nothing lost but the injected ones);
* the health levels seen over time (OK while data flows; ERROR while the player is dead).

Run: `make soak`, or `.venv/bin/python test/bench/soak.py --minutes 2` for a short one.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

from rosbags.rosbag2 import Reader, Writer

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from support.bench_data import write_benchmark_bag
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.recorder import PhaseRecorder
from interaction_segmenter.ros.graph import BackgroundSpinner

BODIES = 32
BAG_SECONDS = 60.0
FAULT_EVERY = 5000  # one injected fault per this many pose messages, cycling through kinds
POSE = "geometry_msgs/msg/PoseStamped"


def faulty_bag(folder: Path) -> tuple[Path, Path, Counter[str]]:
    clean, scene_file = write_benchmark_bag(folder / "data", BODIES, BAG_SECONDS)
    store = project_typestore()
    out = folder / "faulty"
    injected: Counter[str] = Counter()
    kinds = ("outlier", "nan", "garbage")
    with Reader(clean) as reader, Writer(out, version=9) as writer:
        middle = (reader.start_time + reader.end_time) // 2
        connections = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
            for c in reader.connections
        }
        for index, (connection, ns, data) in enumerate(reader.messages()):
            message = store.deserialize_cdr(data, POSE)
            if ns > middle:
                message.header.stamp.sec -= 30  # the stamp jump: a new segment every pass
            if index % FAULT_EVERY == FAULT_EVERY - 1:
                kind = kinds[(index // FAULT_EVERY) % len(kinds)]
                injected[kind] += 1
                if kind == "outlier":
                    message.header.stamp.sec += 86400
                elif kind == "nan":
                    message.pose.position.x = float("nan")
                else:
                    writer.write(connections[connection.id], ns, b"\x00\x01\x00\x00garbage")
                    continue
            writer.write(connections[connection.id], ns, bytes(store.serialize_cdr(message, POSE)))
    return out, scene_file, injected


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--folder", type=Path, default=Path("/tmp") / f"soak_{os.getpid()}")
    args = parser.parse_args()
    bag, scene_file, injected = faulty_bag(args.folder)
    print(
        f"bag {bag}: {BODIES} bodies at 120 Hz, {BAG_SECONDS:g} s a pass; injected per pass: "
        f"{dict(injected)}, one stamp jump of -30 s",
        flush=True,
    )
    env = isolated_ros_env()
    node_command = [VENV_PYTHON, "-m", "interaction_segmenter.phases.node", "--ros-args"]
    node_command += ["-p", f"scene_file:={scene_file}", "-p", "use_sim_time:=true"]
    node = subprocess.Popen(node_command, env=env, stdout=subprocess.DEVNULL)
    replay_command = [VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay", str(bag)]
    replay_command += ["--loop", "--quiet", "--wait-for-subscribers", "30"]
    player = subprocess.Popen(replay_command, env=env, stdout=subprocess.DEVNULL)
    context = joined_context(env)
    recorder = PhaseRecorder("soak_recorder", context=context)
    spinner = BackgroundSpinner(recorder, context)
    duration = args.minutes * 60
    started = time.monotonic()
    levels: list[tuple[float, str]] = []
    rss: list[tuple[float, float]] = []
    killed_at = restarted = None
    try:
        while time.monotonic() - started < duration:
            time.sleep(5.0)
            elapsed = time.monotonic() - started
            if node.poll() is not None:
                raise SystemExit(f"the node died (exit {node.returncode}) after {elapsed:.0f} s")
            rss.append((elapsed, rss_mb(node.pid)))
            if recorder.health:
                levels.append((elapsed, recorder.health_level))
            if killed_at is None and elapsed > duration / 2:
                player.kill()  # SIGKILL: the node's input stops without a goodbye
                player.wait()
                killed_at = elapsed
            elif killed_at is not None and restarted is None and elapsed > killed_at + 10:
                player = subprocess.Popen(replay_command, env=env, stdout=subprocess.DEVNULL)
                restarted = elapsed
        final = dict(recorder.health)
    finally:
        player.send_signal(signal.SIGINT)
        player.wait(timeout=30)
        node.send_signal(signal.SIGINT)
        node.wait(timeout=60)
        spinner.stop()
        context.try_shutdown()
    warm = [m for t, m in rss if t >= 0.2 * duration]
    growth = 100 * (warm[-1] - warm[0]) / warm[0] if len(warm) > 1 else float("nan")
    print(
        f"RSS after warm-up {warm[0]:.1f} MB, at the end {warm[-1]:.1f} MB: "
        f"{growth:+.2f} % (target < 5 %)"
    )
    print(
        f"longest pose callback {final.get('callback_ms_max')} ms (target <= 50); latency ms "
        f"p99 {final.get('latency_ms_p99')} max {final.get('latency_ms_max')}"
    )
    passes = duration / BAG_SECONDS
    print(
        f"frames published {final.get('frames')} over ~{passes:.1f} passes "
        f"(~{int(BAG_SECONDS * 120 * passes)} replayed, less the player's 10 s outage)"
    )
    print(
        "dropped: "
        + ", ".join(
            f"{k} {final.get(k)}"
            for k in (
                "samples_outlier_stamp",
                "samples_invalid",
                "samples_undecodable",
                "samples_out_of_order",
                "callback_errors",
                "time_jumps",
                "resets_on_time_jump",
            )
        )
    )
    print(
        f"injected per pass: {dict(injected)}; player killed at {killed_at} s, "
        f"replay restarted at {restarted} s"
    )
    print("health over time: " + " ".join(f"{t:.0f}s:{level}" for t, level in levels))
    return 0


if __name__ == "__main__":
    sys.exit(main())
