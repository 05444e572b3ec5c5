"""Write (simulated) demonstrations as MCAP rosbag2 bags, with their scene and ground truth.

API
---
``write_bag(path, scene, bodies, streams=None, *, seed=0, compress=True) -> Path``
    One ``geometry_msgs/msg/PoseStamped`` per pose sample on ``scene.topic_of(body)`` (frame
    ``world``), and the scene's optional streams keyed by topic: ``scene.wrench_topic`` ->
    ``geometry_msgs/msg/WrenchStamped`` (frame ``end_effector``; values force xyz, torque
    xyz), ``scene.tactile_topic`` -> ``std_msgs/msg/Float32MultiArray``,
    ``scene.joint_state_topic`` -> ``sensor_msgs/msg/JointState`` (positions, with the
    stream's names). Header stamps are the sample stamps; the bag's receive time is the stamp
    plus a transport delay of 0.5-3 ms (increasing per topic, as a subscriber sees it).
    Float32MultiArray has no header, so tactile samples are logged at their stamp exactly.
    ``path`` is the rosbag2 directory to create (an existing one is an error unless
    ``overwrite=True``). Chunks are zstd-compressed (MCAP storage compression) unless
    ``compress=False``; ``storage="sqlite3"`` writes a ``.db3`` bag instead (uncompressed).
``write_assembly(sim, out_dir, name) -> DemonstrationFiles``
``write_kinesthetic(sim, out_dir, name) -> list[DemonstrationFiles]`` (one bag per demonstration)
``write_glove(sim, out_dir, name) -> DemonstrationFiles``
    A simulated demonstration as ``out_dir/<name>/`` (the bag), ``out_dir/<name>.scene.yaml``
    and its ground truth: ``<name>.labels.json`` (assembly: the labels format of DESIGN.md,
    finger phases included with ``a`` = the finger) or ``<name>.truth.json`` (kinesthetic,
    glove: formats in `core.sim.kinesthetic` / `core.sim.glove`).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys import Stores, get_typestore

from interaction_segmenter.core.types import BodySamples, FloatArray, Scene, StreamSamples
from interaction_segmenter.io.results import save_results
from interaction_segmenter.io.scene import save_scene

if TYPE_CHECKING:
    from interaction_segmenter.core.sim.assembly import SimulatedAssembly
    from interaction_segmenter.core.sim.glove import SimulatedGlove
    from interaction_segmenter.core.sim.kinesthetic import SimulatedKinesthetic

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
FLOAT32_MULTI_ARRAY = "std_msgs/msg/Float32MultiArray"
JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_FRAME = "world"
WRENCH_FRAME = "end_effector"
TRANSPORT_DELAY_S = (0.0005, 0.003)
NANOSECONDS = 1_000_000_000

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = _TYPESTORE.types


@dataclass(frozen=True)
class DemonstrationFiles:
    bag: Path
    scene: Path
    truth: Path


def _nanoseconds(stamps: FloatArray) -> np.ndarray:
    return np.round(np.asarray(stamps, dtype=np.float64) * 1e9).astype(np.int64)


def _header(stamp_ns: int, frame_id: str) -> Any:
    return _T["std_msgs/msg/Header"](
        stamp=_T["builtin_interfaces/msg/Time"](
            sec=int(stamp_ns // NANOSECONDS), nanosec=int(stamp_ns % NANOSECONDS)
        ),
        frame_id=frame_id,
    )


def _pose_messages(samples: BodySamples) -> list[Any]:
    pose_type, point, quaternion = (
        _T["geometry_msgs/msg/Pose"],
        _T["geometry_msgs/msg/Point"],
        _T["geometry_msgs/msg/Quaternion"],
    )
    messages = []
    for stamp, p, q in zip(
        _nanoseconds(samples.stamps),
        samples.positions.tolist(),
        samples.quaternions.tolist(),
        strict=True,
    ):
        messages.append(
            _T[POSE_STAMPED](
                header=_header(int(stamp), POSE_FRAME),
                pose=pose_type(
                    position=point(x=p[0], y=p[1], z=p[2]),
                    orientation=quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
            )
        )
    return messages


def _wrench_messages(samples: StreamSamples) -> list[Any]:
    wrench, vector = _T["geometry_msgs/msg/Wrench"], _T["geometry_msgs/msg/Vector3"]
    return [
        _T[WRENCH_STAMPED](
            header=_header(int(stamp), WRENCH_FRAME),
            wrench=wrench(
                force=vector(x=v[0], y=v[1], z=v[2]), torque=vector(x=v[3], y=v[4], z=v[5])
            ),
        )
        for stamp, v in zip(_nanoseconds(samples.stamps), samples.values.tolist(), strict=True)
    ]


def _tactile_messages(samples: StreamSamples) -> list[Any]:
    layout = _T["std_msgs/msg/MultiArrayLayout"](
        dim=[
            _T["std_msgs/msg/MultiArrayDimension"](
                label="channels", size=samples.values.shape[1], stride=samples.values.shape[1]
            )
        ],
        data_offset=0,
    )
    return [
        _T[FLOAT32_MULTI_ARRAY](layout=layout, data=row.astype(np.float32))
        for row in samples.values
    ]


def _joint_state_messages(samples: StreamSamples) -> list[Any]:
    names = list(samples.names)
    empty = np.zeros(0, dtype=np.float64)
    return [
        _T[JOINT_STATE](
            header=_header(int(stamp), ""),
            name=names,
            position=row.astype(np.float64),
            velocity=empty,
            effort=empty,
        )
        for stamp, row in zip(_nanoseconds(samples.stamps), samples.values, strict=True)
    ]


def _receive_times(stamp_ns: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Stamp + transport delay, strictly increasing (one subscriber's view of one topic)."""
    low, high = (int(d * 1e9) for d in TRANSPORT_DELAY_S)
    receive = stamp_ns + rng.integers(low, high, len(stamp_ns))
    receive = np.maximum.accumulate(receive)
    # Equal receive times would make the bag order ambiguous: nudge them apart by 1 ns.
    for index in np.flatnonzero(np.diff(receive) <= 0) + 1:
        receive[index] = max(receive[index], receive[index - 1] + 1)
    return receive


def write_bag(
    path: str | Path,
    scene: Scene,
    bodies: Mapping[str, BodySamples],
    streams: Mapping[str, StreamSamples] | None = None,
    *,
    seed: int = 0,
    compress: bool = True,
    overwrite: bool = False,
    storage: str = "mcap",
) -> Path:
    """Write the samples as an MCAP rosbag2 directory (see the module docstring)."""
    path = Path(path)
    if path.exists():
        if not overwrite:
            raise FileExistsError(f"{path}: exists already (not overwriting)")
        shutil.rmtree(path)
    streams = dict(streams or {})
    stream_types = {
        scene.wrench_topic: (WRENCH_STAMPED, _wrench_messages),
        scene.tactile_topic: (FLOAT32_MULTI_ARRAY, _tactile_messages),
        scene.joint_state_topic: (JOINT_STATE, _joint_state_messages),
    }
    for topic in streams:
        if topic is None or topic not in stream_types:
            raise ValueError(f"stream topic {topic!r} is not one of the scene's stream topics")
    rng = np.random.default_rng(seed)
    topics: list[tuple[str, str, list[Any], np.ndarray]] = []
    for body in scene.bodies:
        samples = bodies.get(body)
        if samples is None or len(samples.stamps) == 0:
            continue
        stamp_ns = _nanoseconds(samples.stamps)
        topics.append(
            (
                scene.topic_of(body),
                POSE_STAMPED,
                _pose_messages(samples),
                _receive_times(stamp_ns, rng),
            )
        )
    for topic, stream in streams.items():
        msgtype, build = stream_types[topic]
        stamp_ns = _nanoseconds(stream.stamps)
        receive = stamp_ns if msgtype == FLOAT32_MULTI_ARRAY else _receive_times(stamp_ns, rng)
        topics.append((topic, msgtype, build(stream), receive))

    plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    if storage not in plugins:
        raise ValueError(f"storage must be 'mcap' or 'sqlite3', got {storage!r}")
    writer = Writer(path, version=Writer.VERSION_LATEST, storage_plugin=plugins[storage])
    if compress and storage == "mcap":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        connections = [
            writer.add_connection(topic, msgtype, typestore=_TYPESTORE)
            for topic, msgtype, _, _ in topics
        ]
        # A bag is logged in receive order across all topics.
        order = sorted(
            (int(t), which, index)
            for which, (_, _, _, receive) in enumerate(topics)
            for index, t in enumerate(receive)
        )
        for receive_ns, which, index in order:
            _, msgtype, messages, _ = topics[which]
            data = _TYPESTORE.serialize_cdr(messages[index], msgtype)
            writer.write(connections[which], receive_ns, data)
    return path


def _prepare(out_dir: str | Path, name: str) -> tuple[Path, Path]:
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name, folder / f"{name}.scene.yaml"


def write_assembly(sim: SimulatedAssembly, out_dir: str | Path, name: str) -> DemonstrationFiles:
    bag, scene_path = _prepare(out_dir, name)
    write_bag(bag, sim.scene, sim.samples, seed=sim.seed, overwrite=True)
    save_scene(sim.scene, scene_path)
    labels = Path(out_dir) / f"{name}.labels.json"
    save_results(sim.labels, labels)
    return DemonstrationFiles(bag, scene_path, labels)


def _save_json(data: dict[str, Any], path: Path) -> None:
    path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def write_kinesthetic(
    sim: SimulatedKinesthetic, out_dir: str | Path, name: str
) -> list[DemonstrationFiles]:
    files = []
    for index, demonstration in enumerate(sim.demonstrations):
        demo_name = f"{name}_demo{index}"
        bag, scene_path = _prepare(out_dir, demo_name)
        write_bag(
            bag,
            sim.scene,
            demonstration.samples,
            demonstration.streams,
            seed=sim.seed * 100 + index,
            overwrite=True,
        )
        save_scene(sim.scene, scene_path)
        truth = Path(out_dir) / f"{demo_name}.truth.json"
        _save_json(demonstration.truth_dict(), truth)
        files.append(DemonstrationFiles(bag, scene_path, truth))
    return files


def write_glove(sim: SimulatedGlove, out_dir: str | Path, name: str) -> DemonstrationFiles:
    bag, scene_path = _prepare(out_dir, name)
    write_bag(bag, sim.scene, sim.samples, sim.streams, seed=sim.seed, overwrite=True)
    save_scene(sim.scene, scene_path)
    truth = Path(out_dir) / f"{name}.truth.json"
    _save_json(sim.truth_dict(), truth)
    return DemonstrationFiles(bag, scene_path, truth)
