"""Benchmark: `analyze` of a 16-body, 120 Hz, 10-minute bag against rosbags deserialising it.

Baselines, measured in the same run on the same bag:
* rosbags reading every raw message and `deserialize_cdr` of each one;
* `deserialize_cdr` alone (the raw messages read beforehand).
Ours: the whole `analyze` (read, frame clock, features, CRF filtering of every pair, votes,
constraints, results.json, results.mcap, phases.png, assembly.png) with the processes the
command uses by default (2 on a machine with two cores: most finger pairs and results.mcap in
a forked child), with the time of each stage (the `progress` marks of `analyze_bag`) and the
peak resident memory of `analyze` and of its largest child.
Target: analyze / deserialize <= 2.0 (issue 11; the long-term aim is 1.0).

results.mcap (issue 12: input poses, /tf, markers, outputs, /tf_static; 1.4 M messages here)
is timed on its own against a baseline of the same run: rosbags' Writer writing the same
messages one call each (what a per-message writer costs; io/mcap/writer.py says why).

Run: ``make bench`` or ``.venv/bin/python -m pytest test/bench/test_bench_analyze.py -s``;
``BENCH_ANALYZE_SECONDS=120`` for a shorter bag while iterating (the target is for 600 s).
"""

from __future__ import annotations

import itertools
import os
import resource
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from support.bench_data import write_benchmark_bag

from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.batch import processes_per_bag
from interaction_segmenter.phases.pipeline import (
    analyze_bag,
    plot_outputs,
    write_outputs,
    write_results_mcap,
)

BODIES = 16
DURATION_S = float(os.environ.get("BENCH_ANALYZE_SECONDS", "600"))
TARGET = 2.0
PROCESSES = int(os.environ.get("BENCH_ANALYZE_PROCESSES", processes_per_bag(None, 1, False)))


def _reset_peak_rss() -> bool:
    """Restart the kernel's resident-set high-water mark (Linux: VmHWM), so that the peak of
    `analyze` is not that of the baseline's message list; False where that is not possible."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        return False
    return True


def _peak_rss_mib(reset: bool) -> float:
    if reset:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # whole process


def test_analyze_against_deserialize(tmp_path: Path) -> None:
    started = time.perf_counter()
    bag, scene = write_benchmark_bag(tmp_path / "data", BODIES, DURATION_S)
    print(
        f"\nbench bag: {BODIES} bodies x 120 Hz x {DURATION_S:.0f} s written in "
        f"{time.perf_counter() - started:.1f} s"
    )

    store = project_typestore()
    # Baseline and analyze alternate, twice each: the machine's speed drifts within a run
    # (up to a fifth here), and the ratio should not depend on which came first.
    baselines = [_rosbags_baseline(bag, store)]
    first, _ = _analyze_once(scene, bag, tmp_path / "out_0")  # its analysis freed at once
    baselines.append(_rosbags_baseline(bag, store))
    second, analysis = _analyze_once(scene, bag, tmp_path / "out_1")
    count = baselines[0].messages
    totals = [first.total_s, second.total_s]
    best = min(first, second, key=lambda run: run.total_s)
    begin = time.perf_counter()
    plot_outputs(analysis, tmp_path / "plots_again", None)
    plotted_s = time.perf_counter() - begin
    shutil.rmtree(tmp_path / "data")
    begin = time.perf_counter()
    write_results_mcap(analysis, tmp_path / "again.mcap")
    mcap_s = time.perf_counter() - begin
    results = tmp_path / "again.mcap"
    results_messages, rosbags_write_s = _rosbags_rewrite(results, tmp_path, store)

    pairs = len(analysis.trace.pairs) + len(analysis.trace.hand_pairs)
    print(f"messages: {count}, frames: {analysis.tracks.n_frames}, pairs: {pairs}")
    print(f"processes for the bag: {PROCESSES} (BENCH_ANALYZE_PROCESSES; the command's default)")
    for index, base in enumerate(baselines):
        print(f"run {index + 1}: rosbags raw read {base.read_s:5.2f} s, deserialize_cdr of every "
              f"message {base.deserialize_s:5.2f} s")  # fmt: skip
    print(f"analyze, two runs: {', '.join(f'{t:.2f} s' for t in totals)}; the faster:")
    print(f"analyze: read + phases + constraints     {best.analyzed_s:7.2f} s")
    for (label, at), (_, until) in itertools.pairwise(best.marks):
        print(f"  of which {label:38s} {until - at:7.2f} s")
    print(f"analyze: results.json, .mcap, layout, plots {best.written_s:7.2f} s")
    print(f"analyze: total                           {best.total_s:7.2f} s")
    scope = "analyze, first run" if first.reset else "whole benchmark process"
    print(
        f"peak resident memory ({scope}) {first.peak_mib:7.0f} MiB; "
        f"largest child {first.child_mib:.0f} MiB"
    )
    print(f"phases.png + assembly.png alone          {plotted_s:7.2f} s")
    print(f"results.mcap alone, one process ({results_messages} messages) {mcap_s:7.2f} s")
    print(f"rosbags Writer, the same messages        {rosbags_write_s:7.2f} s (one call each)")
    print(f"ratio results.mcap / rosbags Writer      = {mcap_s / rosbags_write_s:.2f}")
    fastest = min(b.deserialize_s for b in baselines)
    mean_base = sum(b.deserialize_s for b in baselines) / len(baselines)
    mean_ours = sum(totals) / len(totals)
    print(
        f"ratio analyze / deserialize              = {best.total_s / fastest:.2f}  "
        f"(the faster of each; target <= {TARGET:.1f}, issue 11; long-term aim 1.0)"
    )
    print(f"ratio of the means                       = {mean_ours / mean_base:.2f}")
    reads = min(b.read_s + b.deserialize_s for b in baselines)
    print(f"ratio analyze / (read + deserialize)     = {best.total_s / reads:.2f}")
    assert analysis.tracks.n_frames >= DURATION_S * 120 - 2


@dataclass
class _Baseline:
    messages: int
    read_s: float
    deserialize_s: float


def _rosbags_baseline(bag: Path, store: Any) -> _Baseline:
    """rosbags reading every raw message, then `deserialize_cdr` of each (timed apart)."""
    raw: list[tuple[bytes, str]] = []
    begin = time.perf_counter()
    with AnyReader([bag], default_typestore=store) as reader:
        for connection, _t, data in reader.messages():
            raw.append((data, connection.msgtype))
    read_s = time.perf_counter() - begin
    begin = time.perf_counter()
    for data, msgtype in raw:
        store.deserialize_cdr(data, msgtype)
    return _Baseline(len(raw), read_s, time.perf_counter() - begin)


@dataclass
class _Run:
    marks: list[tuple[str, float]]
    analyzed_s: float
    written_s: float
    peak_mib: float
    child_mib: float
    reset: bool

    @property
    def total_s(self) -> float:
        return self.analyzed_s + self.written_s


def _analyze_once(scene: Path, bag: Path, out: Path) -> tuple[_Run, Any]:
    """What `analyze --bag BAG --out OUT` does, timed by stage."""
    reset = _reset_peak_rss()
    marks: list[tuple[str, float]] = []
    begin = time.perf_counter()
    analysis = analyze_bag(
        scene,
        bag,
        progress=lambda label: marks.append((label, time.perf_counter())),
        processes=PROCESSES,
    )
    analyzed_s = time.perf_counter() - begin
    marks.append(("end", time.perf_counter()))
    begin = time.perf_counter()
    # As the command does: with two processes, results.mcap is written beside the plots.
    write_outputs(analysis, out, None, plots=True, force=False, processes=PROCESSES)
    written_s = time.perf_counter() - begin
    peak_mib = _peak_rss_mib(reset)
    child_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    shutil.rmtree(out)
    return _Run(marks, analyzed_s, written_s, peak_mib, child_mib, reset), analysis


def _rosbags_rewrite(results: Path, tmp_path: Path, store: object) -> tuple[int, float]:
    """Write every message of `results` again with rosbags' Writer (zstd chunks, as ours):
    the time of the write calls (a pass that only reads is subtracted)."""
    begin = time.perf_counter()
    with AnyReader([results], default_typestore=store) as reader:  # type: ignore[arg-type]
        count = sum(1 for _ in reader.messages())
    read_s = time.perf_counter() - begin
    writer = Writer(tmp_path / "rosbags_copy", version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    begin = time.perf_counter()
    with AnyReader([results], default_typestore=store) as reader, writer:  # type: ignore[arg-type]
        connections = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)  # type: ignore[arg-type]
            for c in reader.connections
        }
        for connection, log_ns, raw in reader.messages():
            writer.write(connections[connection.id], log_ns, raw)
    return count, time.perf_counter() - begin - read_s
