"""Benchmark: `analyze` of a 16-body, 120 Hz, 10-minute bag against rosbags deserialising it.

Baselines, measured in the same run on the same bag:
* rosbags reading every raw message and `deserialize_cdr` of each one;
* `deserialize_cdr` alone (the raw messages read beforehand).
Ours: the whole `analyze` (read, frame clock, features, CRF filtering of every pair, votes,
constraints, results.json, results.mcap, phases.png, assembly.png), with the time of each
stage (the `progress` marks of `analyze_bag`) and the peak resident memory of `analyze`.
Target: analyze / deserialize <= 2.0 (issue 11; the long-term aim is 1.0).

results.mcap (issue 12: input poses, /tf, markers, outputs, /tf_static; 1.4 M messages here)
is timed on its own against a baseline of the same run: rosbags' Writer writing the same
messages one call each (what a per-message writer costs; io/mcap_file.py says why).

Run: ``make bench`` or ``.venv/bin/python -m pytest test/bench/test_bench_analyze.py -s``;
``BENCH_ANALYZE_SECONDS=120`` for a shorter bag while iterating (the target is for 600 s).
"""

from __future__ import annotations

import itertools
import os
import resource
import shutil
import time
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from support.bench_data import write_benchmark_bag

from interaction_segmenter.commands.analyze import (
    analyze_bag,
    plot_outputs,
    write_outputs,
    write_results_mcap,
)
from interaction_segmenter.io.typestore import project_typestore

BODIES = 16
DURATION_S = float(os.environ.get("BENCH_ANALYZE_SECONDS", "600"))
TARGET = 2.0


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
    raw: list[tuple[bytes, str]] = []
    begin = time.perf_counter()
    with AnyReader([bag], default_typestore=store) as reader:
        for connection, _t, data in reader.messages():
            raw.append((data, connection.msgtype))
    read_s = time.perf_counter() - begin
    begin = time.perf_counter()
    for data, msgtype in raw:
        store.deserialize_cdr(data, msgtype)
    deserialize_s = time.perf_counter() - begin
    count = len(raw)
    del raw

    out = tmp_path / "out"
    reset = _reset_peak_rss()
    begin = time.perf_counter()
    marks: list[tuple[str, float]] = []
    analysis = analyze_bag(
        scene, bag, progress=lambda label: marks.append((label, time.perf_counter()))
    )
    analyzed_s = time.perf_counter() - begin
    marks.append(("end", time.perf_counter()))
    begin = time.perf_counter()
    write_outputs(analysis, out, None, plots=False, force=False)
    written_s = time.perf_counter() - begin
    begin = time.perf_counter()
    plot_outputs(analysis, out, None)
    plotted_s = time.perf_counter() - begin
    peak_mib = _peak_rss_mib(reset)
    ours = analyzed_s + written_s + plotted_s
    shutil.rmtree(tmp_path / "data")
    begin = time.perf_counter()
    write_results_mcap(analysis, tmp_path / "again.mcap")
    mcap_s = time.perf_counter() - begin
    results_messages, rosbags_write_s = _rosbags_rewrite(out / "results.mcap", tmp_path, store)

    pairs = len(analysis.trace.pairs) + len(analysis.trace.hand_pairs)
    print(f"messages: {count}, frames: {analysis.tracks.n_frames}, pairs: {pairs}")
    print(f"rosbags raw read of every message        {read_s:7.2f} s")
    print(f"rosbags deserialize_cdr of every msg     {deserialize_s:7.2f} s")
    print(f"analyze: read + phases + constraints     {analyzed_s:7.2f} s")
    for (label, at), (_, until) in itertools.pairwise(marks):
        print(f"  of which {label:30s} {until - at:7.2f} s")
    print(f"analyze: results.json + .mcap + layout   {written_s:7.2f} s")
    print(f"analyze: phases.png + assembly.png       {plotted_s:7.2f} s")
    print(f"analyze: total                           {ours:7.2f} s")
    scope = "analyze" if reset else "whole benchmark process"
    print(f"peak resident memory ({scope}) {peak_mib:7.0f} MiB")
    print(f"results.mcap alone ({results_messages} messages) {mcap_s:7.2f} s")
    print(f"rosbags Writer, the same messages        {rosbags_write_s:7.2f} s (one call each)")
    print(f"ratio results.mcap / rosbags Writer      = {mcap_s / rosbags_write_s:.2f}")
    print(
        f"ratio analyze / deserialize              = {ours / deserialize_s:.2f}  "
        f"(target <= {TARGET:.1f}, issue 11; long-term aim 1.0)"
    )
    print(f"ratio analyze / (read + deserialize)     = {ours / (read_s + deserialize_s):.2f}")
    assert analysis.tracks.n_frames >= DURATION_S * 120 - 2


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
