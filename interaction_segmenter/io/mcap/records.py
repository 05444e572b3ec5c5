"""MCAP records (mcap.dev specification, format version 0): the opcodes and field layouts once,
for the writer and the readers of this package.

Every record is an opcode (u8), the length of its content (u64) and the content; integers are
little-endian, a string is a u32 byte length and UTF-8 bytes, a map a u32 byte length and its
entries. `ChunkEntry` is the content of a chunk index record, written by `io.mcap.writer` and
read back by `io.mcap.summary`.
"""

from __future__ import annotations

import dataclasses
import struct
from dataclasses import dataclass

import numpy as np

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

RECORD_HEADER = 9  # opcode (1) + content length (8)
MESSAGE_FIELDS = 22  # channel id (2) + sequence (4) + log time (8) + publish time (8)
# The footer record: summary start (8), summary offset start (8), summary CRC (4).
FOOTER_RECORD = RECORD_HEADER + 20
# A chunk's content before its records: message start and end time, uncompressed size,
# uncompressed CRC, then the compression string and the records' length.
CHUNK_CRC_AT = RECORD_HEADER + 24
CHUNK_FIXED = RECORD_HEADER + 8 + 8 + 8 + 4 + 4 + 8

# A message record's header as one numpy row: opcode, length, channel id, sequence, log
# time, publish time (the data follows).
MESSAGE_HEADER = np.dtype(
    [("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"), ("log", "<u8"),
     ("publish", "<u8")]
)  # fmt: skip
# One entry of a message index record: log time, offset of the message record in the chunk.
INDEX_ENTRY = np.dtype([("log", "<u8"), ("offset", "<u8")])


def string(text: str) -> bytes:
    data = text.encode("utf-8")
    return struct.pack("<I", len(data)) + data


def string_map(entries: dict[str, str]) -> bytes:
    body = b"".join(string(k) + string(v) for k, v in entries.items())
    return struct.pack("<I", len(body)) + body


def record(opcode: int, content: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(content)) + content


class Fields:
    """Reads the fields of one record's content in order; a short record raises ValueError."""

    def __init__(self, content: bytes | memoryview) -> None:
        self.content = memoryview(content)
        self.at = 0

    def _take(self, size: int) -> memoryview:
        if self.at + size > len(self.content):
            raise ValueError("MCAP record shorter than its fields")
        part = self.content[self.at : self.at + size]
        self.at += size
        return part

    def u16(self) -> int:
        return int.from_bytes(self._take(2), "little")

    def u32(self) -> int:
        return int.from_bytes(self._take(4), "little")

    def u64(self) -> int:
        return int.from_bytes(self._take(8), "little")

    def string(self) -> str:
        return bytes(self._take(self.u32())).decode("utf-8")

    def prefixed_bytes(self) -> bytes:
        return bytes(self._take(self.u32()))

    def string_map(self) -> dict[str, str]:
        entries = Fields(self._take(self.u32()))
        out = {}
        while entries.at < len(entries.content):
            key = entries.string()
            out[key] = entries.string()
        return out

    def u16_u64_map(self) -> dict[int, int]:
        entries = Fields(self._take(self.u32()))
        out = {}
        while entries.at < len(entries.content):
            key = entries.u16()
            out[key] = entries.u64()
        return out


def records_in(block: bytes | memoryview) -> list[tuple[int, memoryview]]:
    """The (opcode, content) of consecutive records filling `block`."""
    view = memoryview(block)
    out = []
    at = 0
    while at < len(view):
        if at + RECORD_HEADER > len(view):
            raise ValueError("MCAP record header cut off")
        length = int.from_bytes(view[at + 1 : at + RECORD_HEADER], "little")
        end = at + RECORD_HEADER + length
        if end > len(view):
            raise ValueError("MCAP record cut off")
        out.append((view[at], view[at + RECORD_HEADER : end]))
        at = end
    return out


@dataclass(frozen=True)
class ChunkEntry:
    """What a chunk index record says of one chunk; offsets from the start of its file."""

    start: int  # first and last log time in the chunk
    end: int
    offset: int  # of the chunk record
    length: int  # of the chunk record
    message_indexes: tuple[tuple[int, int], ...]  # (channel, offset of its message index)
    message_index_length: int
    compression: str
    compressed_size: int
    raw_size: int

    def shifted(self, base: int) -> ChunkEntry:
        indexes = tuple((channel, offset + base) for channel, offset in self.message_indexes)
        return dataclasses.replace(self, offset=self.offset + base, message_indexes=indexes)

    def record(self) -> bytes:
        offsets_map = b"".join(struct.pack("<HQ", c, o) for c, o in self.message_indexes)
        return record(
            OP_CHUNK_INDEX,
            struct.pack("<QQQQ", self.start, self.end, self.offset, self.length)
            + struct.pack("<I", len(offsets_map))
            + offsets_map
            + struct.pack("<Q", self.message_index_length)
            + string(self.compression)
            + struct.pack("<QQ", self.compressed_size, self.raw_size),
        )

    @classmethod
    def parse(cls, content: bytes | memoryview) -> ChunkEntry:
        fields = Fields(content)
        start, end, offset, length = fields.u64(), fields.u64(), fields.u64(), fields.u64()
        indexes = tuple(fields.u16_u64_map().items())
        index_length = fields.u64()
        compression = fields.string()
        return cls(
            start,
            end,
            offset,
            length,
            indexes,
            index_length,
            compression,
            fields.u64(),
            fields.u64(),
        )
