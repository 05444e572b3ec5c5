"""Benchmark: bag -> arrays for a 16-body, 120 Hz, 2-minute PoseStamped bag (MCAP).

Baseline, measured in the same run on the same bag: rosbags reading every raw message, and
rosbags' own `deserialize_cdr` of every message. Ours: `read_recording` (rosbags reads the
raw bytes, numpy decodes them in bulk, samples are cleaned, sorted and de-duplicated).

Printed figures (seconds and ratios):
* ``ours / (rosbags read + deserialize)`` — ours against the straightforward reader
  (target <= 0.5, asserted);
* ``ours decode / deserialize`` — the decoding step alone against rosbags' decoding;
* ``ours / deserialize`` — the whole of ours against deserialisation alone. This one includes
  rosbags' raw read, which neither side can avoid and which is itself slower than half the
  deserialisation, so it is printed, not asserted.

Run: ``.venv/bin/python -m pytest test/bench/test_bench_bag_reader.py -s``
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.cdr import decode_stamped_doubles

BODIES = 16
RATE_HZ = 120.0
DURATION_S = 120.0
POSE = "geometry_msgs/msg/PoseStamped"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def build_bag(path: Path, scene: Scene) -> int:
    """Write the benchmark bag: every body at 120 Hz with per-body offsets and jitter."""
    t = TYPESTORE.types
    rng = np.random.default_rng(0)
    frames = int(RATE_HZ * DURATION_S)
    count = 0
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = [
            writer.add_connection(scene.topic_of(b), POSE, typestore=TYPESTORE)
            for b in scene.bodies
        ]
        base = 1_700_000_000.0
        offsets = rng.uniform(0, 1 / RATE_HZ, BODIES)
        quaternions = Rotation.random(BODIES, random_state=1).as_quat()
        for k in range(frames):
            for b, connection in enumerate(connections):
                stamp = base + k / RATE_HZ + offsets[b] + rng.uniform(0, 1e-4)
                sec = int(stamp)
                nanosec = int((stamp - sec) * 1e9)
                q = quaternions[b]
                message = t[POSE](
                    header=t["std_msgs/msg/Header"](
                        stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
                        frame_id="mocap_world",
                    ),
                    pose=t["geometry_msgs/msg/Pose"](
                        position=t["geometry_msgs/msg/Point"](x=0.1 * b, y=k * 1e-4, z=1.0),
                        orientation=t["geometry_msgs/msg/Quaternion"](
                            x=q[0], y=q[1], z=q[2], w=q[3]
                        ),
                    ),
                )
                writer.write(connection, int(stamp * 1e9), TYPESTORE.serialize_cdr(message, POSE))
                count += 1
    return count


def best_of(repeats: int, run: Callable[[], Any]) -> tuple[float, Any]:
    """Fastest of `repeats` runs (the machine is shared: the minimum is the least noisy)."""
    best, result = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


def test_bench_bag_reader(tmp_path: Path) -> None:
    scene = Scene(
        rate_hz=RATE_HZ,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=tuple(f"body_{b:02d}" for b in range(BODIES)),
    )
    bag = tmp_path / "bench_bag"
    count = build_bag(bag, scene)

    def rosbags_read() -> list[bytes]:
        with Reader(bag) as reader:
            return [data for _, _, data in reader.messages()]

    read_s, raws = best_of(2, rosbags_read)
    assert len(raws) == count

    def rosbags_deserialize() -> list[Any]:
        return [TYPESTORE.deserialize_cdr(data, POSE) for data in raws]

    deserialize_s, messages = best_of(2, rosbags_deserialize)
    decode_s, decoded = best_of(2, lambda: decode_stamped_doubles(raws, 7))
    ours_s, (recording, report) = best_of(2, lambda: read_recording(bag, scene))
    clock_s, tracks = best_of(
        2, lambda: tracks_from_samples(scene.bodies, recording.bodies, FrameClock(RATE_HZ))
    )

    # The fast path must be right, not just fast.
    assert decoded.decoded.all() and report.messages_dropped == 0
    for i in range(0, count, 997):
        p, q = messages[i].pose.position, messages[i].pose.orientation
        assert decoded.values[i].tolist() == [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    assert sum(s.stamps.size for s in recording.bodies.values()) == count
    assert tracks.valid.mean() > 0.99

    baseline_s = read_s + deserialize_s
    print()
    print(f"bag: {BODIES} bodies x {RATE_HZ:.0f} Hz x {DURATION_S:.0f} s = {count} PoseStamped")
    print(f"rosbags raw read of every message      {read_s:8.3f} s")
    print(f"rosbags deserialize_cdr of every msg   {deserialize_s:8.3f} s")
    print(f"ours: numpy bulk decode only           {decode_s:8.3f} s")
    print(f"ours: read_recording (read+decode+...) {ours_s:8.3f} s")
    print(f"frame clock (tracks_from_samples)      {clock_s:8.3f} s")
    print(f"ratio ours / (rosbags read + deserialize) = {ours_s / baseline_s:.3f}  (target <= 0.5)")
    print(f"ratio ours decode / deserialize          = {decode_s / deserialize_s:.3f}")
    print(f"ratio ours / deserialize (incl. raw read) = {ours_s / deserialize_s:.3f}")
    assert ours_s / baseline_s <= 0.5
    assert decode_s / deserialize_s <= 0.1
