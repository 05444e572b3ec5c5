"""The live controller node on a real DDS graph (node in its own process): a held-out
demonstration drives it; the fzi bridge sets the parameters of a stand-in compliance controller;
clamps, rate limits and the stale-input fallback hold.

The demonstration is sent with the end effector's orientation turned 90 degrees about z (the
compliance frame, the end effector, is then rotated 90 degrees about z from the grater and the
world, tool down; the wrench is turned with it so the force in the world is unchanged): the
stand-in must receive diag(R K R^T), x and y exchanged, exactly. During the force segment a
10 cm, 30 ms pose glitch is injected: the segment sequence must stay the same (issue 25,
row 2)."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import rclpy.executors
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from interaction_segmenter_msgs.msg import CartesianStiffness
from rclpy.qos import QoSProfile, ReliabilityPolicy
from scipy.spatial.transform import Rotation
from support.kinesthetic_live import StandInCompliance, learned_setup
from support.kinesthetic_scoring import demo_input
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.control.node_settings import FZI_PARAMETERS
from interaction_segmenter.control.runtime import segment_new_demo

pytestmark = pytest.mark.ros

SPEED = 1.0  # as recorded (the velocity features are in m/s)
K_MIN, K_MAX, RATE_T, RATE_R = 100.0, 1200.0, 1500.0, 80.0
SAFE_T, SAFE_R = 300.0, 20.0
BRIDGE_HZ = 5.0
# The end effector as sent: tool down (180 deg about x, as simulated, without its rocking),
# then 90 deg about z: exactly axis-aligned with the (level) objects and the world.
SENT = Rotation.from_euler("xz", [180, 90], degrees=True)
GLITCH_M, GLITCH_S = 0.10, 0.03
MAX_FORCE = 20.0  # rated target force


def test_node_follows_a_demo_bridges_to_fzi_and_falls_back_when_stale(tmp_path: Path) -> None:
    setup = learned_setup(tmp_path)
    demo = demo_input(setup.held_out)
    offline = [s.t_end for s in segment_new_demo(setup.model, demo)[:-1]]
    env = isolated_ros_env()
    command = [VENV_PYTHON, "-m", "interaction_segmenter.control.node", "--ros-args"]
    for name, value in {
        "controller_file": setup.controller_file,
        "scene_file": setup.scene_file,
        "reliability": "reliable",
        "bridge": "fzi",
        "fzi_controller": "/stand_in_compliance",
        "bridge_rate_hz": BRIDGE_HZ,
        "k_min_translation": K_MIN,
        "k_max_translation": K_MAX,
        "max_rate_translation": RATE_T,
        "max_rate_rotation": RATE_R,
        "safe_stiffness_translation": SAFE_T,
        "safe_stiffness_rotation": SAFE_R,
        "diagnostics_period": 0.3,
        "wrench_frame_id": "ft_sensor",
        # nothing lost to a stalled node on a loaded machine: it lags instead, and the test
        # waits for it
        "reliable_queue_depth": 5000,
        "max_target_force_n": MAX_FORCE,
    }.items():
        command += ["-p", f"{name}:={value}"]
    node = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    context = joined_context(env)
    stand_in = StandInCompliance("stand_in_compliance", context=context)
    peer = rclpy.create_node("controller_test_peer", context=context)
    executor = rclpy.executors.MultiThreadedExecutor(context=context)
    try:
        received: list[tuple[float, CartesianStiffness]] = []
        diagnostics: list[DiagnosticArray] = []
        reliable = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
        peer.create_subscription(
            CartesianStiffness,
            "/stiffness",
            lambda m: received.append((time.monotonic(), m)),
            reliable,
        )
        peer.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, 10)
        scene = setup.sim.scene
        poses = {
            body: peer.create_publisher(PoseStamped, scene.topic_of(body), reliable)
            for body in ("ee", *setup.sim.objects)
        }
        wrench_pub = peer.create_publisher(WrenchStamped, scene.wrench_topic, reliable)
        for n in (stand_in, peer):
            executor.add_node(n)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        deadline = time.monotonic() + 30
        while wrench_pub.get_subscription_count() == 0 or not received:
            assert time.monotonic() < deadline, "the node never came up"
            assert node.poll() is None, node.stdout.read().decode()
            time.sleep(0.1)
        time.sleep(0.5)
        # Before any input: stale, the safe stiffness.
        assert np.allclose(received[-1][1].stiffness, [SAFE_T] * 3 + [SAFE_R] * 3)

        events = [(t, "ee", i) for i, t in enumerate(demo.end_effector.stamps)]
        events += [(t, "wrench", i) for i, t in enumerate(demo.wrench.stamps)]
        for name, stream in demo.objects.items():
            events += [(t, name, i) for i, t in enumerate(stream.stamps)]
        events.sort(key=lambda e: e[0])
        glitch_start = 0.5 * (offline[0] + offline[1])  # the middle of the force segment
        start_wall, start_demo = time.monotonic(), events[0][0]
        glitched = 0
        last_ee = np.full(3, np.nan)  # the last end-effector position sent
        ee_rotations = Rotation.from_quat(demo.end_effector.quaternions)
        for t, kind, i in events:
            delay = start_wall + (t - start_demo) / SPEED - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if kind == "wrench":
                msg = WrenchStamped()
                msg.header.frame_id = "ft_sensor" if i % 50 else "camera"  # 1 in 50 foreign
                # in the end-effector frame as sent: SENT^T R_true v, so that the force in the
                # world stays the same (R_true of the nearest pose sample)
                j = min(np.searchsorted(demo.end_effector.stamps, t), len(ee_rotations) - 1)
                turn = SENT.inv() * ee_rotations[j]
                v = demo.wrench.values[i]
                v = np.concatenate([turn.apply(v[:3]), turn.apply(v[3:])])
                msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = map(float, v[:3])
                msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = map(float, v[3:])
                wrench_pub.publish(msg)
                continue
            stream = demo.end_effector if kind == "ee" else demo.objects[kind]
            pose = PoseStamped()
            pose.header.stamp.sec, pose.header.stamp.nanosec = divmod(round(t * 1e9), 10**9)
            p, q = stream.positions[i].copy(), stream.quaternions[i]
            if kind == "ee":
                q = SENT.as_quat()
                if glitch_start <= t < glitch_start + GLITCH_S:
                    p[0] += GLITCH_M
                    glitched += 1
            else:
                q = np.array([0.0, 0.0, 0.0, 1.0])  # objects level: R exactly axis-aligned
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p)
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = map(float, q)
            poses[kind].publish(pose)
            if kind == "ee":
                last_ee = p
        end_wall = time.monotonic()

        def settled_safe() -> bool:  # inputs stop: stale after 0.2 s, the ramp to the safe
            if not diagnostics or not received:
                return False
            report = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
            sets = stand_in.requests()
            bridged = bool(sets) and np.isclose(sets[-1][1]["stiffness.trans_x"], SAFE_T)
            return (
                bridged
                and "no wrench" in report.get("stale", "")
                and np.allclose(received[-1][1].stiffness, [SAFE_T] * 3 + [SAFE_R] * 3)
            )

        deadline = time.monotonic() + 60
        while not settled_safe():
            assert time.monotonic() < deadline, "never back to the safe stiffness"
            time.sleep(0.05)
        assert node.poll() is None, "the node died"

        def report() -> dict[str, str]:
            return {kv.key: kv.value for kv in diagnostics[-1].status[0].values}

        # Safe values change no more, so the sets stop; wait for a report that has counted
        # their answers (the one read at the switch may be a period older than the last set).
        deadline = time.monotonic() + 30
        while int(report().get("bridge_accepted", "0")) < len(stand_in.requests()) - 1:
            assert time.monotonic() < deadline, "the bridge's answers were never counted"
            time.sleep(0.05)
        stale_report = report()
        last_level = diagnostics[-1].status[0].level
        levels = [d.status[0].level for d in diagnostics]
        deadline = time.monotonic() + 30  # the targets of the safe setpoint have arrived
        while not (
            stand_in.target_wrenches
            and stand_in.target_frames
            and np.allclose(_position(stand_in.target_frames[-1]), last_ee, atol=1e-9)
            and not np.any(_wrench(stand_in.target_wrenches[-1]))
        ):
            assert time.monotonic() < deadline, "the safe targets never arrived"
            time.sleep(0.05)
    finally:
        executor.shutdown(timeout_sec=2)
        context.try_shutdown()
        node.terminate()
        node.wait(timeout=20)

    walls = np.array([w for w, _ in received])
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in received])
    stiffness = np.array([list(m.stiffness) for _, m in received])
    segments = np.array([m.segment_index for _, m in received])
    assert np.isfinite(stiffness).all()
    assert (stiffness[:, :3] >= K_MIN - 1e-9).all() and (stiffness[:, :3] <= K_MAX + 1e-9).all()
    # Rate limits between consecutive setpoints. The guard ramps on the node's steady clock
    # (exactly, tested in-process in test_guard.py); the stamps are a second clock read on the
    # next statement, which another thread may delay (2.6 ms seen at load average 19): 10 ms
    # of their difference is allowed.
    dt = np.diff(stamps) + 0.010
    step = np.abs(np.diff(stiffness, axis=0))
    bad = np.flatnonzero((step[:, :3] > RATE_T * dt[:, None]).any(axis=1))
    assert len(bad) == 0, [(i, np.diff(stamps)[i], stiffness[i : i + 2]) for i in bad[:3]]
    assert (step[:, 3:] <= RATE_R * dt[:, None]).all()
    # The segments follow the demonstration: 0 -> 1 -> 2, the glitch in segment 1 changed
    # nothing (before the gate, a 5 cm glitch made the node leave the force segment for good).
    assert glitched == 3
    # during: from the start to the first setpoint after the inputs stopped that is stale
    # (the node may lag behind the sender on a loaded machine)
    first_safe = next(
        i
        for i in range(len(received))
        if walls[i] > end_wall and np.allclose(stiffness[i], [SAFE_T] * 3 + [SAFE_R] * 3)
    )
    during = (walls >= start_wall) & (np.arange(len(received)) < first_safe)
    assert list(np.unique(segments[during])) == [0, 1, 2]
    assert (np.diff(segments[during]) >= 0).all()
    assert int(stale_report["pose_glitches"]) == glitched
    assert int(stale_report["pose_reanchored"]) == 0
    # How close the switches come to the offline ones is checked where the inputs come at the
    # bag's own pace (test_live_equals_offline.py, 0.25 s). Fed at wall-clock pace here, the
    # online progress tracker missed the second switch by 0.6-2.1 s in 3 of 9 idle runs: a
    # known weakness (closing note of issue 10), not asserted here. Early is what a glitch did.
    assert len(offline) == 2
    leave_force = walls[during][np.argmax(segments[during] == 2)] - start_wall
    assert leave_force >= (offline[1] - start_demo) / SPEED - 0.3
    # The frame: the stiffness is in the end effector's frame, turned 90 deg about z from the
    # grater: x and y exchanged. Once the ramp has settled in a segment, every setpoint is the
    # learned stiffness with x <-> y (and rx <-> ry), clamped.
    assert {m.header.frame_id for _, m in received} == {setup.sim.scene.end_effector}
    swap = [1, 0, 2, 4, 3, 5]
    low = np.array([K_MIN] * 3 + [5.0] * 3)
    high = np.array([K_MAX] * 3 + [60.0] * 3)
    for index, segment in enumerate(setup.model.segments):
        learned = np.array([segment.stiffness[a] for a in ("x", "y", "z", "rx", "ry", "rz")])
        expected = np.clip(learned[swap], low, high)
        inside = during & (segments == index)
        settled = [k for k in stiffness[inside] if np.allclose(k, expected, rtol=1e-12, atol=1e-9)]
        assert len(settled) >= 0.3 * inside.sum(), (index, expected, stiffness[inside][-1])
    # In the force segment z is softer than x and y, and flagged force.
    force = [m for (_, m), d in zip(received, during, strict=True) if d and m.segment_index == 1]
    # (most of its setpoints: the first and last ones ramp from and to the neighbours)
    flagged = [m.axis_mode[2] == CartesianStiffness.MODE_FORCE for m in force]
    softer = [m.stiffness[2] < min(m.stiffness[0], m.stiffness[1]) for m in force]
    assert np.mean(flagged) > 0.5 and np.mean(softer) > 0.5
    # Stale: back to the safe stiffness, and /diagnostics says why.
    assert np.allclose(stiffness[-1], [SAFE_T] * 3 + [SAFE_R] * 3)
    assert "no wrench" in stale_report["stale"] and "no end-effector pose" in stale_report["stale"]
    assert levels[0] in (DiagnosticStatus.STALE, DiagnosticStatus.WARN)  # before any input
    assert last_level == DiagnosticStatus.WARN
    assert DiagnosticStatus.OK in levels  # while the demo ran
    assert DiagnosticStatus.ERROR not in levels  # no guard fault, no bridge problem
    foreign = sum(1 for i in range(len(demo.wrench.stamps)) if i % 50 == 0)
    # Reliable with a deep queue; the first samples may go before the match (seen: 36 of 37).
    assert foreign - 2 <= int(stale_report["wrench_foreign_frame"]) <= foreign
    assert stale_report["bridge_not_sent"].startswith("damping_ratio")
    # The fzi bridge: every set atomic (all six in one callback), accepted, within the clamps,
    # at most BRIDGE_HZ calls a second, and the values of the topic.
    sets = stand_in.requests()
    assert len(sets) >= 5
    assert all(set(values) == set(FZI_PARAMETERS) for _, values in sets)
    # (the last answer may come after the report that was read)
    assert len(sets) - 1 <= int(stale_report["bridge_accepted"]) <= len(sets)
    trans = np.array([[v[f"stiffness.trans_{a}"] for a in "xyz"] for _, v in sets])
    assert (trans >= K_MIN - 1e-9).all() and (trans <= K_MAX + 1e-9).all()
    sent_rows = np.array([[v[name] for name in FZI_PARAMETERS] for _, v in sets])
    topic_rows = {tuple(np.round(k, 9)) for k in stiffness}
    assert all(tuple(np.round(row, 9)) in topic_rows for row in sent_rows)
    times = np.array([t for t, _ in sets])
    # The rate limit, by count over the run: arrival gaps alone jitter on a loaded machine
    # (two requests sent 0.2 s apart were seen arriving 9 ms apart).
    assert len(times) <= (times[-1] - times[0]) * BRIDGE_HZ + 2
    assert sets[-1][1]["stiffness.trans_x"] == pytest.approx(SAFE_T)
    # The targets, as FZI's controller reads them (<its name>/target_wrench, target_frame): in
    # the end effector's frame, finite, within the rated force; in the force segment the
    # end effector's z (tool down, the grater level) carries the pressing force, the held-out
    # demonstration's own (simulator truth) to within 1 N, x and y nothing (R is exact);
    # after the inputs stopped: zero, and the pose held where the end effector was last.
    wrenches = np.array([_wrench(m) for m in stand_in.target_wrenches])
    assert {m.header.frame_id for m in stand_in.target_wrenches} == {setup.sim.scene.end_effector}
    assert np.isfinite(wrenches).all() and (wrenches[:, 3:] == 0).all()
    assert (np.linalg.norm(wrenches[:, :3], axis=1) <= MAX_FORCE + 1e-9).all()
    pressing = wrenches[wrenches[:, 2] > 1.0]
    assert len(pressing) > 50
    assert np.abs(np.median(pressing[:, 2]) - setup.held_out.normal_force_n) < 1.0
    assert np.abs(pressing[:, :2]).max() < 1e-6 * np.abs(pressing[:, 2]).max()
    assert not np.any(wrenches[-1])
    assert {m.header.frame_id for m in stand_in.target_frames} == {"world"}
    frames = np.array([_position(m) for m in stand_in.target_frames])
    assert np.isfinite(frames).all()
    np.testing.assert_allclose(frames[-1], last_ee, atol=1e-9)


def _wrench(msg: WrenchStamped) -> np.ndarray:
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def _position(msg: PoseStamped) -> np.ndarray:
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])
