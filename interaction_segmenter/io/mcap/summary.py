"""The summary section of an MCAP file, read from its footer: schemas, channels, chunk indexes
and statistics (what a reader needs to seek by index instead of scanning the file).

`read_summary(file)` returns None for a file that has no summary or no statistics, and
raises ValueError for one that is not MCAP, is cut off, or whose summary fails its CRC.
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass, field
from typing import BinaryIO

from interaction_segmenter.io.mcap.records import (
    FOOTER_RECORD,
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK_INDEX,
    OP_FOOTER,
    OP_SCHEMA,
    OP_STATISTICS,
    ChunkEntry,
    Fields,
    records_in,
)


@dataclass(frozen=True)
class Channel:
    id: int
    topic: str
    msgtype: str  # the name of its schema ("" without one)
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class Summary:
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkEntry] = field(default_factory=list)
    message_counts: dict[int, int] = field(default_factory=dict)  # per channel id
    has_statistics: bool = False


def read_summary(file: BinaryIO) -> Summary | None:
    """The summary of the open MCAP `file` (see the module docstring)."""
    size = file.seek(0, os.SEEK_END)
    tail = FOOTER_RECORD + len(MAGIC)
    if size < len(MAGIC) + tail:
        raise ValueError("too short for an MCAP file")
    file.seek(0)
    if file.read(len(MAGIC)) != MAGIC:
        raise ValueError("not an MCAP file (magic)")
    file.seek(size - tail)
    footer = file.read(tail)
    if footer[-len(MAGIC) :] != MAGIC or footer[0] != OP_FOOTER:
        raise ValueError("not an MCAP file (footer)")
    fields = Fields(footer[9:])
    summary_start, offset_start, crc = fields.u64(), fields.u64(), fields.u32()
    if summary_start == 0:
        return None
    footer_start = size - tail
    if not len(MAGIC) <= summary_start <= footer_start:
        raise ValueError("MCAP summary outside the file")
    file.seek(summary_start)
    block = file.read(footer_start - summary_start)
    if crc and zlib.crc32(footer[:25], zlib.crc32(block)) != crc:
        raise ValueError("MCAP summary CRC mismatch")
    if offset_start:  # the summary offset records are not needed here
        block = block[: offset_start - summary_start]
    schemas: dict[int, str] = {}
    summary = Summary()
    pending: list[tuple[int, int, str, str, dict[str, str]]] = []
    for opcode, content in records_in(block):
        fields = Fields(content)
        if opcode == OP_SCHEMA:
            schema_id = fields.u16()
            schemas[schema_id] = fields.string()
        elif opcode == OP_CHANNEL:
            channel_id, schema_id = fields.u16(), fields.u16()
            topic, encoding = fields.string(), fields.string()
            pending.append((channel_id, schema_id, topic, encoding, fields.string_map()))
        elif opcode == OP_CHUNK_INDEX:
            summary.chunks.append(ChunkEntry.parse(content))
        elif opcode == OP_STATISTICS:
            fields.u64()  # message count
            fields.u16()  # schema count
            for _ in range(4):  # channel, attachment, metadata and chunk counts
                fields.u32()
            fields.u64()  # message start and end time
            fields.u64()
            summary.message_counts = fields.u16_u64_map()
            summary.has_statistics = True
    for channel_id, schema_id, topic, encoding, metadata in pending:
        summary.channels[channel_id] = Channel(
            channel_id, topic, schemas.get(schema_id, ""), encoding, metadata
        )
    return summary
