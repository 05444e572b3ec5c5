"""Raw messages left where they were read: `PackedMessages`, a sequence of bytes whose messages
stay in the decompressed MCAP chunks they came from (`io.mcap.bulk`).

Why: a 10-minute, 16-body, 120 Hz recording has 1.1 million messages; making a bytes object of
each and then joining them again for the bulk decoders (`io.cdr`) cost about a second of
Python work per message. A packed sequence gives the decoders the lengths as one array and
rows of equal length as one gather from each chunk; anything else (rosbags' decoding of an odd
message, the TF reader) still gets each message as bytes by index.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import overload

import numpy as np
from numpy.typing import NDArray

IntArray = NDArray[np.int64]


class PackedMessages(Sequence[bytes]):
    """Messages k = 0..N-1 at chunks[chunk[k]][start[k] : start[k] + length[k]]."""

    def __init__(
        self,
        chunks: Sequence[NDArray[np.uint8]],
        chunk: IntArray,
        start: IntArray,
        length: IntArray,
    ) -> None:
        self.chunks = list(chunks)
        self.chunk = np.asarray(chunk, dtype=np.int64)
        self.start = np.asarray(start, dtype=np.int64)
        self.length = np.asarray(length, dtype=np.int64)

    def __len__(self) -> int:
        return int(self.length.size)

    @overload
    def __getitem__(self, index: int) -> bytes: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[bytes]: ...

    def __getitem__(self, index: int | slice) -> bytes | Sequence[bytes]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        k = range(len(self))[index]  # negative indexes and bounds as a list's
        at = int(self.start[k])
        return self.chunks[int(self.chunk[k])][at : at + int(self.length[k])].tobytes()

    def __iter__(self) -> Iterator[bytes]:
        return (self[k] for k in range(len(self)))

    def rows(self, rows: IntArray, length: int) -> NDArray[np.uint8]:
        """The messages `rows` (all `length` bytes long) as one (len(rows), length) array."""
        out = np.empty((len(rows), length), dtype=np.uint8)
        if length == 0:
            return out
        chunk = self.chunk[rows]
        for c in np.unique(chunk):
            mine = np.flatnonzero(chunk == c)
            # Every `length`-byte window of the chunk, as a view: picking rows copies whole
            # messages (no index per byte).
            windows = np.lib.stride_tricks.sliding_window_view(self.chunks[int(c)], length)
            out[mine] = windows[self.start[rows[mine]]]
        return out

    @classmethod
    def concatenate(cls, parts: Sequence[PackedMessages]) -> PackedMessages:
        """The messages of `parts`, one after the other."""
        chunks: list[NDArray[np.uint8]] = []
        chunk_ids = []
        for part in parts:
            chunk_ids.append(part.chunk + len(chunks))
            chunks += part.chunks
        empty = np.zeros(0, dtype=np.int64)
        return cls(
            chunks,
            np.concatenate([empty, *chunk_ids]),
            np.concatenate([empty, *(p.start for p in parts)]),
            np.concatenate([empty, *(p.length for p in parts)]),
        )


def message_lengths(messages: Sequence[bytes | memoryview]) -> IntArray:
    """len() of every message, as an array."""
    if isinstance(messages, PackedMessages):
        return messages.length
    return np.fromiter((len(m) for m in messages), dtype=np.int64, count=len(messages))


def message_rows(
    messages: Sequence[bytes | memoryview], rows: IntArray, length: int
) -> NDArray[np.uint8]:
    """The messages `rows`, each `length` bytes long, as one (len(rows), length) array."""
    if isinstance(messages, PackedMessages):
        return messages.rows(rows, length)
    joined = np.frombuffer(b"".join([messages[int(i)] for i in rows]), dtype=np.uint8)
    return joined.reshape(len(rows), length)
