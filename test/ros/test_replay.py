"""`interaction-segmenter replay`: a bag written here is replayed over real DDS into this process.

The truth is what the test wrote into the bag with rosbags: every replayed message must arrive
byte-equal and in order, with /clock on bag time. How closely replay keeps the recording's
schedule divided by --rate is a wall-clock figure, measured by test/bench/test_replay_schedule.py.
"""

from __future__ import annotations

import importlib
import signal
import subprocess
import threading
import time
from itertools import pairwise
from pathlib import Path
from typing import Any

import pytest
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from support.bags import FOREIGN, POSE, STRING, damaged_copy, pose_cdr, write_bag
from support.raw_listener import RawListener
from support.ros_env import REPO, VENV_PYTHON, isolated_ros_env

from interaction_segmenter.cli import main
from interaction_segmenter.io.bag_source import opened_selection
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.ros.bag_player import BagPlayer, PlaybackOptions, message_class

pytestmark = pytest.mark.ros

NS = 1_000_000_000
START_NS = 1_700_000_000 * NS  # a realistic epoch stamp, far from zero
CLOCK = "rosgraph_msgs/msg/Clock"


def replay_command(bag: Path, *options: str) -> list[str]:
    return [VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay", str(bag), *options]


def clock_values_ns(listener: RawListener) -> list[int]:
    store = project_typestore()
    values = []
    for record in listener.on("/clock"):
        stamp = store.deserialize_cdr(record.raw, CLOCK).clock
        values.append(stamp.sec * NS + stamp.nanosec)
    return values


def test_replay_is_byte_equal_in_order_with_bag_time_on_clock(tmp_path: Path) -> None:
    """What arrives is what the bag holds, in order, with /clock on bag time. How closely the
    arrivals keep the scaled schedule is a wall-clock figure: test/bench/test_replay_schedule.py."""
    stamps = [START_NS + i * 50_000_000 for i in range(41)]  # 2.0 s of bag time
    written = write_bag(tmp_path / "bag", ["/a", "/b"], stamps, string_topic="/text")
    env = isolated_ros_env()
    topics = {"/a": POSE, "/b": POSE, "/text": STRING, "/clock": CLOCK}
    with RawListener(env, topics) as listener:
        result = subprocess.run(
            replay_command(tmp_path / "bag", "--rate", "2", "--wait-for-subscribers", "20"),
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == 0, result.stderr
        assert listener.wait_for(len(written), 30, topics=("/a", "/b", "/text")), result.stderr
        for topic in ("/a", "/b", "/text"):
            expected = [r.on_the_wire for r in written if r.topic == topic]
            assert [r.raw for r in listener.on(topic)] == expected, topic
        clock = clock_values_ns(listener)

    assert clock[0] == stamps[0], "playback starts the clock at the first message's bag time"
    assert all(later > earlier for earlier, later in pairwise(clock))
    assert stamps[0] <= min(clock) and max(clock) <= stamps[-1]
    assert "41 messages" in result.stderr and "/a" in result.stderr


def test_sqlite3_bag_topic_filter_and_unknown_types_are_skipped_with_a_warning(
    tmp_path: Path,
) -> None:
    stamps = [START_NS + i * 10_000_000 for i in range(20)]
    written = write_bag(
        tmp_path / "bag",
        ["/a", "/b"],
        stamps,
        storage=StoragePlugin.SQLITE3,
        string_topic="/text",
        foreign_topic="/marker",
    )
    env = isolated_ros_env()
    topics = {"/a": POSE, "/b": POSE, "/text": STRING, "/clock": CLOCK}
    with RawListener(env, topics) as listener:
        # "b" is relative: taken from the root namespace, like ros2 bag play does.
        options = ["--topics", "b", "/marker", "--rate", "5", "--clock-hz", "0"]
        result = subprocess.run(
            replay_command(tmp_path / "bag", *options, "--wait-for-subscribers", "20"),
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == 0, result.stderr
        expected = [r.on_the_wire for r in written if r.topic == "/b"]
        assert listener.wait_for(len(expected), 5, topics=("/b",)), result.stderr
        time.sleep(0.3)  # anything else that was (wrongly) sent would have arrived by now
        assert [r.raw for r in listener.on("/b")] == expected
        for silent in ("/a", "/text", "/clock"):
            assert listener.on(silent) == [], silent
    assert "warning" in result.stderr and FOREIGN in result.stderr and "/marker" in result.stderr


def test_loop_repeats_the_bag_and_restarts_the_clock_with_it_and_ctrl_c_exits_0(
    tmp_path: Path,
) -> None:
    stamps = [START_NS + i * 40_000_000 for i in range(5)]
    written = write_bag(tmp_path / "bag", ["/a"], stamps)
    env = isolated_ros_env()
    with RawListener(env, {"/a": POSE, "/clock": CLOCK}) as listener:
        player = subprocess.Popen(
            replay_command(tmp_path / "bag", "--loop", "--wait-for-subscribers", "20"),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            looped = listener.wait_for(3 * len(written), 30, topics=("/a",))
            player.send_signal(signal.SIGINT)
            _out, err = player.communicate(timeout=20)
        finally:
            player.kill()
        assert looped, err
        received = [r.raw for r in listener.on("/a")]
        clock = clock_values_ns(listener)
    assert player.returncode == 0, err
    assert "Traceback" not in err and "stopped" in err
    assert received == [written[i % len(written)].on_the_wire for i in range(len(received))]
    # The clock runs through the bag's times and jumps back to its start for every new pass.
    assert stamps[0] <= min(clock) and max(clock) <= stamps[-1]
    restarts = [i for i, (a, b) in enumerate(pairwise(clock), start=1) if b < a]
    assert len(restarts) >= 2, "three passes were played"
    assert all(clock[i] == stamps[0] for i in restarts)
    passes = [clock[i:j] for i, j in pairwise([0, *restarts, len(clock)])]
    assert all(later > earlier for run in passes for earlier, later in pairwise(run))


def test_sigterm_stops_a_long_replay_cleanly(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", ["/a"], [START_NS + i * 5 * NS for i in range(3)])
    player = subprocess.Popen(
        replay_command(tmp_path / "bag"),
        env=isolated_ros_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert player.stderr is not None
        banner = player.stderr.readline()  # printed once the player is on the graph
        assert "playing 1 topics" in banner, banner
        started = time.monotonic()
        player.send_signal(signal.SIGTERM)
        _out, err = player.communicate(timeout=20)
    finally:
        player.kill()
    assert player.returncode == 0, err
    assert time.monotonic() - started < 10, "stopped before the 10 s bag ended"
    assert "Traceback" not in err and "stopped" in err


# -- errors found before joining the graph (in this process, through the CLI entry point) --


def truncate(file: Path) -> None:
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2])


def test_a_bag_without_any_publishable_topic_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_bag(tmp_path / "bag", [], [START_NS], foreign_topic="/marker")
    assert main(["replay", str(tmp_path / "bag")]) == 2
    err = capsys.readouterr().err
    assert "nothing to play" in err and FOREIGN in err


def test_missing_bag_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(tmp_path / "nothing_here")]) == 2
    err = capsys.readouterr().err
    assert "nothing_here" in err and "no such bag" in err


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_truncated_bag_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], storage: StoragePlugin
) -> None:
    write_bag(tmp_path / "bag", ["/a"], [START_NS + i for i in range(200)], storage=storage)
    (data_file,) = [f for f in (tmp_path / "bag").iterdir() if f.suffix in (".mcap", ".db3")]
    truncate(data_file)
    assert main(["replay", str(tmp_path / "bag")]) == 2
    err = capsys.readouterr().err
    assert "cannot read the bag" in err and str(tmp_path / "bag") in err


def test_unknown_topic_is_an_error_listing_the_bags_topics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_bag(tmp_path / "bag", ["/a", "/b"], [START_NS], string_topic="/text")
    assert main(["replay", str(tmp_path / "bag"), "--topics", "/a", "/nope"]) == 2
    err = capsys.readouterr().err
    assert "/nope" in err
    for topic, msgtype in (("/a", POSE), ("/b", POSE), ("/text", STRING)):
        assert f"{topic}  [{msgtype}]" in err


@pytest.mark.parametrize("option", [["--rate", "0"], ["--rate", "-1"], ["--clock-hz", "-5"]])
def test_bad_options_are_clear_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: list[str]
) -> None:
    write_bag(tmp_path / "bag", ["/a"], [START_NS])
    assert main(["replay", str(tmp_path / "bag"), *option]) == 2
    assert option[0] in capsys.readouterr().err


class RecordingNode:
    """Stands in for an rclpy node: keeps what the player asks to create."""

    def __init__(self) -> None:
        self.publishers: dict[str, Any] = {}

    def create_publisher(self, msg_type: type, topic: str, qos: Any) -> object:
        self.publishers[topic] = (msg_type, qos)
        return object()


def test_publishers_are_reliable_and_latched_topics_stay_transient_local(tmp_path: Path) -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    store = project_typestore()
    latched = Qos(
        QosHistory.KEEP_LAST,
        1,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        QosTime(0, 0),
        QosTime(0, 0),
        QosLiveliness.AUTOMATIC,
        QosTime(0, 0),
        False,
    )
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        plain = writer.add_connection("/a", POSE, typestore=store)
        static = writer.add_connection(
            "/static", STRING, typestore=store, offered_qos_profiles=[latched]
        )
        writer.write(plain, START_NS, pose_cdr(store, START_NS, "world", 1.0))
        writer.write(static, START_NS, bytes(store.serialize_cdr(store.types[STRING]("x"), STRING)))

    node = RecordingNode()
    with opened_selection(tmp_path / "bag") as selection:
        assert [t.transient_local for t in selection.topics] == [False, True]
        BagPlayer(node, selection, PlaybackOptions(), threading.Event())
    durability = {topic: qos.durability for topic, (_cls, qos) in node.publishers.items()}
    assert durability == {
        "/a": DurabilityPolicy.VOLATILE,
        "/static": DurabilityPolicy.TRANSIENT_LOCAL,
        "/clock": DurabilityPolicy.VOLATILE,
    }
    assert all(
        qos.reliability == ReliabilityPolicy.RELIABLE for _cls, qos in node.publishers.values()
    )
    assert node.publishers["/a"][0].__name__ == "PoseStamped"


def test_a_damaged_bag_is_refused_before_anything_is_published(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """4 KB flipped at a third of the shipped demo bag (rosbags reads past it silently)."""
    bag = damaged_copy(REPO / "bags" / "assembly_demo", tmp_path / "bag")
    assert main(["replay", str(bag)]) == 2
    err = capsys.readouterr().err
    assert "damaged bag" in err and "--allow-damaged" in err and "Traceback" not in err


def test_a_folder_without_metadata_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "bag").mkdir()
    assert main(["replay", str(tmp_path / "bag")]) == 2
    err = capsys.readouterr().err
    assert "cannot read the bag" in err and "metadata" in err and "Traceback" not in err


def test_a_bag_cannot_choose_what_is_imported(monkeypatch: pytest.MonkeyPatch) -> None:
    """Resolving a type imports a module: only the message packages the suite knows."""
    imported: list[str] = []
    real_import = importlib.import_module

    def spy(name: str, *args: object) -> object:
        imported.append(name)
        return real_import(name, *args)

    monkeypatch.setattr(importlib, "import_module", spy)
    for bad in ("this/msg/Zen", "os/msg/Path", "geometry_msgs/srv/PoseStamped", "std_msgs/msg/x"):
        assert message_class(bad) is None
    assert imported == []
    assert message_class("geometry_msgs/msg/PoseStamped") is not None
    assert imported == ["geometry_msgs.msg"]


def test_a_subscriber_of_another_type_is_reported_not_waited_for(tmp_path: Path) -> None:
    """A node that subscribes a bag topic with another type never matches: the replay says so
    at once instead of waiting out --wait-for-subscribers."""
    write_bag(tmp_path / "bag", ["/a"], [START_NS + i * 10_000_000 for i in range(5)])
    env = isolated_ros_env()
    with RawListener(env, {"/a": STRING}):
        started = time.monotonic()
        result = subprocess.run(
            replay_command(tmp_path / "bag", "--wait-for-subscribers", "30", "--clock-hz", "0"),
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        waited = time.monotonic() - started
    assert result.returncode == 0, result.stderr
    assert "type mismatch" in result.stderr and "std_msgs/msg/String" in result.stderr
    assert waited < 20  # not the 30 s wait
