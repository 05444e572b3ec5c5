"""Plots of an analysis: phase probabilities against labels, and the assembly sequence.

`phases.png` follows the layout of Fig. 3 of Baisero et al.: one row per finger-object pair
with the filtered probability of an interaction phase, grouped by hand and object, and one
row per hand-object pair with the detected phases (filled) over the labelled ones (outline).
`assembly.png` shows when each object pair interacted and the order in which parts were
assembled, with the constraint each attachment created.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PolyCollection

from interaction_segmenter.common.types import (
    ConstraintEstimate,
    FloatArray,
    Results,
    Scene,
    pair_name,
)
from interaction_segmenter.io.outputs import atomic_path

Intervals = Sequence[tuple[float, float]]
MAX_POINTS = 3000  # per probability row: a figure cannot show more, and drawing costs


def time_axis_label(t0: float) -> str:
    """The x label of every time axis: seconds since t0, the origin the tables use too."""
    return f"time [s] since t0 = {t0:.3f} s (first frame, bag clock)"


def _downsample_max(times: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """At most MAX_POINTS points per row, keeping each bin's maximum (brief peaks stay)."""
    n = len(times)
    if n <= MAX_POINTS:
        return times, values
    starts = np.arange(0, n, -(-n // MAX_POINTS))  # the last bin may be shorter
    return times[starts], np.maximum.reduceat(values, starts, axis=0)


def _shifted(intervals: Intervals, t0: float) -> Intervals:
    return [(start - t0, end - t0) for start, end in intervals]


def _interval_bars(
    axis: plt.Axes, rows: Sequence[tuple[float, Intervals]], height: float, **style: Any
) -> None:
    """Bars [t0, t1] x [y, y + height] of every (y, intervals) row, as one collection."""
    boxes = [
        [(t0, y), (t0, y + height), (t1, y + height), (t1, y)]
        for y, intervals in rows
        for t0, t1 in intervals
    ]
    if boxes:
        axis.add_collection(PolyCollection(boxes, **style))


ROW_INCHES = 0.45  # height of one row of plot_phases


def plot_phases(
    path: Path,
    times: FloatArray,
    finger_pairs: Sequence[tuple[str, str]],
    finger_probabilities: FloatArray,
    hand_detected: Mapping[tuple[str, str], Intervals],
    hand_labels: Mapping[tuple[str, str], Intervals] | None = None,
    max_rows: int = 48,
) -> None:
    """Probability rows for finger-object pairs, interval rows for hand-object pairs.

    Finger-object pairs that never come near a phase (max probability < 0.05) are left out
    to keep the figure readable; `max_rows` caps the number of probability rows.

    All rows share one Axes, each in its own unit band (probability 0..1 fills 0.9 of it),
    with separators and a time grid: one subplot per row made matplotlib lay out, tick and
    share the x limits of dozens of Axes, which cost seconds per figure for the same content.
    """
    t0 = float(times[0]) if len(times) else 0.0
    rel, finger_probabilities = _downsample_max(np.asarray(times) - t0, finger_probabilities)
    keep = [
        i for i in range(len(finger_pairs)) if finger_probabilities[:, i].max(initial=0) >= 0.05
    ]
    keep = keep[:max_rows]
    hand_pairs = sorted(set(hand_detected) | set(hand_labels or {}))
    n_rows = max(len(keep) + len(hand_pairs), 1)
    height = ROW_INCHES * n_rows + 1.2
    figure, axis = plt.subplots(figsize=(12, height))

    def base(row: int) -> float:
        return float(n_rows - 1 - row)  # row 0 at the top

    labels: list[str] = []
    for row, pair_index in enumerate(keep):
        axis.fill_between(
            rel,
            base(row),
            base(row) + 0.9 * finger_probabilities[:, pair_index],
            step="mid",
            color="tab:blue",
            alpha=0.6,
        )
        labels.append(pair_name(*finger_pairs[pair_index]).replace(" – ", " –\n"))
    labelled, detected = [], []
    for offset, pair in enumerate(hand_pairs):
        y = base(len(keep) + offset)
        labelled.append((y + 0.05, _shifted((hand_labels or {}).get(pair, []), t0)))
        detected.append((y + 0.2, _shifted(hand_detected.get(pair, []), t0)))
        labels.append(pair_name(*pair).replace(" – ", " –\n"))
    _interval_bars(axis, labelled, 0.9, facecolor="none", edgecolor="black", linewidth=1.0)
    _interval_bars(axis, detected, 0.6, facecolor="tab:orange", alpha=0.8)
    # Row separators; a darker one between the probability rows and the interval rows.
    axis.hlines(
        np.arange(1, n_rows), 0, 1, transform=axis.get_yaxis_transform(), lw=0.5, color="0.75"
    )
    if keep and hand_pairs:
        axis.axhline(base(len(keep) - 1), color="black", linewidth=1.0)
    axis.set_ylim(0, n_rows)
    axis.set_yticks(np.arange(len(labels)) + 0.5, labels[::-1], fontsize=7)
    axis.tick_params(axis="y", left=False)
    axis.grid(axis="x", color="0.85", linewidth=0.5)  # time reference across the rows
    axis.set_axisbelow(True)
    for label in axis.get_yticklabels()[: len(hand_pairs)]:
        label.set_fontweight("bold")
    duration = float(rel[-1]) if len(rel) and rel[-1] > 0 else 1.0
    axis.set_xlim(-0.02 * duration, 1.02 * duration)
    axis.set_xlabel(time_axis_label(t0))
    title = (
        "interaction phases: finger-object phase probability (blue), hand-object detected (orange)"
    )
    if hand_labels is not None:
        title += " vs labels (outline)"
    figure.suptitle(title, fontsize=10, y=1 - 0.2 / height)
    # Margins in inches, the left one fitted to the widest row label: tight_layout would
    # measure every tick and label of the figure for the same result.
    renderer = figure.canvas.get_renderer()  # type: ignore[attr-defined]
    widest = max((t.get_window_extent(renderer).width for t in axis.get_yticklabels()), default=0)
    figure.subplots_adjust(
        left=(widest / figure.dpi + 0.15) / figure.get_figwidth(),
        right=0.99,
        top=1 - 0.5 / height,
        bottom=0.55 / height,
    )
    # zlib level 1 instead of 6: a third less time encoding, for a file about 15 % larger.
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", dpi=110, pil_kwargs={"compress_level": 1})
    plt.close(figure)


def plot_assembly(
    path: Path,
    times: FloatArray,
    object_pairs: Sequence[tuple[str, str]],
    object_detected: Mapping[tuple[str, str], Intervals],
    constraints: Sequence[ConstraintEstimate],
    assembly_order: Sequence[str],
    object_labels: Mapping[tuple[str, str], Intervals] | None = None,
) -> None:
    """Object-object phases over time, the assembly order and each constraint's transform."""
    t0 = float(times[0]) if len(times) else 0.0
    pairs = [p for p in object_pairs if object_detected.get(p) or (object_labels or {}).get(p)]
    n_lines = len(constraints) + 2
    figure, (timeline, table) = plt.subplots(
        2,
        1,
        figsize=(12, 0.45 * max(len(pairs), 3) + 0.22 * n_lines + 1.5),
        gridspec_kw={"height_ratios": [max(len(pairs), 3), 0.5 * n_lines]},
    )
    labelled = [
        (row + 0.05, _shifted((object_labels or {}).get(pair, []), t0))
        for row, pair in enumerate(pairs)
    ]
    detected = [
        (row + 0.2, _shifted(object_detected.get(pair, []), t0)) for row, pair in enumerate(pairs)
    ]
    _interval_bars(timeline, labelled, 0.9, facecolor="none", edgecolor="black")
    _interval_bars(timeline, detected, 0.6, facecolor="tab:green", alpha=0.8)
    timeline.set_yticks(np.arange(len(pairs)) + 0.5)
    timeline.set_yticklabels([pair_name(a, b) for a, b in pairs], fontsize=8)
    timeline.set_ylim(0, max(len(pairs), 1))
    timeline.set_xlim(0, float(times[-1] - t0) if len(times) else 1.0)
    timeline.set_xlabel(time_axis_label(t0))
    timeline.set_title("object-object phases (detected filled, labelled outline)", fontsize=10)

    table.axis("off")
    lines = ["assembly order: " + " → ".join(assembly_order or ["(none)"]), ""]
    for c in sorted(constraints, key=lambda c: c.time_established):
        t = np.asarray(c.translation) * 1000
        lines.append(
            f"{c.time_established - t0:6.1f} s  {pair_name(c.parent, c.child)}: "
            f"t = ({t[0]:.1f}, {t[1]:.1f}, {t[2]:.1f}) mm, "
            f"spread {c.translation_spread * 1000:.1f} mm / {np.degrees(c.rotation_spread):.2f}°, "
            f"n = {c.sample_count}"
        )
    table.text(0, 1, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=7.5)
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", dpi=110)
    plt.close(figure)


def _intervals_by_pair(results: Results) -> dict[frozenset[str], list[tuple[float, float]]]:
    return {frozenset((p.a, p.b)): list(p.intervals) for p in results.phases}


def plot_run(
    out: Path,
    scene: Scene,
    times: FloatArray,
    pairs: Sequence[tuple[str, str]],
    probabilities: FloatArray,
    results: Results,
    labels: Results | None = None,
) -> list[Path]:
    """phases.png and assembly.png of one run (offline analysis or recorded live run).

    `pairs` / `probabilities` (P, T): the finger-object and object-object pairs and their
    filtered probabilities; detected intervals come from `results`, labels are optional.
    """
    detected = _intervals_by_pair(results)
    truth = _intervals_by_pair(labels) if labels is not None else None

    def table(
        source: dict[frozenset[str], list[tuple[float, float]]], wanted: Sequence[tuple[str, str]]
    ) -> dict[tuple[str, str], list[tuple[float, float]]]:
        return {pair: source.get(frozenset(pair), []) for pair in wanted}

    fingers = set(scene.fingers)
    finger_rows = [i for i, (a, _) in enumerate(pairs) if a in fingers]
    object_pairs = [pair for pair in pairs if pair[0] not in fingers]
    hand_pairs = [(hand, obj) for hand in scene.hands for obj in scene.objects]
    phases_png, assembly_png = out / "phases.png", out / "assembly.png"
    plot_phases(
        phases_png,
        times,
        [pairs[i] for i in finger_rows],
        np.asarray(probabilities)[finger_rows].T,
        table(detected, hand_pairs),
        None if truth is None else table(truth, hand_pairs),
    )
    plot_assembly(
        assembly_png,
        times,
        object_pairs,
        table(detected, object_pairs),
        results.constraints,
        results.assembly_order,
        None if truth is None else table(truth, object_pairs),
    )
    return [phases_png, assembly_png]
