"""The bag reader's pose samples between decoding and the frame clock: the live node's stamp
gate applied in arrival order (outliers dropped, time jumps split the recording into
segments), sorting and de-duplication, and the streams split by segment."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from interaction_segmenter.common.frames import clean_pose_samples
from interaction_segmenter.common.stamps import StampGate
from interaction_segmenter.common.types import BodySamples, BoolArray, FloatArray, StreamSamples
from interaction_segmenter.io.read_report import ReadReport, TopicCounts

NDArrayInt = np.ndarray[Any, np.dtype[np.intp]]


def order_kept(stamps: FloatArray, usable: BoolArray, counts: TopicCounts) -> NDArrayInt:
    """Indices of the usable messages sorted by stamp, first arrival kept on equal stamps."""
    candidates = np.flatnonzero(usable)
    arrived = stamps[candidates]
    if arrived.size > 1:
        counts.reordered += int(np.count_nonzero(arrived[1:] < np.maximum.accumulate(arrived)[:-1]))
    order = candidates[np.argsort(arrived, kind="stable")]
    sorted_stamps = stamps[order]
    unique = np.ones(order.size, dtype=bool)
    unique[1:] = sorted_stamps[1:] != sorted_stamps[:-1]
    counts.dropped_duplicate += int(order.size - np.count_nonzero(unique))
    counts.kept += int(np.count_nonzero(unique))
    return order[unique]


@dataclass
class PoseCandidates:
    """One body's decoded, clean pose samples in bag order, before the gate and sorting."""

    times: FloatArray
    positions: FloatArray
    unit: FloatArray
    usable: BoolArray
    receive_ns: NDArrayInt
    segment: NDArrayInt  # set by `_gate_stamps`


def pose_candidates(
    times: FloatArray,
    poses: FloatArray,
    usable: BoolArray,
    receive_ns: Sequence[int] | NDArrayInt,
    counts: TopicCounts,
) -> PoseCandidates:
    keep, unit = clean_pose_samples(times, poses[:, :3], poses[:, 3:7])
    counts.dropped_invalid += int(np.count_nonzero(usable & ~keep))
    receive = np.asarray(receive_ns, dtype=np.int64)
    segment = np.zeros(times.shape[0], dtype=np.intp)
    return PoseCandidates(times, poses[:, :3], unit, usable & keep, receive, segment)


def gate_stamps(
    candidates: dict[str, PoseCandidates],
    counts: dict[str, TopicCounts],
    max_jump_s: float,
    report: ReadReport,
) -> int:
    """The live node's `StampGate` over every body's samples in arrival (bag) order, with the
    bag's receive time as the receive clock: outlier stamps are dropped and counted, confirmed
    jumps split the recording into segments (their number is returned; each candidate's
    `segment` says where it belongs). A gap that the receive clock spans too is no jump."""
    names = list(candidates)
    rows = [np.flatnonzero(candidates[n].usable) for n in names]
    if not any(r.size for r in rows):
        return 1
    body = np.concatenate([np.full(r.size, b, dtype=np.intp) for b, r in enumerate(rows)])
    index = np.concatenate(rows)
    stamp = np.concatenate([candidates[n].times[r] for n, r in zip(names, rows, strict=True)])
    receive = np.concatenate(
        [candidates[n].receive_ns[r] for n, r in zip(names, rows, strict=True)]
    )
    order = np.argsort(receive, kind="stable")
    body, index, stamp = body[order], index[order], stamp[order]
    received = (receive[order] * 1e-9).tolist()  # the receive clock, as the node's (s)
    newest = np.maximum.accumulate(stamp)
    if np.all(np.abs(stamp[1:] - newest[:-1]) <= max_jump_s):
        return 1  # the common case, checked in bulk: nothing to gate
    gate: StampGate[int] = StampGate(max_jump_s)
    segment = np.zeros(stamp.size, dtype=np.intp)
    dropped = np.zeros(stamp.size, dtype=bool)
    current, last_accepted = 0, float(stamp[0])
    for k, value in enumerate(stamp.tolist()):
        verdict = gate.offer(value, k, received[k])
        dropped[verdict.dropped] = True
        if verdict.kind == "accept":
            segment[k], last_accepted = current, max(last_accepted, value)
        elif verdict.kind == "jump":
            current += 1
            segment[verdict.segment] = current
            report.time_jumps.append((last_accepted, float(stamp[verdict.segment[0]])))
            last_accepted = max(float(stamp[i]) for i in verdict.segment)
    dropped[gate.flush()] = True
    for b, name in enumerate(names):
        mine = body == b
        candidate = candidates[name]
        candidate.segment[index[mine]] = segment[mine]
        lost = index[mine & dropped]
        candidate.usable[lost] = False
        counts[name].dropped_outlier += int(lost.size)
    return current + 1


def body_samples(candidate: PoseCandidates, counts: TopicCounts, segment: int = 0) -> BodySamples:
    order = order_kept(candidate.times, candidate.usable & (candidate.segment == segment), counts)
    return BodySamples(candidate.times[order], candidate.positions[order], candidate.unit[order])


def segment_streams(
    streams: dict[str, tuple[StreamSamples, NDArrayInt]],
    segment_starts: list[int],
    segment: int,
) -> dict[str, StreamSamples]:
    """The streams' samples of one segment. Streams have no gate of their own: a sample
    belongs to the pose segment under way when it arrived (bag receive time)."""
    if len(segment_starts) == 1:
        return {topic: samples for topic, (samples, _) in streams.items()}
    bounds = np.asarray(segment_starts[1:], dtype=np.int64)
    out = {}
    for topic, (samples, receive) in streams.items():
        mine = np.searchsorted(bounds, receive, side="right") == segment
        out[topic] = StreamSamples(samples.stamps[mine], samples.values[mine], samples.names)
    return out
