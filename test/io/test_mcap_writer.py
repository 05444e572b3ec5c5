"""The batch MCAP writer, read back with rosbags' reader and with the `mcap` package's (two
independent implementations; the latter checks every chunk's CRC)."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Footer
from mcap.stream_reader import CRCValidationError, StreamReader
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability

import interaction_segmenter.io.mcap.writer as mcap_file
from interaction_segmenter.io.bag_source import opened_selection
from interaction_segmenter.io.mcap.writer import McapFile, MessageBatch
from interaction_segmenter.io.typestore import project_typestore

STORE = project_typestore()
STRING = "std_msgs/msg/String"
POINT = "geometry_msgs/msg/Point"


def string_cdr(text: str) -> bytes:
    return bytes(STORE.serialize_cdr(STORE.types[STRING](data=text), STRING))


def point_rows(values: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            np.frombuffer(bytes(STORE.serialize_cdr(STORE.types[POINT](*v), POINT)), dtype=np.uint8)
            for v in values
        ]
    )


@pytest.mark.parametrize("compress", [True, False])
def test_every_message_reads_back_in_order_with_its_topic_time_and_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, compress: bool
) -> None:
    monkeypatch.setattr(mcap_file, "CHUNK_BYTES", 700)  # many chunks, some of one message
    rng = np.random.default_rng(3)
    path = tmp_path / "out.mcap"
    expected: list[tuple[str, int, bytes]] = []
    with McapFile(path, compress=compress) as out:
        points = out.add_channel("/points", POINT)
        more = out.add_channel("/more_points", POINT)
        text = out.add_channel("/text", STRING, latched=True)
        for batch_index in range(4):
            batch = MessageBatch()
            frames = 1_000_000_000 * batch_index + 10_000_000 * np.arange(25)
            values = rng.normal(size=(25, 3))
            rows = point_rows(values)
            seen = rng.random(25) < 0.8
            # Added out of time order: the batch orders by (log time, rank, order added).
            batch.add(more, frames[::-1], rows[::-1], rank=1)
            batch.add(points, frames[seen], rows[seen], rank=0)
            words = [f"frame {batch_index}-{k}" + "!" * k for k in range(0, 25, 6)]
            for k, word in zip(range(0, 25, 6), words, strict=True):
                batch.add_bytes(text, int(frames[k]), string_cdr(word), rank=2)
            out.write(batch)
            for k in range(25):
                if seen[k]:
                    expected.append(("/points", int(frames[k]), rows[k].tobytes()))
                expected.append(("/more_points", int(frames[k]), rows[k].tobytes()))
                if k % 6 == 0:
                    expected.append(("/text", int(frames[k]), string_cdr(words[k // 6])))
    assert path.is_file()

    with AnyReader([path], default_typestore=STORE) as reader:
        got = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        durability = {
            c.topic: [q.durability for q in c.ext.offered_qos_profiles] for c in reader.connections
        }
        # The stored definitions alone decode the messages (no default type store needed).
        decoded = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages()]
    assert [(t, s) for t, s, _ in got] == [(t, s) for t, s, _ in expected]
    assert got == expected
    assert types == {"/points": POINT, "/more_points": POINT, "/text": STRING}
    assert counts == {
        topic: sum(1 for t, _, _ in expected if t == topic)
        for topic in ("/points", "/more_points", "/text")
    }
    # The mcap package reads the same messages, checking each chunk's CRC as it decompresses.
    with path.open("rb") as file:
        reader = make_reader(file, validate_crcs=True)
        channels = {c.id: c.topic for c in reader.get_summary().channels.values()}
        peer = [(channels[m.channel_id], m.log_time, m.data) for _, _, m in reader.iter_messages()]
    assert peer == expected
    assert_crcs_written_and_right(path)
    assert durability["/text"] == [QosDurability.TRANSIENT_LOCAL]
    assert durability["/points"] == []
    assert decoded[0].x == pytest.approx(float(np.frombuffer(expected[0][2][4:12], "<f8")[0]))
    # The replay's reader sees the same topics, transient-local where latched, none lost.
    with opened_selection(path) as selection:
        assert {t.name: t.transient_local for t in selection.topics} == {
            "/more_points": False,
            "/points": False,
            "/text": True,
        }


def assert_crcs_written_and_right(path: Path) -> None:
    """Every chunk has a CRC (not 0), and the mcap package finds it right; the footer's CRC is
    that of the summary section and the footer's fields before it (MCAP specification)."""
    data = path.read_bytes()
    with path.open("rb") as file:
        records = list(StreamReader(file, emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    footer = next(r for r in records if isinstance(r, Footer))
    assert chunks and all(chunk.uncompressed_crc != 0 for chunk in chunks)
    with path.open("rb") as file:
        assert sum(1 for _ in StreamReader(file, validate_crcs=True).records) > len(chunks)
    footer_at = len(data) - 8 - 29
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start : footer_at + 25]) != 0


def test_a_flipped_byte_in_a_chunk_fails_its_crc(tmp_path: Path) -> None:
    """The chunk CRC is the one of its records: one flipped bit in a message of an
    uncompressed chunk is caught by the mcap package's check (and the bulk reader's)."""
    path = tmp_path / "out.mcap"
    with McapFile(path, compress=False) as out:
        channel = out.add_channel("/text", STRING)
        batch = MessageBatch()
        for k in range(50):
            batch.add_bytes(channel, 1_000 * k, string_cdr(f"message {k:03d}"))
        out.write(batch)
    data = bytearray(path.read_bytes())
    at = data.index(b"message 025")
    data[at] ^= 0x01
    path.write_bytes(bytes(data))
    with path.open("rb") as file, pytest.raises(CRCValidationError):
        list(StreamReader(file, validate_crcs=True).records)


def test_time_must_not_go_back_and_channels_come_first(tmp_path: Path) -> None:
    with McapFile(tmp_path / "a.mcap") as out:
        channel = out.add_channel("/text", STRING)
        batch = MessageBatch()
        batch.add_bytes(channel, 2_000, string_cdr("late"))
        out.write(batch)
        earlier = MessageBatch()
        earlier.add_bytes(channel, 1_000, string_cdr("early"))
        with pytest.raises(ValueError, match="non-decreasing log time"):
            out.write(earlier)
        with pytest.raises(ValueError, match="before writing messages"):
            out.add_channel("/other", STRING)


def test_an_empty_file_is_a_valid_bag(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    with McapFile(path) as out:
        out.add_channel("/text", STRING)
    with AnyReader([path], default_typestore=STORE) as reader:
        assert [c.topic for c in reader.connections] == ["/text"]
        assert list(reader.messages()) == []


def _string_batches(channels: list[int], count: int) -> list[MessageBatch]:
    batches = []
    for index in range(count):
        batch = MessageBatch()
        for k, channel in enumerate(channels):
            for m in range(index % 3 + k):  # batches of different sizes, some channels empty
                batch.add_bytes(channel, 1_000 * index + m, string_cdr(f"{index}/{k}/{m}" * m))
        batches.append(batch)
    return batches


def _write(path: Path, batches: list[MessageBatch], part: bool = False) -> mcap_file.McapPart:
    out = McapFile(path, part=part)
    channels = [out.add_channel(topic, STRING) for topic in ("/a", "/b", "/c")]
    assert channels == [1, 2, 3]
    for batch in batches:
        out.write(batch)
    if part:
        return out.close_part()
    out.close()
    return None  # type: ignore[return-value]


@pytest.mark.parametrize(("cut", "in_kernel"), [(0, True), (3, True), (7, False), (10, True)])
def test_a_file_written_in_two_parts_is_the_file_written_in_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cut: int, in_kernel: bool
) -> None:
    """The earlier batches written here, the later ones as a part appended: the same bytes
    as one writer of every batch (chunk indexes, message indexes and statistics included);
    the part copied by the kernel, or through Python where the kernel cannot."""
    monkeypatch.setattr(mcap_file, "CHUNK_BYTES", 300)  # several chunks per batch
    if not in_kernel:

        def refused(*args: object) -> int:
            raise OSError(18, "Invalid cross-device link")

        monkeypatch.setattr(mcap_file.os, "copy_file_range", refused)
    batches = _string_batches([1, 2, 3], 10)
    _write(tmp_path / "whole.mcap", batches)
    part = _write(tmp_path / "later.part", batches[cut:], part=True)
    with McapFile(tmp_path / "joined.mcap") as out:
        for topic in ("/a", "/b", "/c"):
            out.add_channel(topic, STRING)
        for batch in batches[:cut]:
            out.write(batch)
        out.append(part)
    joined = (tmp_path / "joined.mcap").read_bytes()
    assert joined == (tmp_path / "whole.mcap").read_bytes()
    assert_crcs_written_and_right(tmp_path / "joined.mcap")
    with AnyReader([tmp_path / "joined.mcap"], default_typestore=STORE) as reader:
        assert sum(1 for _ in reader.messages()) == sum(len(b.rows) for b in batches) > 0


def test_a_part_must_not_go_back_in_time(tmp_path: Path) -> None:
    batches = _string_batches([1, 2, 3], 6)
    part = _write(tmp_path / "early.part", batches[:2], part=True)
    with McapFile(tmp_path / "x.mcap") as out:
        for topic in ("/a", "/b", "/c"):
            out.add_channel(topic, STRING)
        out.write(batches[4])
        with pytest.raises(ValueError, match="at or after the last log time"):
            out.append(part)
