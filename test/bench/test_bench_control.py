"""Benchmarks of method 3 (variance criterion, controller node). Each prints its figures and
their ratio to a baseline measured in the same run.

* `learn-controller` on 12 demonstrations x 30 s at 100 Hz (target <= 10 s); baseline: reading
  the 12 bags alone;
* the DTW implementations on the same features and band: dtaidistance (C), tslearn (numba) and
  the project's numpy version (the baseline);
* the controller node's update (ControllerRuntime.update, in process; target <= 2 ms); baseline:
  one squared-distance pass over the reference features;
* wrench-arrival-to-stiffness latency over DDS (node in its own process; target p99 <= 5 ms):
  round trip wrench -> node -> stiffness, against the round trip through a plain relay node.

Run: ``make bench`` or ``.venv/bin/python -m pytest test/bench/test_bench_control.py -s``
(tslearn is installed by ``make bench`` only: it is a baseline, not a dependency).
"""

from __future__ import annotations

import itertools
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
import rclpy.executors
from geometry_msgs.msg import PoseStamped, WrenchStamped
from interaction_segmenter_msgs.msg import CartesianStiffness
from rclpy.qos import QoSProfile, ReliabilityPolicy
from support.kinesthetic_live import learned_setup
from support.kinesthetic_scoring import demo_input
from support.ros_env import REPO, VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.cli import main
from interaction_segmenter.control.demo import resample_demo
from interaction_segmenter.control.dtw import dtw_path, dtw_path_numpy
from interaction_segmenter.control.learn import AlignmentFeatures, frame_velocity, raw_features
from interaction_segmenter.control.runtime import ControllerRuntime
from interaction_segmenter.control.tracker import Limits
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.sim.bags import write_kinesthetic
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic

LIMITS = Limits((50.0, 5.0), (1500.0, 60.0), (2000.0, 100.0), (300.0, 20.0))


def test_learn_controller_12_demos_of_30_s(tmp_path: Path) -> None:
    sim = simulate_kinesthetic(77, kinesthetic_style("grating", time_scale=3.0))
    files = write_kinesthetic(sim, tmp_path, "long")
    durations = [d.duration for d in sim.demonstrations]
    scene = load_scene(files[0].scene)
    start = time.perf_counter()
    for f in files:
        read_recording(f.bag, scene, warn=False)
    read_s = time.perf_counter() - start
    args = ["learn-controller", "--scene", str(files[0].scene)]
    for f in files:
        args += ["--bag", str(f.bag)]
    timings = {}
    for label, extra in (("without plots", ["--no-plots"]), ("with plots", [])):
        start = time.perf_counter()
        assert main([*args, "--out", str(tmp_path / label.replace(" ", "_")), *extra]) == 0
        timings[label] = time.perf_counter() - start
    print(
        f"\nlearn-controller, {len(files)} demos of {min(durations):.1f}-{max(durations):.1f} s "
        f"(poses 100 Hz, wrench ~200 Hz): baseline reading the bags {read_s:.2f} s"
    )
    for label, seconds in timings.items():
        print(f"  {label}: {seconds:.2f} s = {seconds / read_s:.1f} x reading (target <= 10 s)")
    assert timings["without plots"] <= 10.0


def _features_pair() -> tuple[np.ndarray, np.ndarray]:
    sim = simulate_kinesthetic(78, kinesthetic_style("grating", time_scale=3.0, n_demonstrations=2))
    frames = [resample_demo(demo_input(d), 50.0) for d in sim.demonstrations]
    raw = [
        raw_features(f.ee_positions, frame_velocity(f), f.force, f.objects, sim.objects)
        for f in frames
    ]
    pooled = np.concatenate(raw)
    features = AlignmentFeatures(sim.objects, pooled.mean(axis=0), pooled.std(axis=0))
    return features(frames[0]), features(frames[1])


def test_dtw_implementations_compared() -> None:
    from tslearn.metrics import dtw_path as tslearn_path

    a, b = _features_pair()
    window = round(0.15 * len(a))
    start = time.perf_counter()
    tslearn_path(a[:50], b[:50], global_constraint="sakoe_chiba", sakoe_chiba_radius=10)
    compile_s = time.perf_counter() - start
    runs = {}
    for name, run in (
        ("numpy (own, baseline)", lambda: dtw_path_numpy(a, b, window)[0]),
        ("dtaidistance (C)", lambda: dtw_path(a, b, window)[0]),
        (
            "tslearn (numba)",
            lambda: (
                tslearn_path(a, b, global_constraint="sakoe_chiba", sakoe_chiba_radius=window)[1]
                ** 2
            ),
        ),
    ):
        times = []
        for _ in range(3):
            start = time.perf_counter()
            cost = run()
            times.append(time.perf_counter() - start)
        runs[name] = (min(times), cost)
    base = runs["numpy (own, baseline)"][0]
    print(f"\nDTW with path, {len(a)} x {len(b)} frames x {a.shape[1]} features, band {window}:")
    for name, (seconds, cost) in runs.items():
        print(
            f"  {name:24} {seconds * 1e3:8.1f} ms  = {seconds / base:6.3f} x numpy  cost {cost:.3f}"
        )
    print(
        f"  (tslearn's first call, numba compilation: {compile_s:.1f} s; its band is a radius "
        "around the rescaled diagonal, so its cost may differ a little)"
    )
    assert runs["dtaidistance (C)"][1] == runs["numpy (own, baseline)"][1] or np.isclose(
        runs["dtaidistance (C)"][1], runs["numpy (own, baseline)"][1]
    )


def test_controller_node_update_time(tmp_path: Path) -> None:
    setup = learned_setup(tmp_path)
    demo = demo_input(setup.held_out)
    runtime = ControllerRuntime(setup.model, LIMITS, 0.2)
    events = [(t, 0, i) for i, t in enumerate(demo.end_effector.stamps)]
    events += [(t, 1, i) for i, t in enumerate(demo.wrench.stamps)]
    for name, stream in demo.objects.items():
        events += [(t, 2, (name, i)) for i, t in enumerate(stream.stamps)]
    events.sort(key=lambda e: e[0])
    stepping, holding = [], []
    for t, kind, i in events:
        if kind == 0:
            # the tracker steps on end-effector samples: a pose that stepped it, plus an update
            steps_before = runtime.last_step_time
            start = time.perf_counter()
            runtime.on_end_effector(
                t, demo.end_effector.positions[i], demo.end_effector.quaternions[i], t
            )
            if runtime.last_step_time != steps_before:
                runtime.update(t)
                stepping.append(time.perf_counter() - start)
        elif kind == 2:
            name, j = i
            runtime.on_object(name, t, demo.objects[name].positions[j])
        elif runtime.on_wrench(t, demo.wrench.values[i]):
            start = time.perf_counter()
            runtime.update(t)
            holding.append(time.perf_counter() - start)
    reference = setup.model.reference_features
    row = reference[len(reference) // 2]
    start = time.perf_counter()
    for _ in range(1000):
        ((reference - row) ** 2).sum(axis=1)
    kernel = (time.perf_counter() - start) / 1000
    s = np.asarray(stepping) * 1e3
    h = np.asarray(holding) * 1e3
    print(
        f"\ncontroller node update ({len(reference)} reference frames): with a tracker step "
        f"p50 {np.percentile(s, 50):.3f} ms, p99 {np.percentile(s, 99):.3f} ms, max "
        f"{s.max():.3f} ms; without p50 {np.percentile(h, 50):.3f} ms (target <= 2 ms)"
    )
    print(
        f"  baseline, one squared-distance pass over the reference: {kernel * 1e3:.4f} ms; "
        f"update p50 = {np.percentile(s, 50) / (kernel * 1e3):.1f} x that"
    )
    print(f"  (load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    assert np.percentile(s, 50) <= 2.0


def test_wrench_to_stiffness_latency_over_dds(tmp_path: Path) -> None:
    setup = learned_setup(tmp_path)
    demo = demo_input(setup.held_out)
    env = isolated_ros_env()
    command = [VENV_PYTHON, "-m", "interaction_segmenter.control.node", "--ros-args"]
    command += [
        "-p",
        f"controller_file:={setup.controller_file}",
        "-p",
        f"scene_file:={setup.scene_file}",
        "-p",
        "reliability:=reliable",
        "-p",
        "rate_hz:=100.0",
    ]
    node = subprocess.Popen(command, env=env)
    relay = subprocess.Popen(
        [VENV_PYTHON, "-m", "support.wrench_relay"], env=env, cwd=REPO / "test"
    )
    context = joined_context(env)
    peer = rclpy.create_node("latency_peer", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    arrivals: list[tuple[float, int]] = []
    relayed: list[float] = []
    peer.create_subscription(
        CartesianStiffness,
        "/stiffness",
        lambda m: arrivals.append((time.perf_counter(), m.segment_index)),
        qos,
    )
    peer.create_subscription(
        WrenchStamped, "/relay/out", lambda m: relayed.append(time.perf_counter()), qos
    )
    scene = setup.sim.scene
    wrench_pub = peer.create_publisher(WrenchStamped, scene.wrench_topic, qos)
    relay_pub = peer.create_publisher(WrenchStamped, "/relay/in", qos)
    pose_pubs = {
        b: peer.create_publisher(PoseStamped, scene.topic_of(b), qos)
        for b in ("ee", *setup.sim.objects)
    }
    executor.add_node(peer)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 30
        while (
            wrench_pub.get_subscription_count() == 0
            or relay_pub.get_subscription_count() == 0
            or not arrivals
        ):
            assert time.monotonic() < deadline
            time.sleep(0.1)
        time.sleep(1.0)
        # Drive the node with the demo at 100 Hz: poses first, then the wrench that triggers.
        n = min(len(demo.wrench.stamps), 800)
        wrench_times = demo.wrench.stamps[:n:2]
        sent: list[float] = []
        for k, t in enumerate(wrench_times):
            for body, stream in (("ee", demo.end_effector), *demo.objects.items()):
                j = min(np.searchsorted(stream.stamps, t), len(stream.stamps) - 1)
                pose = PoseStamped()
                p, q = stream.positions[j], stream.quaternions[j]
                pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p)
                o = pose.pose.orientation
                o.x, o.y, o.z, o.w = map(float, q)
                pose_pubs[body].publish(pose)
            w = WrenchStamped()
            v = demo.wrench.values[2 * k]
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = map(float, v[:3])
            w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = map(float, v[3:])
            sent.append(time.perf_counter())
            wrench_pub.publish(w)
            time.sleep(0.01)
        time.sleep(0.5)
        # Baseline: the same message pattern through a plain relay.
        relay_sent = []
        for _ in range(300):
            relay_sent.append(time.perf_counter())
            relay_pub.publish(WrenchStamped())
            time.sleep(0.01)
        time.sleep(0.5)
    finally:
        executor.shutdown(timeout_sec=2)
        context.try_shutdown()
        node.terminate()
        relay.terminate()
        node.wait(timeout=20)
        relay.wait(timeout=20)
    # Each wrench (after the bias warm-up) triggers one setpoint: the first arrival after it.
    times = np.array([a for a, _ in arrivals])
    latencies = []
    warm_up = 40  # the node estimates the wrench bias over its first 0.3 s (stale until then)
    for s, next_send in itertools.pairwise(sent[warm_up:]):
        after = times[(times > s) & (times < next_send)]
        if len(after):
            latencies.append(after[0] - s)
    baseline = np.asarray(relayed[: len(relay_sent)]) - np.asarray(relay_sent[: len(relayed)])
    lat = np.asarray(latencies) * 1e3
    base = baseline * 1e3
    print(
        f"\nwrench -> controller_node -> stiffness round trip over DDS ({len(lat)} setpoints "
        f"of {len(sent) - warm_up - 1} wrenches): p50 {np.percentile(lat, 50):.2f} ms, p99 "
        f"{np.percentile(lat, 99):.2f} ms, max {lat.max():.2f} ms (target p99 <= 5 ms)"
    )
    print(
        f"  baseline, the same round trip through a plain relay: p50 "
        f"{np.percentile(base, 50):.2f} ms, p99 {np.percentile(base, 99):.2f} ms; node p99 = "
        f"{np.percentile(lat, 99) / np.percentile(base, 99):.1f} x relay p99"
    )
    assert len(lat) >= 0.9 * (len(sent) - warm_up - 1)
