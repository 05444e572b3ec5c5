"""One ROS 2 MCAP file written in numpy batches (results.mcap: over a million messages).

Why not rosbags' `Writer` (used for every other bag here) or the `mcap` package: both write
one message per Python call, about 5 us each with their index bookkeeping (measured on this
project's machine: 5.4 us for rosbags 0.11.9 and for mcap 1.6.0 with 22 channels), and the
results file of a 10-minute 16-body recording holds 1.4 million messages. Fed the same encoded
messages, rosbags' Writer took 10.5-11.7 s for that file and this writer 5.2-5.7 s, encoding
included (docs/foxglove.md). Here the messages of a batch (fixed-size CDR rows from
`io.cdr_template`, plus a few single messages) are laid out as MCAP records with a handful of
numpy operations and one join, so writing costs little more than the zstd compression.

The file follows the MCAP specification (mcap.dev, format version 0) with the ROS 2
conventions rosbag2 uses, so rosbags, Foxglove and `ros2 bag play FILE.mcap` read it:

* header profile ``ros2``; one schema per message type (encoding ``ros2msg``, the definition
  text rosbags generates from the project type store), one channel per topic (encoding
  ``cdr``; metadata ``offered_qos_profiles`` as rosbag2 writes it, and ``topic_type_hash``);
* schemas and channels at the start of the data section; then chunks of up to `CHUNK_BYTES`
  of message records (zstd-compressed unless ``compress=False``), each followed by its
  message index records (log time, offset) per channel;
* a summary section (schemas, channels, chunk indexes, statistics, summary offsets) and the
  footer, so readers seek by index. Each chunk carries the CRC-32 of its records and the footer
  that of the summary; the data section's CRC is 0 ("not computed", allowed by the spec, and the
  `mcap` package's writer default), as it would need the bytes of both processes' parts.

Messages must be written in non-decreasing log time across batches; within a batch they are
ordered by (log time, rank, order of adding), so a caller lays out each frame's topics in a
fixed order. The tests read every file written here back with rosbags' reader and with the
`mcap` package's (two independent implementations; the latter checks the CRCs) and compare each
message.

API
---
``with McapFile(path, compress=True) as out``: ``out.add_channel(topic, msgtype, latched=False)
-> id``; ``batch = MessageBatch()``, ``batch.add(channel, log_ns, rows, rank)`` (rows: (n, L)
uint8, one message per row) / ``batch.add_bytes(channel, log_ns, data, rank)``;
``out.write(batch)``. The file is complete when the block ends without an error.

Two processes can write one file: one writes the later stretch of messages as a part
(``McapFile(other_path, part=True)``, the same channels, ``close_part() -> McapPart``), the
other the earlier stretch and then ``out.append(part)``, which copies the part's chunks and
takes their index entries, shifted to where they land. Cut between batches, the file is the
same, byte for byte, as one process writing every batch.
"""

from __future__ import annotations

import os
import shutil
import struct
import sys
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

import numpy as np
import yaml
from numpy.typing import NDArray
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime as _QosTime
from rosbags.rosbag2.metadata import dump_qos_v9

from interaction_segmenter.io.mcap.records import (
    INDEX_ENTRY,
    MAGIC,
    MESSAGE_HEADER,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    OP_SUMMARY_OFFSET,
    ChunkEntry,
    record,
    string,
    string_map,
)
from interaction_segmenter.io.typestore import project_typestore

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:  # the backport rosbags itself compresses MCAP chunks with
    from backports import zstd

CHUNK_BYTES = 4 << 20  # uncompressed message records per chunk (Foxglove reads ~MB chunks)
LIBRARY = "interaction_segmenter"
# Level -1 (zstd's first fast level): on the 837 MB of message records of the analyze
# benchmark's results.mcap as small as levels 1 and 3 (134.6, 135.3, 134.8 MB) and faster
# (0.82, 1.00, 1.77-2.07 s); level -2 makes 11 % more bytes for 14 % less time.
ZSTD_LEVEL = -1
LATCHED_QOS = Qos(  # as the node's latched publishers: /constraints, /tf_static
    QosHistory.KEEP_LAST,
    1,
    QosReliability.RELIABLE,
    QosDurability.TRANSIENT_LOCAL,
    _QosTime(0, 0),
    _QosTime(0, 0),
    QosLiveliness.AUTOMATIC,
    _QosTime(0, 0),
    False,
)


@dataclass
class MessageBatch:
    """Messages to write, each part a set of rows of one size (see the module docstring)."""

    channels: list[NDArray[np.uint16]] = field(default_factory=list)
    log_ns: list[NDArray[np.int64]] = field(default_factory=list)
    ranks: list[NDArray[np.int64]] = field(default_factory=list)
    rows: list[NDArray[np.uint8]] = field(default_factory=list)

    def add(
        self, channel: int, log_ns: NDArray[np.int64], rows: NDArray[np.uint8], rank: int = 0
    ) -> None:
        rows = np.asarray(rows, dtype=np.uint8)
        if rows.ndim != 2 or len(rows) != len(log_ns):
            raise ValueError(f"rows {rows.shape} for {len(log_ns)} log times")
        if len(rows):
            self.channels.append(np.full(len(rows), channel, dtype=np.uint16))
            self.log_ns.append(np.asarray(log_ns, dtype=np.int64))
            self.ranks.append(np.full(len(rows), rank, dtype=np.int64))
            self.rows.append(rows)

    def add_bytes(self, channel: int, log_ns: int, data: bytes, rank: int = 0) -> None:
        self.add(channel, np.array([log_ns]), np.frombuffer(data, dtype=np.uint8)[None, :], rank)


def _copy_file_into(source: Path, target: BinaryIO, at: int) -> None:
    """The bytes of `source` written into `target` from offset `at` on (its end), in the kernel
    where it can (copy_file_range: a tenth of the time of copying through Python buffers)."""
    size = source.stat().st_size
    copied = 0
    with source.open("rb") as reader:
        try:
            while copied < size:
                step = os.copy_file_range(
                    reader.fileno(), target.fileno(), size - copied, copied, at + copied
                )
                if step == 0:
                    break
                copied += step
        except (AttributeError, OSError):  # no copy_file_range here (platform, file system)
            pass
        target.seek(at + copied)
        reader.seek(copied)
        shutil.copyfileobj(reader, target, 8 << 20)  # whatever is left


@dataclass(frozen=True)
class McapPart:
    """The chunks a `McapFile(..., part=True)` wrote to its own file (no header, schemas or
    summary), with what the whole file's summary needs of them: `McapFile.append` takes it."""

    path: Path
    chunks: tuple[ChunkEntry, ...]
    counts: dict[int, int]  # messages per channel
    first_log: int  # of the first and last message written (log times are non-decreasing)
    last_log: int


class McapFile:
    """Writes one MCAP file (see the module docstring); with `part=True`, only the chunks of a
    stretch of it, for a whole file to `append` (the part's channels must be added in the same
    order as the whole file's, so that their ids agree)."""

    def __init__(self, path: str | Path, *, compress: bool = True, part: bool = False) -> None:
        self.path = Path(path)
        self.compress = compress
        self.part = part
        self._file: BinaryIO = self.path.open("wb")
        self._store = project_typestore()
        self._schemas: dict[str, int] = {}
        self._schema_records: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._topics: set[str] = set()
        self._counts: dict[int, int] = {}
        self._chunks: list[ChunkEntry] = []
        self._first_log: int | None = None
        self._last_log = -(2**63)
        self._data_started = False
        if not part:
            self._file.write(MAGIC + record(OP_HEADER, string("ros2") + string(LIBRARY)))

    def __enter__(self) -> McapFile:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if kind is None and not self.part:
            self.close()
        else:  # an error, or a part (closed by close_part; closing again does nothing)
            self._file.close()

    def add_channel(self, topic: str, msgtype: str, latched: bool = False) -> int:
        """A channel (topic) of `msgtype`, before any message is written; returns its id."""
        if self._data_started:
            raise ValueError("add every channel before writing messages")
        if topic in self._topics:
            raise ValueError(f"topic {topic} added twice")
        self._topics.add(topic)
        if msgtype not in self._schemas:
            schema_id = len(self._schemas) + 1
            self._schemas[msgtype] = schema_id
            definition, _ = self._store.generate_msgdef(msgtype, ros_version=2)
            content = (
                struct.pack("<H", schema_id)
                + string(msgtype)
                + string("ros2msg")
                + string(definition)  # bytes field: u32 length + data, as a string
            )
            self._schema_records.append(record(OP_SCHEMA, content))
        channel_id = len(self._counts) + 1
        qos = yaml.safe_dump(
            dump_qos_v9([LATCHED_QOS] if latched else []), default_flow_style=False
        )
        metadata = {
            "offered_qos_profiles": qos.strip(),
            "topic_type_hash": self._store.hash_rihs01(msgtype),
        }
        content = (
            struct.pack("<HH", channel_id, self._schemas[msgtype])
            + string(topic)
            + string("cdr")
            + string_map(metadata)
        )
        self._channel_records.append(record(OP_CHANNEL, content))
        self._counts[channel_id] = 0
        return channel_id

    # --- messages ----------------------------------------------------------------------

    def write(self, batch: MessageBatch) -> None:
        if not batch.rows:
            return
        self._start_data()
        channels = np.concatenate(batch.channels)
        log_ns = np.concatenate(batch.log_ns)
        ranks = np.concatenate(batch.ranks)
        order = np.lexsort((np.arange(len(log_ns)), ranks, log_ns))
        position = np.empty_like(order)
        position[order] = np.arange(len(order))  # where each added message goes
        sizes = np.concatenate([np.full(len(r), r.shape[1], dtype=np.int64) for r in batch.rows])
        record_sizes = sizes[order] + MESSAGE_HEADER.itemsize
        starts = np.concatenate([[0], np.cumsum(record_sizes)])
        ordered_log = log_ns[order]
        if ordered_log[0] < self._last_log:
            raise ValueError("messages must be written in non-decreasing log time")
        header = np.zeros(len(order), dtype=MESSAGE_HEADER)
        header["op"] = OP_MESSAGE
        header["length"] = record_sizes - 9  # the record's content after opcode and length
        header["channel"] = channels[order]
        header["log"] = ordered_log
        header["publish"] = ordered_log
        # Header and data of each message, in order, joined in one copy: every row is a view
        # (no per-message encoding), and bytes.join copies at memory speed.
        rows = [row for part in batch.rows for row in part]
        pieces: list[object] = [None] * (2 * len(order))
        pieces[0::2] = list(header.view(np.uint8).reshape(len(order), -1))
        pieces[1::2] = [rows[i] for i in order.tolist()]
        buffer = np.frombuffer(b"".join(pieces), dtype=np.uint8)  # type: ignore[arg-type]
        self._write_chunks(buffer, starts, channels[order], ordered_log)
        if self._first_log is None:
            self._first_log = int(ordered_log[0])
        self._last_log = int(ordered_log[-1])

    def _start_data(self) -> None:
        """Schemas and channels go before the first chunk (in a part: the whole file's)."""
        if not self._data_started:
            if not self.part:
                self._file.write(b"".join(self._schema_records + self._channel_records))
            self._data_started = True

    def append(self, part: McapPart) -> None:
        """The chunks of `part` (written after everything written so far), copied here."""
        if part.chunks and part.first_log < self._last_log:
            raise ValueError("a part must start at or after the last log time written")
        if set(part.counts) - set(self._counts):
            raise ValueError("the part has channels this file does not have")
        self._start_data()
        self._file.flush()
        base = self._file.tell()
        _copy_file_into(part.path, self._file, base)
        self._chunks += [chunk.shifted(base) for chunk in part.chunks]
        for channel, count in part.counts.items():
            self._counts[channel] += count
        if self._first_log is None and part.chunks:
            self._first_log = part.first_log
        self._last_log = max(self._last_log, part.last_log)

    def close_part(self) -> McapPart:
        """Close a part file and say what it holds (for `append`)."""
        if not self.part:
            raise ValueError("close_part is for McapFile(..., part=True)")
        self._file.close()
        first = self._first_log if self._first_log is not None else self._last_log
        return McapPart(self.path, tuple(self._chunks), dict(self._counts), first, self._last_log)

    def _write_chunks(
        self,
        buffer: NDArray[np.uint8],
        starts: NDArray[np.int64],
        channels: NDArray[np.uint16],
        log_ns: NDArray[np.int64],
    ) -> None:
        """Cut the laid-out records into chunks of at most CHUNK_BYTES (at least one message)."""
        n = len(log_ns)
        begin = 0
        while begin < n:
            limit = starts[begin] + CHUNK_BYTES
            end = max(begin + 1, int(np.searchsorted(starts, limit, side="right")) - 1)
            end = min(end, n)
            self._chunk(
                buffer[starts[begin] : starts[end]],
                starts[begin:end] - starts[begin],
                channels[begin:end],
                log_ns[begin:end],
            )
            begin = end

    def _chunk(
        self,
        records: NDArray[np.uint8],
        offsets: NDArray[np.int64],
        channels: NDArray[np.uint16],
        log_ns: NDArray[np.int64],
    ) -> None:
        raw = records.tobytes()
        compression = "zstd" if self.compress else ""
        data = zstd.compress(raw, level=ZSTD_LEVEL) if self.compress else raw
        start, end = int(log_ns.min()), int(log_ns.max())
        content = (
            struct.pack("<QQQI", start, end, len(raw), zlib.crc32(raw))
            + string(compression)
            + struct.pack("<Q", len(data))
            + data
        )
        chunk_start = self._file.tell()
        self._file.write(record(OP_CHUNK, content))
        chunk_length = self._file.tell() - chunk_start
        message_indexes = []
        index_records = []
        position = self._file.tell()
        by_channel = np.argsort(channels, kind="stable")
        ids, first = np.unique(channels[by_channel], return_index=True)
        bounds = [*first.tolist(), len(by_channel)]
        for k, channel in enumerate(ids.tolist()):
            members = by_channel[bounds[k] : bounds[k + 1]]
            entries = np.empty(len(members), dtype=INDEX_ENTRY)
            entries["log"] = log_ns[members]
            entries["offset"] = offsets[members]
            body = entries.tobytes()
            index = record(OP_MESSAGE_INDEX, struct.pack("<HI", channel, len(body)) + body)
            message_indexes.append((channel, position))
            index_records.append(index)
            position += len(index)
            self._counts[channel] += len(members)
        indexes = b"".join(index_records)
        self._file.write(indexes)
        self._chunks.append(
            ChunkEntry(
                start,
                end,
                chunk_start,
                chunk_length,
                tuple(message_indexes),
                len(indexes),
                compression,
                len(data),
                len(raw),
            )
        )

    # --- summary -----------------------------------------------------------------------

    def close(self) -> None:
        if self.part:
            raise ValueError("a part is closed with close_part")
        self._start_data()
        self._file.write(record(OP_DATA_END, struct.pack("<I", 0)))
        summary_start = self._file.tell()
        groups: list[tuple[int, Sequence[bytes]]] = [
            (OP_SCHEMA, self._schema_records),
            (OP_CHANNEL, self._channel_records),
            (OP_CHUNK_INDEX, [chunk.record() for chunk in self._chunks]),
        ]
        total = sum(self._counts.values())
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in sorted(self._counts.items()))
        statistics = (
            struct.pack(
                "<QHIIIIQQ",
                total,
                len(self._schema_records),
                len(self._channel_records),
                0,
                0,
                len(self._chunks),
                min(c.start for c in self._chunks) if total else 0,
                max(c.end for c in self._chunks) if total else 0,
            )
            + struct.pack("<I", len(counts))
            + counts
        )
        groups.append((OP_STATISTICS, [record(OP_STATISTICS, statistics)]))
        summary: list[bytes] = []
        offsets = []
        at = summary_start
        for opcode, records in groups:
            if not records:
                continue
            block = b"".join(records)
            summary.append(block)
            offsets.append(record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, at, len(block))))
            at += len(block)
        summary_offset_start = at
        summary.append(b"".join(offsets))
        # The footer's CRC covers the summary and the footer's own fields before it.
        footer = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer, zlib.crc32(b"".join(summary)))
        self._file.write(b"".join(summary) + footer + struct.pack("<I", crc))
        self._file.write(MAGIC)
        self._file.close()
