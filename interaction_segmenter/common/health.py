"""Honest health for every node's /diagnostics: one rule, tested without a ROS graph.

A node reports, per input stream (a body's poses, the wrench, the glove), how many samples it
received and dropped and how long ago the last one arrived (wall clock: a replay that stopped
or died must show, so this never runs on /clock). `assess` turns that into a level:

* STALE: no input has ever arrived (nothing to judge);
* ERROR: a stream that was delivering has been silent longer than `input_timeout_s`; or over
  the last report period fewer than `min_accepted_fraction` of the samples the publishers sent
  were accepted (lost in transport, e.g. an input queue that overflowed while the node was
  busy, or dropped as bad); or fewer than `min_on_time_fraction` of the frames were computed
  (the rest shed because the node fell behind); or the node cannot keep up (processing
  latency p99 above `error_latency_ms`). Then the node's output is not the method's output;
* WARN: over the last report period more than `warn_skew_fraction` of the frames had to be
  completed without a body
  (late or lost input, e.g. an overloaded machine dropping best-effort samples), a stream was
  never seen, the stamps jumped, or latency p99 is above `warn_latency_ms`;
* OK otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

Level = Literal["OK", "WARN", "ERROR", "STALE"]


@dataclass(frozen=True)
class HealthThresholds:
    input_timeout_s: float = 2.0
    min_accepted_fraction: float = 0.99
    min_on_time_fraction: float = 0.99
    warn_skew_fraction: float = 0.2
    warn_latency_ms: float = 50.0
    error_latency_ms: float = 1000.0


@dataclass(frozen=True)
class StreamHealth:
    name: str
    received: int  # samples since start
    silent_s: float | None  # wall seconds since the last sample; None: never received


@dataclass(frozen=True)
class PeriodCounts:
    """What happened since the previous report."""

    samples: int = 0  # received by the node
    dropped: int = 0  # of those, dropped (bad, out of order, outlier stamp, ...)
    lost: int = 0  # sent by the publishers but never received (sequence-number gaps)
    frames: int = 0  # computed and published
    frames_shed: int = 0  # skipped because the node was behind (load shedding)
    frames_by_skew: int = 0
    time_jumps: int = 0
    latency_p99_ms: float | None = None


def assess(
    streams: Sequence[StreamHealth], period: PeriodCounts, limits: HealthThresholds
) -> tuple[Level, str]:
    """The level and a one-line message (worst first)."""
    if not any(s.received for s in streams):
        return "STALE", "no input yet"
    stopped = [
        s.name
        for s in streams
        if s.received and s.silent_s is not None and s.silent_s > limits.input_timeout_s
    ]
    latency = period.latency_p99_ms
    errors = []
    if stopped:
        errors.append(f"input stopped ({limits.input_timeout_s:g} s silent): " + ", ".join(stopped))
    sent = period.samples + period.lost
    accepted = period.samples - period.dropped
    if sent and accepted < limits.min_accepted_fraction * sent:
        errors.append(
            f"input lost: {accepted} of {sent} samples sent accepted "
            f"({100 * accepted / sent:.0f} %): {period.lost} lost in transport (input queue "
            f"overflowed: node too slow or stalled), {period.dropped} dropped"
        )
    computed = period.frames + period.frames_shed
    if computed and period.frames < limits.min_on_time_fraction * computed:
        errors.append(
            f"falling behind: {period.frames_shed} of {computed} frames shed, "
            f"{period.frames} computed"
        )
    if latency is not None and latency > limits.error_latency_ms:
        errors.append(f"cannot keep up: latency p99 {latency:.0f} ms")
    if errors:
        return "ERROR", "; ".join(errors)
    warnings = []
    if period.frames and period.frames_by_skew > limits.warn_skew_fraction * period.frames:
        warnings.append(
            f"{period.frames_by_skew} of {period.frames} frames completed without a body "
            "(input late or lost)"
        )
    never = [s.name for s in streams if not s.received]
    if never:
        warnings.append("never seen: " + ", ".join(never))
    if period.time_jumps:
        warnings.append(f"stamps jumped {period.time_jumps} time(s): state reset")
    if latency is not None and latency > limits.warn_latency_ms:
        warnings.append(f"latency p99 {latency:.0f} ms")
    if warnings:
        return "WARN", "; ".join(warnings)
    return "OK", "ok"


class InputCounts:
    """What the publishers sent to a node and what reached it, per stream, from the DDS
    publication sequence numbers that come with each message (rmw message info).

    A best-effort input queue keeps each stream's newest samples: what it overflowed with
    (the node busy or stalled) or the network lost never reaches the node, and shows as a gap
    in the sequence numbers. A step back (a restarted publisher, a second one on the topic)
    starts a new count and counts no loss; nothing sent before the first message received is
    counted. A bundle stream (a TF topic: many samples per message) counts a lost message as
    as many samples as the message that showed the gap holds.
    """

    def __init__(self, n_streams: int) -> None:
        self.got = [0] * n_streams  # messages (samples) received per stream
        self.lost = [0] * n_streams  # samples lost in transport per stream
        self._last: list[int | None] = [None] * n_streams
        self.bundle_got = 0  # samples received in bundles
        self.bundle_lost = 0  # samples estimated lost with lost bundles
        self._bundle_last: int | None = None

    @staticmethod
    def _gap(last: int | None, sequence: int | None) -> int:
        if last is None or sequence is None or sequence <= last:
            return 0
        return sequence - last - 1

    def received(self, stream: int, sequence: int | None) -> None:
        self.got[stream] += 1
        self.lost[stream] += self._gap(self._last[stream], sequence)
        if sequence is not None:
            self._last[stream] = sequence

    def received_bundle(self, samples: int, sequence: int | None) -> None:
        self.bundle_got += samples
        self.bundle_lost += samples * self._gap(self._bundle_last, sequence)
        if sequence is not None:
            self._bundle_last = sequence

    def received_samples(self) -> int:
        return sum(self.got) + self.bundle_got

    def lost_samples(self) -> int:
        return sum(self.lost) + self.bundle_lost
