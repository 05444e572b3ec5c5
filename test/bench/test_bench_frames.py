"""Benchmark: the frame clock's cost per sample, streaming and batch.

Figures, all measured in this run:
* streaming cost per sample on a 10x longer recording / on the short one — about 1 when
  `FrameAssembler.push` is O(1) amortised per sample (asserted < 1.5);
* streaming per-sample cost with 32 bodies / with 8 bodies — each frame costs O(bodies), i.e.
  per sample about constant (printed);
* batch `tracks_from_samples` time / streaming time on the same samples (printed).

Run: ``.venv/bin/python -m pytest test/bench/test_bench_frames.py -s``
"""

from __future__ import annotations

import time

import numpy as np

from interaction_segmenter.common.frame_stream import FrameAssembler
from interaction_segmenter.common.frames import (
    FrameClock,
    normalise_quaternions,
    tracks_from_samples,
)
from interaction_segmenter.common.types import BodySamples

RATE_HZ = 120.0


def tracker_samples(n_bodies: int, seconds: float, seed: int = 0) -> dict[str, BodySamples]:
    """Asynchronous bodies at 90-120 Hz with jitter, dropped packets and a few occlusions."""
    rng = np.random.default_rng(seed)
    bodies = {}
    for b in range(n_bodies):
        rate = rng.uniform(90, 120)
        stamps = np.cumsum(rng.uniform(0.8, 1.2, int(seconds * rate)) / rate)
        stamps = stamps[rng.random(stamps.size) > 0.05]
        start = rng.uniform(0, seconds)
        stamps = stamps[(stamps < start) | (stamps > start + 0.5)]  # a 0.5 s occlusion
        quaternions = normalise_quaternions(rng.normal(size=(stamps.size, 4)))
        bodies[f"b{b}"] = BodySamples(stamps, rng.normal(size=(stamps.size, 3)), quaternions)
    return bodies


def stream_seconds_per_sample(bodies: dict[str, BodySamples], clock: FrameClock) -> float:
    names = tuple(bodies)
    stamps = np.concatenate([s.stamps for s in bodies.values()])
    body_of = np.concatenate([np.full(s.stamps.size, b) for b, s in enumerate(bodies.values())])
    row_of = np.concatenate([np.arange(s.stamps.size) for s in bodies.values()])
    order = np.argsort(stamps, kind="stable")
    samples = list(bodies.values())
    assembler = FrameAssembler(names, clock)
    start = time.perf_counter()
    for i in order:
        body = samples[body_of[i]]
        row = row_of[i]
        assembler.push(
            int(body_of[i]), float(stamps[i]), body.positions[row], body.quaternions[row]
        )
    assembler.flush()
    return (time.perf_counter() - start) / order.size


def test_bench_frame_clock() -> None:
    clock = FrameClock(rate_hz=RATE_HZ)
    short = tracker_samples(8, 5.0)
    long = tracker_samples(8, 50.0)
    many = tracker_samples(32, 5.0)
    short_us = 1e6 * min(stream_seconds_per_sample(short, clock) for _ in range(2))
    long_us = 1e6 * min(stream_seconds_per_sample(long, clock) for _ in range(2))
    many_us = 1e6 * min(stream_seconds_per_sample(many, clock) for _ in range(2))

    n_long = sum(s.stamps.size for s in long.values())
    start = time.perf_counter()
    tracks_from_samples(tuple(long), long, clock)
    batch_us = 1e6 * (time.perf_counter() - start) / n_long

    print()
    print(f"streaming, 8 bodies, 5 s   {short_us:7.2f} us/sample")
    print(f"streaming, 8 bodies, 50 s  {long_us:7.2f} us/sample")
    print(f"streaming, 32 bodies, 5 s  {many_us:7.2f} us/sample")
    print(f"batch, 8 bodies, 50 s      {batch_us:7.2f} us/sample")
    print(f"ratio streaming 50 s / 5 s per sample      = {long_us / short_us:.2f}  (O(1): ~1)")
    print(f"ratio streaming 32 / 8 bodies per sample   = {many_us / short_us:.2f}")
    print(f"ratio batch / streaming per sample (50 s)  = {batch_us / long_us:.3f}")
    assert long_us / short_us < 1.5
