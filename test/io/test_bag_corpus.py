"""A corpus of broken copies of a shipped bag, generated here (no broken bytes are shipped):
truncations, flipped chunks, a topic with another type, outlier stamps, stamp jumps.

Reading any of them ends in a `FileFormatError` naming the bag, or in data whose every loss is
counted; opening one for replay likewise. Never another exception, never a silent loss.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader, Writer
from support.bags import damaged_copy

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.io.bag_reader import read_recording, read_segments
from interaction_segmenter.io.bag_source import opened_selection
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.io.typestore import project_typestore

REPO = Path(__file__).resolve().parents[2]
SOURCE = REPO / "bags" / "assembly_s5_brisk"
SCENE = load_scene(REPO / "bags" / "assembly_s5_brisk.scene.yaml")
pytestmark = pytest.mark.filterwarnings(
    "ignore::interaction_segmenter.common.errors.FileFormatWarning"
)


def mcap_of(bag: Path) -> Path:
    return next(bag.glob("*.mcap"))


def copy(tmp_path: Path, name: str) -> Path:
    bag = tmp_path / name
    shutil.copytree(SOURCE, bag)
    return bag


def truncated(tmp_path: Path, fraction: float) -> Path:
    bag = copy(tmp_path, f"truncated_{fraction}")
    data = mcap_of(bag).read_bytes()
    mcap_of(bag).write_bytes(data[: int(len(data) * fraction)])
    return bag


def flipped(tmp_path: Path, fraction: float, size: int) -> Path:
    return damaged_copy(SOURCE, tmp_path / f"flipped_{fraction}_{size}", fraction, size)


def rewritten(tmp_path: Path, name: str, change) -> Path:
    """The source bag rewritten message by message, `change(topic, msgtype, data, ns)`
    returning the (msgtype, data, ns) to write (or None to keep the message)."""
    store = project_typestore()
    out = tmp_path / name
    with Reader(SOURCE) as reader, Writer(out, version=9) as writer:
        connections = {}
        for connection, ns, data in reader.messages():
            msgtype, data, ns = change(connection.topic, connection.msgtype, data, ns) or (
                connection.msgtype,
                data,
                ns,
            )
            key = (connection.topic, msgtype)
            if key not in connections:
                connections[key] = writer.add_connection(connection.topic, msgtype, typestore=store)
            writer.write(connections[key], ns, data)
    return out


def wrong_type(tmp_path: Path) -> Path:
    store = project_typestore()
    string = "std_msgs/msg/String"
    text = bytes(store.serialize_cdr(store.types[string]("hi"), string))

    def change(topic, msgtype, data, ns):
        if topic == SCENE.topic_of(SCENE.objects[0]):
            return string, text, ns
        return None

    return rewritten(tmp_path, "wrong_type", change)


def stamps_changed(tmp_path: Path, name: str, shift) -> Path:
    store = project_typestore()

    def change(topic, msgtype, data, ns):
        offset = shift(topic, ns)
        if not offset or msgtype != "geometry_msgs/msg/PoseStamped":
            return None
        message = store.deserialize_cdr(data, msgtype)
        message.header.stamp.sec += offset
        return msgtype, bytes(store.serialize_cdr(message, msgtype)), ns

    return rewritten(tmp_path, name, change)


def corpus(tmp_path: Path) -> list[tuple[str, Path]]:
    with Reader(SOURCE) as reader:
        middle = (reader.start_time + reader.end_time) // 2
    seen: dict[str, int] = {}

    def first_of_each_topic(topic: str, ns: int) -> int:  # one bogus stamp per body, a day on
        seen[topic] = seen.get(topic, 0) + 1
        return 86400 if seen[topic] == 100 else 0

    return [
        *((f"truncated {f}", truncated(tmp_path, f)) for f in (0.0, 0.01, 0.5, 0.999)),
        *((f"flipped {f}", flipped(tmp_path, f, 4096)) for f in (0.05, 0.33, 0.66, 0.98)),
        ("flipped 8 bytes", flipped(tmp_path, 0.5, 8)),
        ("wrong type", wrong_type(tmp_path)),
        ("outlier stamps", stamps_changed(tmp_path, "outliers", first_of_each_topic)),
        ("jump back", stamps_changed(tmp_path, "jump", lambda t, ns: -30 if ns > middle else 0)),
    ]


def test_every_broken_bag_is_an_error_or_a_counted_loss(tmp_path: Path) -> None:
    outcomes = {}
    bags = corpus(tmp_path)
    for name, bag in bags:
        try:
            recordings, report = read_segments(bag, SCENE, warn=False)
        except FileFormatError as error:
            assert str(bag) in str(error) and "\n" not in str(error).split(": ", 1)[0]
            outcomes[name] = "error"
        else:
            kept = sum(s.stamps.size for r in recordings for s in r.bodies.values())
            read = sum(c.messages for c in report.bodies.values())
            dropped = sum(c.dropped for c in report.bodies.values())
            assert kept + dropped == read  # every message read is kept or counted
            outcomes[name] = f"{len(recordings)} segment(s), {dropped} dropped"
        try:
            with opened_selection(bag):
                pass
        except FileFormatError as error:
            assert str(bag) in str(error)
    print(outcomes)
    assert outcomes["wrong type"] == "error"
    assert outcomes["flipped 0.33"] == "error"  # rosbags alone reads past it silently
    assert outcomes["outlier stamps"].startswith("1 segment(s)")
    assert outcomes["jump back"].startswith("2 segment(s)")
    with pytest.raises(FileFormatError, match="jump from"):
        read_recording(dict(bags)["jump back"], SCENE)
