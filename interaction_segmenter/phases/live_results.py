"""Results of a live run, rebuilt from the interaction node's published messages.

The demo and the live-vs-offline test record the node's output topics (as raw CDR bytes)
and turn them back into per-frame arrays and a `Results`, the same structure `analyze`
writes, so the two can be compared and plotted alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from interaction_segmenter.common.intervals import states_to_intervals
from interaction_segmenter.common.stamps import stamp_seconds
from interaction_segmenter.common.types import (
    BoolArray,
    ConstraintEstimate,
    FloatArray,
    PairPhases,
    Results,
)
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.constraint_messages import (
    CONSTRAINT_ARRAY_TYPE,
    TRANSITION_TYPE,
)
from interaction_segmenter.phases.messages import PHASE_ARRAY_TYPE


@dataclass
class PhaseSeries:
    """Per-frame pair states decoded from InteractionPhaseArray messages (frame order)."""

    frame_indices: np.ndarray  # (T,)
    times: FloatArray  # (T,) frame stamps
    pairs: list[tuple[str, str]]
    states: BoolArray  # (P, T)
    probabilities: FloatArray  # (P, T)
    observed: BoolArray  # (P, T)


def _seconds(stamp: Any) -> float:
    return float(stamp_seconds(stamp.sec, stamp.nanosec))


def decode_phase_arrays(messages: Sequence[bytes]) -> PhaseSeries:
    """Decode and sort by frame index; a repeated frame index keeps the first message."""
    store = project_typestore()
    decoded: dict[int, Any] = {}
    for raw in messages:
        message: Any = store.deserialize_cdr(raw, PHASE_ARRAY_TYPE)
        decoded.setdefault(int(message.frame_index), message)
    indices = sorted(decoded)
    if not indices:
        empty = np.zeros((0, 0))
        return PhaseSeries(np.zeros(0, np.int64), np.zeros(0), [], empty > 0, empty, empty > 0)
    first = decoded[indices[0]]
    pairs = [(phase.a, phase.b) for phase in first.phases]
    states = np.zeros((len(pairs), len(indices)), dtype=bool)
    probabilities = np.zeros((len(pairs), len(indices)))
    observed = np.zeros((len(pairs), len(indices)), dtype=bool)
    times = np.zeros(len(indices))
    for column, index in enumerate(indices):
        message = decoded[index]
        if [(p.a, p.b) for p in message.phases] != pairs:
            raise ValueError(f"frame {index}: the pair list changed between messages")
        times[column] = _seconds(message.header.stamp)
        states[:, column] = [p.active for p in message.phases]
        probabilities[:, column] = [p.probability for p in message.phases]
        observed[:, column] = [p.observed for p in message.phases]
    return PhaseSeries(
        np.asarray(indices, dtype=np.int64), times, pairs, states, probabilities, observed
    )


def decode_constraint_array(raw: bytes) -> tuple[list[ConstraintEstimate], list[str]]:
    message: Any = project_typestore().deserialize_cdr(raw, CONSTRAINT_ARRAY_TYPE)
    constraints = [
        ConstraintEstimate(
            parent=c.parent,
            child=c.child,
            translation=np.array(
                [c.transform.translation.x, c.transform.translation.y, c.transform.translation.z]
            ),
            rotation=np.array(
                [
                    c.transform.rotation.x,
                    c.transform.rotation.y,
                    c.transform.rotation.z,
                    c.transform.rotation.w,
                ]
            ),
            translation_spread=float(c.translation_spread),
            rotation_spread=float(c.rotation_spread),
            sample_count=int(c.sample_count),
            time_established=_seconds(c.time_established),
        )
        for c in message.constraints
    ]
    return constraints, list(message.assembly_order)


def live_results(
    phases: PhaseSeries, hand_phases: PhaseSeries, constraint_messages: Sequence[bytes]
) -> Results:
    """Results of a live run: intervals per pair from the decoded states, the constraints and
    assembly order of the last constraint message.

    An object-object phase is reported (its state turns on) when the attached parts first
    move together, but it began at the attachment: every constraint message carries that
    start (`time_established`), so each object-pair interval is dated back to the latest
    start of that pair at or before it, as `analyze` dates it.
    """
    decoded = [decode_constraint_array(raw) for raw in constraint_messages]
    starts: dict[frozenset[str], set[float]] = {}
    for constraints, _order in decoded:
        for c in constraints:
            starts.setdefault(frozenset((c.parent, c.child)), set()).add(c.time_established)
    results = Results()
    for series in (phases, hand_phases):
        for p, (a, b) in enumerate(series.pairs):
            intervals = states_to_intervals(series.times, series.states[p])
            pair_starts = sorted(starts.get(frozenset((a, b)), ()))
            results.phases.append(PairPhases(a, b, _dated_back(intervals, pair_starts)))
    if decoded:
        results.constraints, results.assembly_order = decoded[-1]
    return results


def _dated_back(
    intervals: list[tuple[float, float]], starts: list[float]
) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for begin, end in intervals:
        earlier = [s for s in starts if s <= begin and (not out or s > out[-1][1])]
        out.append((earlier[-1] if earlier else begin, end))
    return out


@dataclass(frozen=True)
class ReceivedTransition:
    """One `PhaseTransition` event as received."""

    kind: int  # InteractionPhase.KIND_*
    a: str
    b: str
    start: bool
    confirmed: bool
    dated: float  # seconds
    detected: float  # seconds (header stamp)
    latency_s: float


def decode_transitions(messages: Sequence[bytes]) -> list[ReceivedTransition]:
    store = project_typestore()
    events = []
    for raw in messages:
        message: Any = store.deserialize_cdr(raw, TRANSITION_TYPE)
        events.append(
            ReceivedTransition(
                kind=int(message.kind),
                a=str(message.a),
                b=str(message.b),
                start=bool(message.start),
                confirmed=bool(message.confirmed),
                dated=_seconds(message.dated),
                detected=_seconds(message.header.stamp),
                latency_s=float(message.latency_s),
            )
        )
    return events
