"""Raw messages of an indexed MCAP bag in bulk: what `rosbags.rosbag2.Reader.messages` yields,
in the same order, without a Python step per message.

Why this is hand-written: rosbags reads a chunk record by record in Python (a few
microseconds per message: 3-4 s of the 1.1 million messages of a 10-minute, 16-body, 120 Hz
recording, the largest part of `analyze`). An MCAP file that has a summary lists, for every
chunk, a message index per channel: the log time and the byte offset of each of its messages
in the decompressed chunk (MCAP specification, "Message Index" and "Chunk Index"). So the
file's own summary is read (`io.mcap.summary`), a chunk is decompressed and checked (size, and
its CRC where the writer gave one), the message headers at the indexed offsets are read with
numpy, and the messages stay where they are: one `io.packed.PackedMessages` per topic, no bytes
object per message. Of rosbags only the public API is used (the bag's path, compression mode
and connections): its storage files are found from the bag's metadata.yaml.

The order is rosbags': storage file by storage file; within one, by log time, ties by chunk
(file offset) and then by position in the chunk (rosbags merges the chunks, each sorted
stably by log time); only messages whose log time lies in their chunk's declared time range.
Anything else declines (returns None, and the caller reads with rosbags): not MCAP, a
compressed bag (per file or per message), no chunk index, message index or statistics, chunks
compressed other than by zstd, an indexed record that is not the message the index says, or
message counts that differ from the file's statistics.
"""

from __future__ import annotations

import sys
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
import yaml
from numpy.typing import NDArray
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader

from interaction_segmenter.io.mcap.records import (
    CHUNK_CRC_AT,
    CHUNK_FIXED,
    MESSAGE_FIELDS,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    RECORD_HEADER,
    ChunkEntry,
)
from interaction_segmenter.io.mcap.summary import Summary, read_summary
from interaction_segmenter.io.packed import PackedMessages

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd


@dataclass
class BulkMessages:
    """Per connection id (of the caller's connections): log times (ns) and raw bytes."""

    receive_ns: dict[int, list[int]]
    data: dict[int, PackedMessages]


def read_bulk(reader: Reader, connections: Sequence[Connection]) -> BulkMessages | None:
    """The raw messages of `connections` (of the open `reader`), or None (see the module
    docstring)."""
    if len({c.topic for c in connections}) != len(connections):
        return None  # one topic on several connections: rosbags interleaves them
    try:
        files = _mcap_files(reader)
        if files is None:
            return None
        parts = []
        for path in files:
            with path.open("rb") as file:
                part = _file_messages(file, connections)
            if part is None:
                return None
            parts.append(part)
    except Exception:  # a damaged chunk, an odd record: rosbags reads it and reports it
        return None
    receive_ns: dict[int, list[int]] = {c.id: [] for c in connections}
    data: dict[int, list[PackedMessages]] = {c.id: [] for c in connections}
    for part in parts:  # storage files one after the other, as rosbags reads them
        for cid, (times, messages) in part.items():
            receive_ns[cid] += times
            data[cid].append(messages)
    return BulkMessages(
        receive_ns, {cid: PackedMessages.concatenate(packs) for cid, packs in data.items()}
    )


def _mcap_files(reader: Reader) -> list[Path] | None:
    """The bag's MCAP storage files, or None when it is not (only) MCAP or is compressed."""
    if reader.compression_mode:
        return None  # per file or per message: rosbags decompresses it
    path = Path(str(reader.path))
    if not path.is_dir():
        return [path] if path.suffix == ".mcap" else None
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    if info.get("storage_identifier") != "mcap":
        return None
    files = [path / name for name in info.get("relative_file_paths", [])]
    return files if files and all(f.suffix == ".mcap" for f in files) else None


def _file_messages(
    file: BinaryIO, connections: Sequence[Connection]
) -> dict[int, tuple[list[int], PackedMessages]] | None:
    """One MCAP file: per wanted connection id, its messages in rosbags' order."""
    summary = read_summary(file)
    if summary is None or not summary.chunks or not summary.has_statistics:
        return None  # no chunk index / statistics: rosbags scans the file
    # The file's channels that are the wanted connections (by topic and type).
    wanted: dict[int, int] = {}
    for own in summary.channels.values():
        for conn in connections:
            if conn.topic == own.topic and conn.msgtype == own.msgtype:
                wanted[own.id] = conn.id
                break
    if not wanted:
        return {}
    # The decompressed chunks, and per channel chunk by chunk (in file order): log times,
    # the chunk's file offset, the records' offsets, where the messages' bytes are.
    buffers: list[NDArray[np.uint8]] = []
    parts: dict[int, list[_ChunkPart]] = {cid: [] for cid in wanted}
    for chunk in sorted(summary.chunks, key=lambda c: c.offset):
        channels = [cid for cid, _ in chunk.message_indexes if cid in wanted]
        if not channels:
            continue
        raw = _chunk_records(file, chunk)
        if raw is None:
            return None
        file.seek(chunk.offset + chunk.length)
        indexes = _message_indexes(file.read(chunk.message_index_length), set(channels))
        if indexes is None:
            return None
        buffers.append(np.frombuffer(raw, dtype=np.uint8))
        for cid in channels:
            log_times, offsets = indexes.get(cid, (np.zeros(0, np.int64), np.zeros(0, np.int64)))
            starts, ends = _checked_records(raw, cid, log_times, offsets)
            if starts is None or ends is None:
                return None
            keep = (log_times >= chunk.start) & (log_times <= chunk.end)
            if not keep.all():
                starts, ends, log_times, offsets = (
                    starts[keep],
                    ends[keep],
                    log_times[keep],
                    offsets[keep],
                )
            parts[cid].append(
                _ChunkPart(log_times, chunk.offset, offsets, len(buffers) - 1, starts, ends)
            )
    return _ordered(summary, wanted, parts, buffers)


def _ordered(
    summary: Summary,
    wanted: dict[int, int],
    parts: dict[int, list[_ChunkPart]],
    buffers: list[NDArray[np.uint8]],
) -> dict[int, tuple[list[int], PackedMessages]] | None:
    out: dict[int, tuple[list[int], PackedMessages]] = {}
    for cid, conn_id in wanted.items():
        times, data = _in_rosbags_order(parts[cid], buffers)
        if len(data) != summary.message_counts.get(cid, 0):
            return None  # the index and the statistics disagree: let rosbags read it
        out[conn_id] = (times, data)
    return out


def _chunk_records(file: BinaryIO, chunk: ChunkEntry) -> bytes | None:
    """The decompressed records of `chunk`, checked against its size and CRC (None: a
    compression read here)."""
    if chunk.compression not in ("", "zstd"):
        return None
    file.seek(chunk.offset + CHUNK_CRC_AT)
    crc = int.from_bytes(file.read(4), "little")
    file.seek(chunk.offset + CHUNK_FIXED + len(chunk.compression.encode()))
    data = file.read(chunk.compressed_size)
    if len(data) != chunk.compressed_size:
        raise ValueError("chunk cut off")
    raw = zstd.decompress(data) if chunk.compression else data
    if len(raw) != chunk.raw_size:
        raise ValueError("chunk of another size than its index says")
    if crc and zlib.crc32(raw) != crc:
        raise ValueError("chunk CRC mismatch")
    return raw


@dataclass(frozen=True)
class _ChunkPart:
    """One channel's messages in one chunk."""

    log_times: NDArray[np.int64]
    chunk_offset: int  # of the chunk in the file
    offsets: NDArray[np.int64]  # of the records in the chunk
    buffer: int  # index of the decompressed chunk
    starts: NDArray[np.int64]  # of the messages' bytes in it
    ends: NDArray[np.int64]


def _in_rosbags_order(
    parts: list[_ChunkPart], buffers: list[NDArray[np.uint8]]
) -> tuple[list[int], PackedMessages]:
    """One channel's messages by (log time, chunk offset, position in the chunk); usually
    they already are (chunks in time order, messages in order within them)."""
    empty = np.zeros(0, dtype=np.int64)
    times = np.concatenate([empty, *(p.log_times for p in parts)])
    chunk = np.concatenate([empty, *(np.full(p.starts.size, p.buffer) for p in parts)])
    starts = np.concatenate([empty, *(p.starts for p in parts)])
    lengths = np.concatenate([empty, *(p.ends - p.starts for p in parts)])
    if times.size > 1 and not np.all(np.diff(times) > 0):
        offset = np.concatenate([np.full(p.starts.size, p.chunk_offset) for p in parts])
        position = np.concatenate([p.offsets for p in parts])
        order = np.lexsort((position, offset, times))
        times, chunk, starts, lengths = times[order], chunk[order], starts[order], lengths[order]
    return times.tolist(), PackedMessages(buffers, chunk, starts, lengths)


def _message_indexes(
    block: bytes, channels: set[int]
) -> dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] | None:
    """The message index records after a chunk: channel -> (log times, offsets)."""
    out = {}
    at = 0
    while at < len(block):
        if block[at] != OP_MESSAGE_INDEX or at + RECORD_HEADER > len(block):
            return None
        length = int.from_bytes(block[at + 1 : at + 9], "little")
        body = block[at + RECORD_HEADER : at + RECORD_HEADER + length]
        at += RECORD_HEADER + length
        if len(body) != length or length < 6:
            return None
        cid = int.from_bytes(body[0:2], "little")
        size = int.from_bytes(body[2:6], "little")
        if size % 16 or 6 + size > length:
            return None
        if cid in channels:
            pairs = np.frombuffer(body, dtype="<u8", count=size // 8, offset=6).reshape(-1, 2)
            out[cid] = (pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64))
    return out


def _checked_records(
    raw: bytes, cid: int, log_times: NDArray[np.int64], offsets: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]] | tuple[None, None]:
    """Where the messages' bytes are in the decompressed chunk, after checking that each
    indexed offset holds a message record of that channel and log time."""
    buffer = np.frombuffer(raw, dtype=np.uint8)
    head = RECORD_HEADER + MESSAGE_FIELDS
    if offsets.size == 0:
        return offsets, offsets
    if offsets.min() < 0 or offsets.max() + head > buffer.size:
        return None, None
    header = buffer[offsets[:, None] + np.arange(RECORD_HEADER + 14)]  # to the log time
    length = np.ascontiguousarray(header[:, 1:9]).view("<u8")[:, 0].astype(np.int64)
    channel = np.ascontiguousarray(header[:, 9:11]).view("<u2")[:, 0]
    log_time = np.ascontiguousarray(header[:, 15:23]).view("<u8")[:, 0].astype(np.int64)
    ends = offsets + RECORD_HEADER + length
    good = (
        (header[:, 0] == OP_MESSAGE)
        & (length >= MESSAGE_FIELDS)
        & (ends <= buffer.size)
        & (channel == cid)
        & (log_time == log_times)
    )
    if not good.all():
        return None, None
    return offsets + head, ends
