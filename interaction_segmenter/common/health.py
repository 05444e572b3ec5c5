"""Honest health for every node's /diagnostics: one rule, tested without a ROS graph.

A node reports, per input stream (a body's poses, the wrench, the glove), how many samples it
received and dropped and how long ago the last one arrived (wall clock: a replay that stopped
or died must show, so this never runs on /clock). `assess` turns that into a level:

* STALE: no input has ever arrived (nothing to judge);
* ERROR: a stream that was delivering has been silent longer than `input_timeout_s`, or the
  node cannot keep up (processing latency p99 above `error_latency_ms`);
* WARN: over the last report period more than `warn_drop_fraction` of the samples were
  dropped, more than `warn_skew_fraction` of the frames had to be completed without a body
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
    warn_drop_fraction: float = 0.01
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

    samples: int = 0
    dropped: int = 0
    frames: int = 0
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
    if stopped or (latency is not None and latency > limits.error_latency_ms):
        parts = []
        if stopped:
            parts.append(
                f"input stopped ({limits.input_timeout_s:g} s silent): " + ", ".join(stopped)
            )
        if latency is not None and latency > limits.error_latency_ms:
            parts.append(f"cannot keep up: latency p99 {latency:.0f} ms")
        return "ERROR", "; ".join(parts)
    warnings = []
    if period.samples and period.dropped > limits.warn_drop_fraction * period.samples:
        warnings.append(f"{period.dropped} of {period.samples} samples dropped")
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
