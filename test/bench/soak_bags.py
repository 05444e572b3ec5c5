"""The soak's recordings: one bag per node, each with the faults of issue 25's rows for it.

Each function writes a clean recording with the simulator, then copies it message by message
into a faulty bag (`rewrite`), and returns what it injected per pass of the bag. Faults are
injected by position in each topic's stream, so every pass of a looped replay carries the
same ones. Every bag starts with LEAD_IN_S of a marker topic only (`add_markers`): the
replay's publishers are matched with the node's subscriptions before the first input
message, so the node can receive every one.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader, Writer

from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.model_file import model_from_learned, save_controller
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.sim.bags import write_glove, write_kinesthetic
from interaction_segmenter.sim.glove import simulate_glove
from interaction_segmenter.sim.kinesthetic import (
    SimulatedKinesthetic,
    kinesthetic_style,
    simulate_kinesthetic,
)

POSE = "geometry_msgs/msg/PoseStamped"
GARBAGE = b"\x00\x01\x00\x00garbage"
DAY = 86400
LEAD_IN_S = 2.0
MARKER = "/soak/pass_end"  # no node reads it
# A fault maps (topic, message type, index in the topic, log time, message) to what is written:
# a list of (log time, message or raw bytes); [] leaves the message out.
Fault = Callable[[str, str, int, int, Any], list[tuple[int, Any]]]


@dataclasses.dataclass
class SoakBag:
    bag: Path
    scene: Path
    injected: Counter[str]  # per pass of the bag
    messages: int  # input messages per pass
    controller: Path | None = None


def rewrite(clean: Path, out: Path, fault: Fault, keep: Callable[[str], bool] = bool) -> int:
    """Copy `clean` into `out` through `fault`, keeping the topics `keep` accepts; the number
    of messages written."""
    store = project_typestore()
    with Reader(clean) as reader, Writer(out, version=9) as writer:
        connections = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
            for c in reader.connections
            if keep(c.topic)
        }
        index: Counter[str] = Counter()
        rows: list[tuple[int, int, bytes]] = []
        for connection, ns, data in reader.messages():
            if connection.id not in connections:
                continue
            message = store.deserialize_cdr(data, connection.msgtype)
            for at, item in fault(
                connection.topic, connection.msgtype, index[connection.topic], ns, message
            ):
                raw = (
                    item
                    if isinstance(item, bytes)
                    else store.serialize_cdr(item, connection.msgtype)
                )
                rows.append((at, connection.id, bytes(raw)))
            index[connection.topic] += 1
        for at, connection_id, raw in sorted(rows, key=lambda r: r[0]):
            writer.write(connections[connection_id], at, raw)
    return len(rows)


def _every(index: int, every: int, kinds: tuple[str, ...]) -> str | None:
    if index % every != every - 1:
        return None
    return kinds[(index // every) % len(kinds)]


def interaction_bag(folder: Path, bodies: int = 32, seconds: float = 60.0) -> SoakBag:
    """32 bodies at 120 Hz: poses a day ahead, NaN, bytes that are no PoseStamped, poses in
    another frame, and the header stamps 30 s back from the middle on (a time jump)."""
    from support.bench_data import write_benchmark_bag

    clean, scene_file = write_benchmark_bag(folder / "data", bodies, seconds)
    with Reader(clean) as reader:
        middle = (reader.start_time + reader.end_time) // 2
    injected: Counter[str] = Counter()
    count = iter(range(10**12))
    kinds = ("outlier", "nan", "garbage", "foreign_frame")

    def fault(topic: str, msgtype: str, index: int, ns: int, message: Any) -> list[Any]:
        if ns > middle:
            message.header.stamp.sec -= 30
        kind = _every(next(count), 5000, kinds)
        if kind is not None:
            injected[kind] += 1
        if kind == "outlier":
            message.header.stamp.sec += DAY
        elif kind == "nan":
            message.pose.position.x = float("nan")
        elif kind == "garbage":
            return [(ns, GARBAGE)]
        elif kind == "foreign_frame":
            message.header.frame_id = "elsewhere"
        return [(ns, message)]

    out = folder / "interaction"
    messages = rewrite(clean, out, fault)
    add_markers(out)
    injected["stamp_jump_back_30s"] = 1
    return SoakBag(out, scene_file, injected, messages)


def glove_bag(folder: Path, seed: int = 5) -> SoakBag:
    """The action node's rows 15-17 and more: a glove stamp a day ahead, a hand pose a day
    ahead, a nanosecond field out of range, NaN joints and poses, pose bytes that are no
    PoseStamped, bursts of one glove message repeated 20 times (same stamp), the joint count
    21 -> 22 for the last third of each pass (a layout change), and every stamp 10 s back from
    the middle on (a time jump of glove and poses)."""
    sim = simulate_glove(seed)
    files = write_glove(sim, folder / "glove_data", "glove")
    joint_topic = sim.scene.joint_state_topic
    with Reader(files.bag) as reader:
        start, end = reader.start_time, reader.end_time
    middle, last_third = start + (end - start) // 2, start + 2 * (end - start) // 3
    injected: Counter[str] = Counter()
    glove_kinds = ("stamp_day_ahead", "nan_joint", "bad_nanosec", "burst_x20")
    pose_kinds = ("pose_day_ahead", "nan_pose", "garbage_pose")

    def fault(topic: str, msgtype: str, index: int, ns: int, message: Any) -> list[Any]:
        if ns > middle:
            message.header.stamp.sec -= 10
        if topic == joint_topic:
            if ns > last_third:
                message.name = [*message.name, "extra_joint"]
                message.position = np.append(message.position, 0.0)
                if len(message.velocity):
                    message.velocity = np.append(message.velocity, 0.0)
                if len(message.effort):
                    message.effort = np.append(message.effort, 0.0)
                injected["joints_22"] += 1
            kind = _every(index, 97, glove_kinds)
        else:
            kind = _every(index, 211, pose_kinds)
        if kind is not None:
            injected[kind] += 1
        if kind == "stamp_day_ahead" or kind == "pose_day_ahead":
            message.header.stamp.sec += DAY
        elif kind == "nan_joint":
            message.position = np.concatenate([[np.nan], message.position[1:]])
        elif kind == "bad_nanosec":
            message.header.stamp.nanosec = 2_000_000_000
        elif kind == "burst_x20":
            return [(ns + i, message) for i in range(20)]
        elif kind == "nan_pose":
            message.pose.position.y = float("nan")
        elif kind == "garbage_pose":
            return [(ns, GARBAGE)]
        return [(ns, message)]

    out = folder / "glove"
    messages = rewrite(files.bag, out, fault)
    add_markers(out)
    injected["stamp_jump_back_10s"] = 1
    return SoakBag(out, files.scene, injected, messages)


def controller_bag(folder: Path, seed: int = 31, n_learn: int = 4) -> SoakBag:
    """A grating controller learned on `n_learn` simulated demonstrations, and a held-out one
    with the controller rows' input faults: a NaN end-effector pose, a 10 cm glitch of 30 ms,
    pose bytes that are no PoseStamped, an end-effector stamp a day ahead; NaN and inf wrenches,
    a 1e12 N spike of 30 ms, wrenches in frame tool0 (the first one of the bag too), a 5 kHz
    burst of 200 wrenches; then 6 s without any input (stale, then the automatic reset) before
    the next pass.

    The controller uses the world frame and no objects: the node counts every end-effector,
    wrench and tactile message it is given by cause, but not the object poses it accepts."""
    sim = simulate_kinesthetic(seed, kinesthetic_style("grating", n_demonstrations=n_learn + 1))
    scene = dataclasses.replace(sim.scene, objects=())
    demos = [_without_objects(d) for d in sim.demonstrations]
    from support.kinesthetic_scoring import demo_input

    learned = learn([demo_input(d) for d in demos[:n_learn]])
    folder.mkdir(parents=True, exist_ok=True)
    controller = save_controller(
        model_from_learned(learned, "demo0", scene), folder / "controller.json"
    )
    scene_file = folder / "controller.scene.yaml"
    save_scene(scene, scene_file)
    held = SimulatedKinesthetic(sim.seed, sim.style, sim.objects, demos[-1:])
    clean = write_kinesthetic(held, folder / "controller_data", "held_out")[0].bag
    ee_topic = scene.topic_of(scene.end_effector)
    wrench_topic = scene.wrench_topic
    injected: Counter[str] = Counter()
    ee_faults = {
        150: "nan_pose",
        400: "glitch",
        401: "glitch",
        402: "glitch",
        600: "garbage_pose",
        800: "pose_day_ahead",
    }
    wrench_faults = {
        0: "tool0",
        300: "nan_wrench",
        500: "inf_wrench",
        1100: "tool0",
        1300: "tool0",
        **{i: "spike_1e12" for i in range(900, 906)},
    }

    def fault(topic: str, msgtype: str, index: int, ns: int, message: Any) -> list[Any]:
        kind = None
        if topic == ee_topic:
            kind = ee_faults.get(index)
        elif topic == wrench_topic:
            kind = wrench_faults.get(index)
            if index == 700:
                injected["burst_5khz"] += 200
                return [(ns, message), *_burst(message, ns, 200)]
        if kind is not None:
            injected[kind] += 1
        if kind == "nan_pose":
            message.pose.position.x = float("nan")
        elif kind == "glitch":
            message.pose.position.z += 0.10
        elif kind == "garbage_pose":
            return [(ns, GARBAGE)]
        elif kind == "pose_day_ahead":
            message.header.stamp.sec += DAY
        elif kind == "nan_wrench":
            message.wrench.force.z = float("nan")
        elif kind == "inf_wrench":
            message.wrench.torque.x = float("inf")
        elif kind == "spike_1e12":
            message.wrench.force.z = 1e12
        elif kind == "tool0":
            message.header.frame_id = "tool0"
        return [(ns, message)]

    keep = {ee_topic, wrench_topic, scene.tactile_topic}
    out = folder / "controller"
    messages = rewrite(clean, out, fault, keep=lambda topic: topic in keep)
    add_markers(out, silence_after_s=6.0)
    injected["silence_6s"] = 1
    return SoakBag(out, scene_file, injected, messages, controller)


def _without_objects(demonstration: Any) -> Any:
    samples = {k: v for k, v in demonstration.samples.items() if k == "ee"}
    return dataclasses.replace(demonstration, samples=samples)


def _burst(message: Any, ns: int, n: int) -> Iterator[tuple[int, Any]]:
    """n wrenches at 5 kHz after `message`, each a little different (not repeats)."""
    for i in range(1, n + 1):
        copy = dataclasses.replace(
            message,
            wrench=dataclasses.replace(
                message.wrench,
                force=dataclasses.replace(
                    message.wrench.force, x=message.wrench.force.x + 1e-4 * i
                ),
            ),
        )
        yield ns + i * 200_000, copy


def add_markers(bag: Path, silence_after_s: float = 0.0) -> None:
    """A message on MARKER LEAD_IN_S before the first one (and `silence_after_s` after the
    last one, when > 0: a looped replay leaves every input silent that long)."""
    store = project_typestore()
    moved = bag.with_name(bag.name + "_body")
    bag.rename(moved)
    string = "std_msgs/msg/String"
    with Reader(moved) as reader, Writer(bag, version=9) as writer:
        marker = writer.add_connection(MARKER, string, typestore=store)
        connections = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
            for c in reader.connections
        }
        times = [reader.start_time - int(LEAD_IN_S * 1e9)]
        if silence_after_s > 0:
            times.append(reader.end_time + int(silence_after_s * 1e9))
        raw = bytes(store.serialize_cdr(store.types[string](data="soak"), string))
        writer.write(marker, times[0], raw)
        for connection, ns, data in reader.messages():
            writer.write(connections[connection.id], ns, data)
        if len(times) > 1:
            writer.write(marker, times[1], raw)
