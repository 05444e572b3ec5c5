"""Benchmark of what ships: the live interaction node as `make demo` / `run --scene` start it.

Each case replays a bag (`interaction-segmenter replay`, its own process) into the node suite
(`interaction-segmenter run --scene`, the shipped config/interaction_node.yaml: every output,
transitions, diagnostics, the stamp gate, /tf_static) on an isolated localhost graph:
* the shipped demo bag (10 bodies, 30 pairs, 120 Hz) at replay rates 1, 2 and 4;
* a synthetic recording of 32 bodies (481 pairs) at 120 Hz and at 240 Hz (7 680 msg/s);
each with the second core idle and with a CPU-bound process the benchmark starts on it, and
each for this tree and for a baseline tree (a `git worktree` of LIVE_BENCH_BASELINE, default
`main`) in the same run, alternating. Per case it prints: pose samples accepted / sent (the
bag's count), frames published / expected (the offline frame clock of the bag), the node's
in-node latency p50 / p99 (from the arrival of the sample that completes a frame to its
publication), sample-to-publication p99 (from the publisher's send time; this tree only), and
the node's CPU share over the replay (from /proc).

Run: ``make bench`` or ``.venv/bin/python -m pytest test/bench/test_bench_live.py -s``.
LIVE_BENCH_CASES=demo:1,b32:240 picks cases; LIVE_BENCH_LOAD=idle|busy one load;
LIVE_BENCH_BASELINE=none skips the baseline. Figures on a shared machine are skewed by its
load: compare the two trees' rows of the same case.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from support.bench_data import write_benchmark_bag
from support.live_bench import run_case
from support.ros_env import REPO

from interaction_segmenter.commands.demo import demo_bag, pose_samples_in
from interaction_segmenter.commands.run import scene_topics
from interaction_segmenter.io.bag_reader import read_tracks
from interaction_segmenter.io.scene import load_scene

DURATION_S = 20.0  # of the synthetic recordings
CASES = ("demo:1", "demo:2", "demo:4", "b32:120", "b32:240")


def selected_cases() -> list[str]:
    chosen = os.environ.get("LIVE_BENCH_CASES")
    return chosen.split(",") if chosen else list(CASES)


def loads() -> list[bool]:
    load = os.environ.get("LIVE_BENCH_LOAD")
    return [load == "busy"] if load else [False, True]


@pytest.fixture(scope="module")
def trees(tmp_path_factory: pytest.TempPathFactory):
    ref = os.environ.get("LIVE_BENCH_BASELINE", "main")
    if ref == "none":
        yield {"this": REPO}
        return
    base = tmp_path_factory.mktemp("baseline") / "tree"
    subprocess.run(
        ["git", "-C", str(REPO), "worktree", "add", "--detach", str(base), ref], check=True
    )
    try:
        yield {"this": REPO, ref: base}
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(base)])


def case_data(case: str, folder: Path) -> tuple[Path, Path, float]:
    """(bag, scene file, replay rate) of a case."""
    kind, value = case.split(":")
    if kind == "demo":
        bag = demo_bag()
        return bag, bag.with_name(f"{bag.name}.scene.yaml"), float(value)
    bag, scene = write_benchmark_bag(folder / case.replace(":", "_"), 32, DURATION_S, float(value))
    return bag, scene, 1.0


def test_live_node_benchmark(trees, tmp_path: Path) -> None:
    rows = []
    for case in selected_cases():
        bag, scene_file, rate = case_data(case, tmp_path)
        scene = load_scene(scene_file)
        topics = scene_topics(scene)
        sent = pose_samples_in(bag, scene_file)
        expected = read_tracks(bag, scene, warn=False)[0].n_frames
        for busy in loads():
            for name, tree in trees.items():
                result = run_case(tree, bag, scene_file, topics, rate, busy)
                accepted = int(result.value("samples_accepted"))
                rows.append(
                    f"{case:8s} {'busy' if busy else 'idle':4s} {name[:10]:10s} "
                    f"{accepted:7d}/{sent:<7d} {100 * accepted / sent:6.1f} % "
                    f"{result.published:6d}/{expected:<6d} "
                    f"{result.value('latency_ms_p50'):>8s} {result.value('latency_ms_p99'):>9s} "
                    f"{result.value('sample_to_publication_ms_p99'):>9s} "
                    f"{100 * result.cpu_share:5.0f} %  shed {result.value('frames_shed')}"
                )
                print(rows[-1], flush=True)
                assert result.published > 0
    header = (
        f"{'case':8s} {'core':4s} {'tree':10s} {'accepted/sent':>15s} {'':8s} "
        f"{'frames pub/exp':>13s} {'p50 ms':>8s} {'p99 ms':>9s} {'s2p p99':>9s} {'CPU':>6s}"
    )
    print("\n" + "\n".join([header, *rows]))


def test_input_path_cost_per_message() -> None:
    """Where a pose message's time goes on the way into the node, in one process: rclpy's take
    and dispatch (one executor round per message, as rclpy delivers them), its deserialiser,
    the project's CDR decoder, and the node's way: one executor round, then every waiting
    message taken straight from the subscriptions. 10 topics x 300 queued messages, best of
    3 per path."""
    import time

    import rclpy.executors
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from support.ros_env import isolated_ros_env, joined_context

    from interaction_segmenter.io.cdr import decode_pose_stamped

    context = joined_context(isolated_ros_env())
    node = rclpy.create_node("input_cost", context=context)
    topics, queued = 10, 300
    qos = QoSProfile(depth=queued, reliability=ReliabilityPolicy.RELIABLE)
    message = PoseStamped()
    message.header.frame_id = "world"
    message.pose.orientation.w = 1.0
    count = [0]
    subscriptions: list = []

    def plain(raw, info):
        count[0] += 1

    def decoded(raw, info):
        count[0] += 1
        decode_pose_stamped(raw)

    def deserialized(raw, info):
        count[0] += 1
        deserialize_message(raw, PoseStamped)

    def drained(raw, info):
        count[0] += 1
        for subscription in subscriptions:
            with subscription.handle:
                while subscription.handle.take_message(subscription.msg_type, True) is not None:
                    count[0] += 1

    figures = {}
    for run, (name, callback) in enumerate(
        [
            ("rclpy take + dispatch (raw)", plain),
            ("  + io.cdr decode", decoded),
            ("  + rclpy deserialize", deserialized),
            ("one round, then direct takes", drained),
        ]
    ):
        subscriptions[:] = [
            node.create_subscription(PoseStamped, f"/cost{run}/t{b}", callback, qos, raw=True)
            for b in range(topics)
        ]
        publishers = [
            node.create_publisher(PoseStamped, f"/cost{run}/t{b}", qos) for b in range(topics)
        ]
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        while any(p.get_subscription_count() == 0 for p in publishers):
            executor.spin_once(timeout_sec=0.01)
        best = []
        for _ in range(3):
            count[0] = 0
            for _ in range(queued):
                for publisher in publishers:
                    publisher.publish(message)
            start = time.perf_counter()
            while count[0] < topics * queued:
                executor.spin_once(timeout_sec=1.0)
            best.append((time.perf_counter() - start) / (topics * queued) * 1e6)
        figures[name] = min(best)
        for s in subscriptions:
            node.destroy_subscription(s)
        for p in publishers:
            node.destroy_publisher(p)
        executor.remove_node(node)
        executor.shutdown()
        runs = ", ".join(f"{b:.1f}" for b in best)
        print(f"{name:32s} {min(best):7.1f} us per message (runs {runs})")
    node.destroy_node()
    context.try_shutdown()
    assert all(value > 0 for value in figures.values())
