"""io/bag_source: what a bag holds and its raw messages, in order, read ahead in a thread."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from rosbags.rosbag2 import StoragePlugin
from support.bags import POSE, STRING, write_bag

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.io.bag_source import (
    PREFETCH_BATCH,
    PREFETCH_BATCHES,
    Message,
    Prefetcher,
    opened_selection,
    read_messages,
)

START_NS = 1_700_000_000_000_000_000


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_a_bag_is_described_and_read_in_receive_time_order(
    tmp_path: Path, storage: StoragePlugin
) -> None:
    stamps = [START_NS + i * 1_000_000 for i in range(30)]
    written = write_bag(tmp_path / "bag", ["/b", "/a"], stamps, storage=storage, string_topic="/s")
    with opened_selection(tmp_path / "bag") as selection:
        info = selection.info
        assert [(t.name, t.msgtype, t.message_count) for t in info.topics] == [
            ("/a", POSE, 30),
            ("/b", POSE, 30),
            ("/s", STRING, 30),
        ]
        assert (info.start_ns, info.end_ns, info.message_count) == (stamps[0], stamps[-1], 90)
        read = list(read_messages(selection, {"/a", "/s"}))
    expected = [(r.topic, r.stamp_ns, r.raw) for r in written if r.topic in ("/a", "/s")]
    # Same stamp on both topics: the order between them is not part of the contract.
    assert sorted(read) == sorted(expected)
    assert [stamp for _topic, stamp, _raw in read] == sorted(s for _t, s, _r in expected)
    assert all(type(raw) is bytes for _topic, _stamp, raw in read)
    for topic in ("/a", "/s"):
        assert [r for t, _s, r in read if t == topic] == [r for t, _s, r in expected if t == topic]


def test_a_single_mcap_file_is_a_bag_too(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", ["/a"], [START_NS, START_NS + 5])
    (mcap,) = (tmp_path / "bag").glob("*.mcap")
    with opened_selection(mcap, ["/a"]) as selection:
        assert [t.name for t in selection.topics] == ["/a"]
        assert len(list(read_messages(selection, {"/a"}))) == 2


def test_topic_selection_keeps_the_given_order_and_rejects_unknown_names(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", ["/a", "/b"], [START_NS])
    with opened_selection(tmp_path / "bag", ["/b", "a", "/b"]) as selection:
        assert [t.name for t in selection.topics] == ["/b", "/a"]
    with (
        pytest.raises(FileFormatError, match=r"no topic /c in this bag; its topics are"),
        opened_selection(tmp_path / "bag", ["/c"]),
    ):
        pass


def numbered(count: int) -> Iterator[Message]:
    for index in range(count):
        yield "/t", index, index.to_bytes(4, "little")


def test_prefetcher_yields_everything_in_order_across_batches() -> None:
    count = 3 * PREFETCH_BATCH + 7
    prefetched = Prefetcher(numbered(count))
    try:
        assert list(prefetched) == list(numbered(count))
    finally:
        prefetched.close()


def test_prefetcher_hands_reading_errors_to_the_consumer() -> None:
    def failing() -> Iterator[Message]:
        yield from numbered(5)
        raise FileFormatError("bag: the bag is damaged")

    prefetched = Prefetcher(failing())
    try:
        with pytest.raises(FileFormatError, match="damaged"):
            list(prefetched)
    finally:
        prefetched.close()


def test_prefetcher_stops_reading_when_closed_early() -> None:
    produced = 0

    def endless() -> Iterator[Message]:
        nonlocal produced
        while True:
            produced += 1
            yield "/t", produced, b"x"

    prefetched = Prefetcher(endless())
    first = next(iter(prefetched))
    prefetched.close()
    assert first == ("/t", 1, b"x")
    assert not prefetched._thread.is_alive()
    # Reading ahead is bounded by the queue (plus the batch being filled and the one put).
    assert produced <= (PREFETCH_BATCHES + 2) * PREFETCH_BATCH
