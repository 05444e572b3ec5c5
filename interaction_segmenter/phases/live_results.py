"""Results of a live run, rebuilt from the interaction node's published messages.

The demo and the live-vs-offline test record the node's output topics (as raw CDR bytes)
and turn them back into per-frame arrays and a `Results`, the same structure `analyze`
writes, so the two can be compared and plotted alike.
"""

from __future__ import annotations

import math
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


MIN_REPRESENTATIVE = 0.99  # accepted / sent and computed / due below this: not the method's output


@dataclass(frozen=True)
class RunVerdict:
    """Whether a live run's output stands for the method, from the node's final counts."""

    sent: int  # pose samples the replay sent (the bag's count)
    accepted: int
    frames: int  # computed and published
    frames_shed: int
    time_jumps: int
    reasons: tuple[str, ...]  # empty: representative

    @property
    def representative(self) -> bool:
        return not self.reasons

    @property
    def kept_fraction(self) -> float:
        """The smaller of accepted / sent and computed / due frames (1.0: nothing lost)."""
        accepted = self.accepted / self.sent if self.sent else 1.0
        due = self.frames + self.frames_shed
        return min(accepted, self.frames / due if due else 1.0)


def run_verdict(health: dict[str, str], sent: int) -> RunVerdict:
    """The verdict on a live run: `health` is the node's last /diagnostics report (totals since
    its start), `sent` the number of pose samples published into it."""

    def count(key: str) -> int:
        return int(health.get(key, "0"))

    accepted, frames, shed = count("samples_accepted"), count("frames"), count("frames_shed")
    jumps = count("time_jumps") + count("resets_on_time_jump")
    reasons = []
    if not health:
        reasons.append("no /diagnostics report from the node")
    elif sent and accepted < MIN_REPRESENTATIVE * sent:
        lost = count("samples_lost_in_transport")
        reasons.append(
            f"the node accepted {accepted} of {sent} pose samples sent "
            f"({100 * accepted / sent:.1f} %; {lost} lost in transport: its input queue "
            "overflowed while it was busy)"
        )
    if frames + shed and frames < MIN_REPRESENTATIVE * (frames + shed):
        reasons.append(f"it shed {shed} of {frames + shed} frames to catch up")
    if jumps:
        reasons.append(f"its state was reset {jumps} time(s) on a stamp or clock jump")
    return RunVerdict(sent, accepted, frames, shed, jumps, tuple(reasons))


def sustainable_rate(rate: float, verdict: RunVerdict, margin: float = 0.8) -> float:
    """A replay rate the node should keep up with, from what it kept at `rate`: the kept share
    scaled by `margin`, in steps of 0.25 (at least 0.25)."""
    if verdict.representative:
        return rate
    return max(0.25, math.floor(4 * rate * verdict.kept_fraction * margin) / 4)
