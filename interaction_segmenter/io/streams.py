"""The bag reader's vector streams (wrench, tactile, glove joint states): decoding, cleaning and
ordering, with each kept sample's receive time (the time jumps of the poses split streams by
arrival)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from interaction_segmenter.common.layout_gate import LayoutGate
from interaction_segmenter.common.stamps import (
    DEFAULT_MAX_STAMP_JUMP_S,
    NS_PER_S,
    StampGate,
    stamp_seconds,
)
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
    max_jump_s: float = DEFAULT_MAX_STAMP_JUMP_S,
) -> tuple[StreamSamples, NDArrayInt]:
    """Streams whose messages vary in layout: rosbags decodes each message.

    `extract(message)` returns (channel names, values, header stamp or None). In arrival order
    the stamps pass a `StampGate` of their own (a stamp far from the recent ones is dropped as
    an outlier) and the layouts a `LayoutGate` (the layout of most messages of the first second
    is kept, a confirmed change switches it), as in the live action node. After a switch the
    narrower rows are padded with zeros to the widest kept layout (their sum is unchanged).
    """
    counts.messages += len(raw.data)
    n = len(raw.data)
    header_times = np.full(n, np.nan)
    rows: list[FloatArray | None] = [None] * n
    layouts: list[tuple[tuple[str, ...], int] | None] = [None] * n
    for i, data in enumerate(raw.data):
        try:
            message: Any = typestore.deserialize_cdr(data, raw.msgtype)
            message_names, values, stamp = extract(message)
        except Exception:  # rosbags raises assorted errors on garbage bytes
            counts.undecodable += 1
            continue
        rows[i] = values
        layouts[i] = (message_names, int(values.size))
        if stamp is not None:
            header_times[i] = stamp
    decoded = np.array([r is not None for r in rows], dtype=bool)
    has_header = bool(np.isfinite(header_times[decoded]).any())
    times = header_times if stamps == "header" and has_header else receive_seconds(raw.receive_ns)
    usable = _gated(times, layouts, rows, counts, max_jump_s)
    kept_layouts = Counter(layout for layout, use in zip(layouts, usable, strict=True) if use)
    width = max((layout[1] for layout in kept_layouts if layout), default=0)
    common = max(kept_layouts, key=kept_layouts.__getitem__) if kept_layouts else None
    names = common[0] if common else ()
    values_2d = np.zeros((n, width))
    for row_index in np.flatnonzero(usable):
        row = rows[row_index]
        assert row is not None
        values_2d[row_index, : row.size] = row
    return stream_samples(times, values_2d, usable, counts, names, raw.receive_ns)


def _gated(
    times: FloatArray,
    layouts: Sequence[Hashable | None],
    rows: Sequence[FloatArray | None],
    counts: TopicCounts,
    max_jump_s: float,
) -> BoolArray:
    """The messages the live node would accept: stamp gate, then layout gate, arrival order."""
    usable = np.zeros(len(rows), dtype=bool)
    stamp_gate: StampGate[int] = StampGate(max_jump_s)
    layout_gate: LayoutGate[int] = LayoutGate()

    def offer_layout(i: int) -> None:
        verdict = layout_gate.offer(float(times[i]), layouts[i], i)
        usable[verdict.accepted] = True
        counts.dropped_invalid += len(verdict.dropped)

    for i, row in enumerate(rows):
        if row is None:
            continue
        stamp = float(times[i])
        if not (np.isfinite(stamp) and np.isfinite(row).all()):
            counts.dropped_invalid += 1  # non-finite: dropped before the gates, as live
            continue
        verdict = stamp_gate.offer(stamp, i)
        counts.dropped_outlier += len(verdict.dropped)
        if verdict.kind == "accept":
            offer_layout(i)
        elif verdict.kind == "jump":
            for held in verdict.segment:
                offer_layout(held)
    counts.dropped_outlier += len(stamp_gate.flush())
    end = layout_gate.flush()
    usable[end.accepted] = True
    counts.dropped_invalid += len(end.dropped)
    return usable


def tactile_values(message: Any) -> tuple[tuple[str, ...], FloatArray, float | None]:
    return (), np.asarray(message.data, dtype=np.float64), None


def joint_state_values(message: Any) -> tuple[tuple[str, ...], FloatArray, float | None]:
    stamp = message.header.stamp
    seconds = float(stamp_seconds(stamp.sec, stamp.nanosec))
    if not 0 <= stamp.nanosec < NS_PER_S:
        seconds = np.nan  # dropped as invalid
    return tuple(message.name), np.asarray(message.position, dtype=np.float64), seconds
