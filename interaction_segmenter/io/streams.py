"""The bag reader's vector streams (wrench, tactile, glove joint states): decoding, cleaning and
ordering, with each kept sample's receive time (the time jumps of the poses split streams by
arrival)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from interaction_segmenter.common.stamps import NS_PER_S, stamp_seconds
from interaction_segmenter.common.types import BoolArray, FloatArray, StreamSamples
from interaction_segmenter.io.pose_gate import NDArrayInt, order_kept
from interaction_segmenter.io.read_report import StampSource, TopicCounts


@dataclass
class RawTopic:
    """Raw messages of one topic in bag order."""

    msgtype: str
    data: Sequence[bytes] = field(default_factory=list)  # a list, or `io.packed` messages
    receive_ns: list[int] = field(default_factory=list)


def receive_seconds(receive_ns: Sequence[int]) -> FloatArray:
    ns = np.asarray(receive_ns, dtype=np.int64)
    return stamp_seconds(ns // NS_PER_S, ns % NS_PER_S)


def stream_samples(
    times: FloatArray,
    values: FloatArray,
    usable: BoolArray,
    counts: TopicCounts,
    names: tuple[str, ...],
    receive_ns: Sequence[int],
) -> tuple[StreamSamples, NDArrayInt]:
    """The stream's kept samples sorted by stamp, and their receive times (ns)."""
    finite = np.isfinite(times) & np.isfinite(values).all(axis=1)
    counts.dropped_invalid += int(np.count_nonzero(usable & ~finite))
    order = order_kept(times, usable & finite, counts)
    receive = np.asarray(receive_ns, dtype=np.int64)[order]
    return StreamSamples(times[order], values[order], names), receive


def variable_stream(
    raw: RawTopic,
    typestore: Typestore,
    stamps: StampSource,
    counts: TopicCounts,
    extract: Callable[[Any], tuple[tuple[str, ...], FloatArray, float | None]],
) -> tuple[StreamSamples, NDArrayInt]:
    """Streams whose messages vary in layout: rosbags decodes each message.

    `extract(message)` returns (channel names, values, header stamp or None). Every message
    must have the names and width of the first decodable one.
    """
    counts.messages += len(raw.data)
    n = len(raw.data)
    header_times = np.full(n, np.nan)
    rows: list[FloatArray | None] = [None] * n
    names: tuple[str, ...] | None = None
    width = -1
    for i, data in enumerate(raw.data):
        try:
            message: Any = typestore.deserialize_cdr(data, raw.msgtype)
            message_names, values, stamp = extract(message)
        except Exception:  # rosbags raises assorted errors on garbage bytes
            counts.undecodable += 1
            continue
        if names is None:
            names, width = message_names, int(values.size)
        if message_names != names or values.size != width:
            counts.dropped_invalid += 1
            continue
        rows[i] = values
        if stamp is not None:
            header_times[i] = stamp
    usable = np.array([r is not None for r in rows], dtype=bool)
    values_2d = np.zeros((n, max(width, 0)))
    for row_index, row in enumerate(rows):
        if row is not None:
            values_2d[row_index] = row
    has_header = bool(np.isfinite(header_times[usable]).any())
    times = header_times if stamps == "header" and has_header else receive_seconds(raw.receive_ns)
    return stream_samples(times, values_2d, usable, counts, names or (), raw.receive_ns)


def tactile_values(message: Any) -> tuple[tuple[str, ...], FloatArray, float | None]:
    return (), np.asarray(message.data, dtype=np.float64), None


def joint_state_values(message: Any) -> tuple[tuple[str, ...], FloatArray, float | None]:
    stamp = message.header.stamp
    seconds = float(stamp_seconds(stamp.sec, stamp.nanosec))
    if not 0 <= stamp.nanosec < NS_PER_S:
        seconds = np.nan  # dropped as invalid
    return tuple(message.name), np.asarray(message.position, dtype=np.float64), seconds
