"""Text tables of a run's results, printed by `analyze` and `make demo` alike."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from interaction_segmenter.common.types import Results, Scene, pair_name
from interaction_segmenter.phases.analysis import PhaseTrace
from interaction_segmenter.phases.scoring import (
    ConstraintEvaluation,
    PairEvaluation,
    TransitionScore,
    evaluate_results,
)

SHOWN_INTERVALS = 4


def time_origin_line(t0: float) -> str:
    """The one time origin of tables and plots: times are seconds since t0 (the first frame)."""
    return f"times in s since t0 = {t0:.3f} s (the first frame, on the bag's header clock)"


def results_table(results: Results, scene: Scene, t0: float) -> str:
    """Hand-object and object-object phases, constraints and the assembly order; times as
    seconds since `t0` (results.json keeps the bag clock and records t0 in its metadata)."""
    lines = [
        time_origin_line(t0),
        "",
        f"{'pair':<36} {'phases':>6} {'time [s]':>9}  intervals [s since t0]",
    ]
    for phase in results.phases:
        if not phase.intervals or not (phase.a in scene.hands or phase.a in scene.objects):
            continue
        total = sum(end - start for start, end in phase.intervals)
        shown = ", ".join(
            f"{start - t0:.2f}-{end - t0:.2f}" for start, end in phase.intervals[:SHOWN_INTERVALS]
        )
        more = " ..." if len(phase.intervals) > SHOWN_INTERVALS else ""
        pair = pair_name(phase.a, phase.b)
        lines.append(f"{pair:<36} {len(phase.intervals):>6} {total:>9.2f}  {shown}{more}")
    lines += ["", "constraints (parent – child: the child's pose in the parent's frame):"]
    for c in results.constraints:
        t = np.asarray(c.translation) * 1000
        q = ", ".join(f"{v:.3f}" for v in c.rotation)
        lines.append(
            f"  {pair_name(c.parent, c.child)}: t = ({t[0]:.1f}, {t[1]:.1f}, {t[2]:.1f}) mm, "
            f"q (x, y, z, w) = ({q}), n = {c.sample_count}, "
            f"from {c.time_established - t0:.2f} s"
        )
    if not results.constraints:
        lines.append("  (none)")
    lines += ["", "assembly order: " + (" → ".join(results.assembly_order) or "(none)")]
    return "\n".join(lines)


def evaluation_report(
    results: Results, labels: Results, scene: Scene, span: tuple[float, float]
) -> str:
    """Per-pair transition table, constraint errors and summary (Tables I and II of the paper).

    `span`: the recording's decided time range; phase edges at its ends are not transitions.
    """
    pairs, constraints = evaluate_results(results, labels, scene, span)
    return "\n".join(
        [
            "== transitions per pair",
            *transition_table(pairs),
            "",
            "== constraints",
            *constraint_table(constraints),
            "",
            "== summary",
            *summary_lines(pairs, constraints),
        ]
    )


def ratio(value: float, width: int = 0, digits: int = 3) -> str:
    """A precision / recall for printing: 'n/a' for 0/0 (nothing detected / nothing to find)."""
    text = "n/a" if math.isnan(value) else f"{value:.{digits}f}"
    return text.rjust(width)


def transition_table(pairs: list[PairEvaluation]) -> list[str]:
    lines = [
        f"{'pair':34s} {'TP':>4s} {'FP':>4s} {'FN':>4s} {'prec':>6s} {'recall':>6s} "
        f"{'mean ms':>8s} {'std ms':>7s}"
    ]
    for pair in pairs:
        s = pair.score
        lines.append(
            f"{pair_name(pair.a, pair.b):34s} {s.true_positives:4d} {s.false_positives:4d} "
            f"{s.false_negatives:4d} {ratio(s.precision, 6, 2)} {ratio(s.recall, 6, 2)} "
            f"{s.timing_mean_ms:8.1f} {s.timing_std_ms:7.1f}"
        )
    return lines


def constraint_table(constraints: list[ConstraintEvaluation]) -> list[str]:
    lines = [f"{'parent – child':34s} {'found':>5s} {'trans mm':>9s} {'rot deg':>8s}"]
    for c in constraints:
        if c.found:
            lines.append(
                f"{pair_name(c.parent, c.child):34s} {'yes':>5s} {c.translation_error * 1e3:9.2f} "
                f"{np.degrees(c.rotation_error):8.2f}"
            )
        else:
            lines.append(f"{pair_name(c.parent, c.child):34s} {'no':>5s} {'-':>9s} {'-':>8s}")
    return lines


def summary_lines(
    pairs: list[PairEvaluation], constraints: list[ConstraintEvaluation]
) -> list[str]:
    lines = []
    for kind in ("hand", "finger", "object"):
        total = sum((p.score for p in pairs if p.kind == kind), TransitionScore())
        lines.append(
            f"{kind + '-object' if kind != 'object' else 'object-object':14s} "
            f"TP {total.true_positives:4d} FP {total.false_positives:4d} "
            f"FN {total.false_negatives:4d}  precision {ratio(total.precision)}  "
            f"recall {ratio(total.recall)}  timing std {total.timing_std_ms:.1f} ms"
        )
    found = [c for c in constraints if c.found]
    if found:
        t = np.array([c.translation_error for c in found]) * 1e3
        r = np.degrees([c.rotation_error for c in found])
        lines.append(
            f"constraints    {len(found)}/{len(constraints)} found  translation mm median "
            f"{np.median(t):.2f} max {t.max():.2f}  rotation deg median {np.median(r):.2f} "
            f"max {r.max():.2f}"
        )
    else:
        lines.append(f"constraints    0/{len(constraints)} found")
    return lines


def start_publications(
    results: Results, trace: PhaseTrace, object_pairs: Sequence[tuple[str, str]], lag_s: float
) -> dict[tuple[str, str], list[float]]:
    """Per pair, when the live node would confirm each phase start (bag clock): its dated
    start plus the smoothing lag for finger- and hand-object phases; for an object-object
    phase, the first frame its attachment is known plus the lag (NaN if never known)."""
    objects = {tuple(pair) for pair in object_pairs}
    row_of = {tuple(pair): row for row, pair in enumerate(trace.pairs)}
    published: dict[tuple[str, str], list[float]] = {}
    for phase in results.phases:
        pair = (phase.a, phase.b)
        row = row_of.get(pair)
        if pair not in objects:
            published[pair] = [start + lag_s for start, _ in phase.intervals]
            continue
        if row is None:
            published[pair] = [math.nan for _ in phase.intervals]
            continue
        known = trace.times[trace.states[row]]
        times = []
        for start, _end in phase.intervals:
            after = known[known >= start - 1e-9]
            times.append(float(after[0]) + lag_s if after.size else math.nan)
        published[pair] = times
    return published


def detection_latency_lines(
    results: Results, trace: PhaseTrace, object_pairs: Sequence[tuple[str, str]], lag_s: float
) -> list[str]:
    """Offline, the confirmed detection latency the live node would have for each phase start
    (publication - dated time): the smoothing lag for finger- and hand-object phases; for an
    object-object phase, from its back-dated start to the first frame its attachment is known,
    plus the lag (the live node publishes the decided frame one lag later)."""
    objects = {tuple(pair) for pair in object_pairs}
    published = start_publications(results, trace, object_pairs, lag_s)
    latencies = [
        at - start
        for phase in results.phases
        if (phase.a, phase.b) in objects
        for (start, _), at in zip(phase.intervals, published[(phase.a, phase.b)], strict=True)
        if math.isfinite(at)
    ]
    lines = ["== detection latency (s) of phase starts: publication - dated time"]
    lines.append(f"finger-, hand-object   {lag_s:.2f} (the smoothing lag; provisional events: 0)")
    if latencies:
        values = np.asarray(latencies)
        lines.append(
            f"object-object          median {np.median(values):.2f}, p95 "
            f"{np.percentile(values, 95):.2f}, max {values.max():.2f} ({values.size} phases)"
        )
    return lines
