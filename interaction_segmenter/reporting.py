"""Text tables of a run's results, printed by `analyze` and `make demo` alike."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.core.types import Results, Scene

SHOWN_INTERVALS = 4


def results_table(results: Results, scene: Scene) -> str:
    """Hand-object and object-object phases, constraints and the assembly order."""
    lines = [f"{'pair':<36} {'phases':>6} {'time [s]':>9}  intervals [s]"]
    for phase in results.phases:
        if not phase.intervals or not (phase.a in scene.hands or phase.a in scene.objects):
            continue
        total = sum(t1 - t0 for t0, t1 in phase.intervals)
        shown = ", ".join(f"{t0:.2f}-{t1:.2f}" for t0, t1 in phase.intervals[:SHOWN_INTERVALS])
        more = " ..." if len(phase.intervals) > SHOWN_INTERVALS else ""
        pair = f"{phase.a} – {phase.b}"
        lines.append(f"{pair:<36} {len(phase.intervals):>6} {total:>9.2f}  {shown}{more}")
    lines += ["", "constraints (child pose in the parent's frame):"]
    for c in results.constraints:
        t = np.asarray(c.translation) * 1000
        q = ", ".join(f"{v:.3f}" for v in c.rotation)
        lines.append(
            f"  {c.parent} → {c.child}: t = ({t[0]:.1f}, {t[1]:.1f}, {t[2]:.1f}) mm, q = ({q}), "
            f"n = {c.sample_count}, from {c.time_established:.2f} s"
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
    from interaction_segmenter.commands.evaluate import (
        constraint_table,
        summary_lines,
        transition_table,
    )
    from interaction_segmenter.core.scoring import evaluate_results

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
