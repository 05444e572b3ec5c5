"""The bulk MCAP reader yields what rosbags' `Reader.messages` yields, in the same order, or
declines.

The truth is rosbags itself, reading the same file: the shipped bags (zstd chunks), and bags
written here to be awkward (messages out of time order, equal log times within and across
topics, many chunks, uncompressed and compressed). A file that the bulk path should not read
(sqlite3, a tampered message index, one topic on two connections) makes it decline, and the
bag reader then reads it with rosbags.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import ChunkIndex
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from interaction_segmenter.io.mcap.bulk import read_bulk
from interaction_segmenter.io.mcap.writer import McapFile, MessageBatch
from interaction_segmenter.io.typestore import project_typestore

REPO = Path(__file__).resolve().parents[2]
SHIPPED = sorted(p for p in (REPO / "bags").iterdir() if (p / "metadata.yaml").is_file())


def chunk_indexes(bag: Path) -> list[ChunkIndex]:
    """The chunk indexes of the bag's MCAP file, as the mcap package reads them."""
    with next(bag.glob("*.mcap")).open("rb") as file:
        summary = make_reader(file).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def rosbags_messages(bag: Path) -> dict[int, tuple[list[int], list[bytes]]]:
    with Reader(bag) as reader:
        out: dict[int, tuple[list[int], list[bytes]]] = {c.id: ([], []) for c in reader.connections}
        for connection, stamp, data in reader.messages(connections=reader.connections):
            out[connection.id][0].append(stamp)
            out[connection.id][1].append(data)
    return out


def bulk_messages(bag: Path) -> dict[int, tuple[list[int], list[bytes]]] | None:
    with Reader(bag) as reader:
        bulk = read_bulk(reader, reader.connections)
    if bulk is None:
        return None
    return {cid: (bulk.receive_ns[cid], list(bulk.data[cid])) for cid in bulk.data}


@pytest.mark.parametrize("bag", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_bags_read_in_bulk_equal_rosbags(bag: Path) -> None:
    got = bulk_messages(bag)
    assert got is not None, "an indexed MCAP bag: the bulk path reads it"
    assert got == rosbags_messages(bag)


def awkward_bag(path: Path, compressed: bool, seed: int = 0) -> Path:
    """Three topics, 6000 messages of 200-1200 bytes (several 1 MiB chunks), log times in a
    shuffled order with many repeats."""
    rng = np.random.default_rng(seed)
    store = project_typestore()
    writer = Writer(path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
    if compressed:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        connections = [
            writer.add_connection(f"/topic_{k}", "std_msgs/msg/String", typestore=store)
            for k in range(3)
        ]
        stamps = rng.integers(0, 400, 6000) * 1_000_000  # many equal log times
        stamps[::7] = np.sort(stamps[::7])
        for i, stamp in enumerate(stamps):
            connection = connections[int(rng.integers(3))]
            payload = bytes(rng.integers(0, 255, int(rng.integers(200, 1200)), dtype=np.uint8))
            writer.write(connection, int(stamp), bytes([i % 256]) + payload)
    return path


@pytest.mark.parametrize("compressed", [False, True])
def test_awkward_bags_read_in_bulk_equal_rosbags(tmp_path: Path, compressed: bool) -> None:
    bag = awkward_bag(tmp_path / "bag", compressed)
    assert len(chunk_indexes(bag)) > 3
    got = bulk_messages(bag)
    assert got is not None
    want = rosbags_messages(bag)
    assert got == want
    assert any(np.any(np.diff(times) < 0) for times, _ in want.values()) is False
    assert any(np.any(np.diff(times) == 0) for times, _ in want.values())  # ties were ordered


def test_a_tampered_message_index_declines(tmp_path: Path) -> None:
    bag = awkward_bag(tmp_path / "bag", compressed=False)
    mcap = next(bag.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    chunk = chunk_indexes(bag)[1]
    # The first message index record after the chunk: point its first entry elsewhere.
    at = chunk.chunk_start_offset + chunk.chunk_length
    assert data[at] == 0x07
    first_offset = at + 9 + 6 + 8
    data[first_offset : first_offset + 8] = (12345).to_bytes(8, "little")
    mcap.write_bytes(bytes(data))
    assert bulk_messages(bag) is None


def test_sqlite3_bags_decline(tmp_path: Path) -> None:
    store = project_typestore()
    bag = tmp_path / "bag"
    with Writer(bag, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.SQLITE3) as w:
        connection = w.add_connection("/a", "std_msgs/msg/String", typestore=store)
        w.write(connection, 1, b"\x00\x01\x00\x00\x02\x00\x00\x00a\x00")
    assert bulk_messages(bag) is None


def test_a_chunk_that_fails_its_crc_declines(tmp_path: Path) -> None:
    """A file of `io.mcap.writer` (chunk CRCs written) reads in bulk as rosbags reads it; with
    one bit flipped in a message the chunk's CRC fails and the bulk path declines."""
    store = project_typestore()
    path = tmp_path / "out.mcap"
    with McapFile(path, compress=False) as out:
        channel = out.add_channel("/text", "std_msgs/msg/String")
        batch = MessageBatch()
        for k in range(50):
            message = store.types["std_msgs/msg/String"](data=f"message {k:03d}")
            batch.add_bytes(
                channel, 1_000 * k, bytes(store.serialize_cdr(message, "std_msgs/msg/String"))
            )
        out.write(batch)
    assert bulk_messages(path) == rosbags_messages(path)
    data = bytearray(path.read_bytes())
    data[data.index(b"message 025")] ^= 0x01
    path.write_bytes(bytes(data))
    assert bulk_messages(path) is None
