"""The health rule every node's /diagnostics uses (common.health.assess), case by case."""

from __future__ import annotations

import random

import pytest

from interaction_segmenter.common.health import (
    HealthThresholds,
    InputCounts,
    PeriodCounts,
    StreamHealth,
    assess,
)

LIMITS = HealthThresholds(input_timeout_s=2.0)
FLOWING = [StreamHealth("a", 100, 0.01), StreamHealth("b", 100, 0.02)]
CALM = PeriodCounts(samples=200, dropped=0, frames=100, frames_by_skew=0, latency_p99_ms=3.0)


@pytest.mark.parametrize(
    ("streams", "period", "level", "words"),
    [
        (
            [StreamHealth("a", 0, None), StreamHealth("b", 0, None)],
            PeriodCounts(),
            "STALE",
            "no input",
        ),
        (FLOWING, CALM, "OK", "ok"),
        ([StreamHealth("a", 100, 0.01), StreamHealth("b", 100, 3.5)], CALM, "ERROR", "stopped"),
        (
            FLOWING,
            PeriodCounts(samples=200, dropped=5, frames=100),
            "ERROR",
            "195 of 200 samples sent accepted (98 %): 0 lost in transport",
        ),
        (FLOWING, PeriodCounts(samples=200, dropped=1, frames=100), "OK", "ok"),  # 0.5 % < 1 %
        # Sent = received + lost in transport (sequence-number gaps): 178 of 200 accepted.
        (
            FLOWING,
            PeriodCounts(samples=180, dropped=2, lost=20, frames=100),
            "ERROR",
            "178 of 200 samples sent accepted (89 %): 20 lost in transport",
        ),
        (FLOWING, PeriodCounts(samples=199, lost=1, frames=100), "OK", "ok"),  # 99.5 % accepted
        (
            FLOWING,
            PeriodCounts(samples=200, frames=98, frames_shed=2),
            "ERROR",
            "falling behind: 2 of 100 frames shed",
        ),
        (FLOWING, PeriodCounts(samples=200, frames=199, frames_shed=1), "OK", "ok"),  # 0.5 %
        (FLOWING, PeriodCounts(samples=50, frames=100, frames_by_skew=60), "WARN", "late or lost"),
        ([*FLOWING, StreamHealth("c", 0, None)], CALM, "WARN", "never seen: c"),
        (FLOWING, PeriodCounts(samples=10, frames=5, time_jumps=1), "WARN", "jumped"),
        (FLOWING, PeriodCounts(samples=10, frames=5, latency_p99_ms=80.0), "WARN", "latency"),
        (FLOWING, PeriodCounts(samples=10, frames=5, latency_p99_ms=2000.0), "ERROR", "keep up"),
    ],
)
def test_levels(streams, period, level, words) -> None:
    got_level, message = assess(streams, period, LIMITS)
    assert got_level == level
    assert words in message


def test_input_counts_take_the_losses_from_sequence_gaps() -> None:
    counts = InputCounts(2)
    # Brute force: a publisher sends 1..100; the node receives a random subset that keeps the
    # last one (a best-effort queue keeps the newest); lost = sent - received from the first.
    rng = random.Random(3)
    received = sorted({1, 100, *rng.sample(range(2, 100), 40)})
    for sequence in received:
        counts.received(0, sequence)
    assert counts.got[0] == len(received) and counts.lost[0] == 100 - len(received)
    # A step back (a restarted publisher) starts afresh; nothing before the first is counted.
    for sequence in (50, 52, 1, 2, 5):
        counts.received(1, sequence)
    assert counts.lost[1] == 1 + 2
    # No sequence number (an rmw without it): received, never a loss.
    counts.received(1, None)
    assert counts.got[1] == 6 and counts.lost[1] == 3
    # A bundle stream (TF): a lost message counts as many samples as the last one received.
    counts.received_bundle(5, 10)
    counts.received_bundle(4, 13)
    assert counts.bundle_got == 9 and counts.bundle_lost == 2 * 4
    assert counts.received_samples() == len(received) + 6 + 9
    assert counts.lost_samples() == 100 - len(received) + 3 + 8
