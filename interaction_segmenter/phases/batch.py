"""The per-bag jobs of `analyze`'s batch (`--workers`, `--scheduler`): plain, picklable
`BagJob`s in, `BagSummary` rows out, and the summary table (`commands/analyze.py` runs them in
worker processes or on a Dask cluster)."""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import Results
from interaction_segmenter.io.labels import check_label_times, labels_for_scene, load_results
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases.pipeline import Analysis, analyze_bag, write_outputs
from interaction_segmenter.phases.reporting import ratio
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results


@dataclasses.dataclass(frozen=True)
class BagJob:
    """One bag of a batch: what a worker needs (plain paths, picklable)."""

    name: str
    scene: Path
    bag: Path
    out: Path
    labels: Path | None
    model: Path | None
    params_file: Path | None
    plots: bool
    force: bool
    mcap: bool = True
    processes: int = 1
    decoder: str = "model"
    allow_damaged: bool = False


def processes_per_bag(requested: int | None, workers: int, cluster: bool) -> int:
    """How many processes one bag's analysis uses: `--processes`, or 2 where the machine has
    two cores for each worker (more would not shorten it: `analysis.analyze_tracks`)."""
    if requested is not None:
        if requested < 1:
            raise UserFacingError("--processes must be >= 1")
        return requested
    if cluster:
        return 1  # the cluster's workers share their machines as the cluster sees fit
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return 2 if (cores or 1) >= 2 * max(workers, 1) else 1


@dataclasses.dataclass(frozen=True)
class BagSummary:
    """One row of the batch summary."""

    name: str
    frames: int = 0
    seconds: float = 0.0
    hand_phases: int = 0
    object_phases: int = 0
    constraints: int = 0
    # Per kind (hand, object): TP, FP, FN with matches at most MAX_OFFSET_S apart.
    scores: dict[str, tuple[int, int, int]] | None = None
    error: str = ""


MAX_OFFSET_S = 1.0  # as `evaluate`'s default


def checked_labels(job: BagJob) -> Results | None:
    """The job's labels, checked against its scene (pairs it lacks: one warning on stderr;
    none it has, or no phase: an error)."""
    if job.labels is None:
        return None
    labels, notes = labels_for_scene(
        load_results(job.labels), load_scene(job.scene), str(job.labels)
    )
    for note in notes:
        print(f"warning: {note}", file=sys.stderr)
    return labels


def check_times(labels: Results | None, analysis: Analysis, job: BagJob) -> None:
    if labels is not None:
        times = analysis.tracks.times
        check_label_times(labels, float(times[0]), float(times[-1]), str(job.labels))


def analyze_job(job: BagJob) -> BagSummary:
    """Analyse one bag and write its results folder (run in a worker process)."""
    try:
        labels = checked_labels(job)
        analysis = analyze_bag(
            job.scene,
            job.bag,
            job.model,
            job.params_file,
            processes=job.processes,
            decoder=job.decoder,
            allow_damaged=job.allow_damaged,
        )
        check_times(labels, analysis, job)
        write_outputs(analysis, job.out, labels, job.plots, job.force, job.mcap, job.processes)
    except (UserFacingError, OSError) as error:
        return BagSummary(job.name, error=str(error).splitlines()[0])
    results, scene = analysis.results, analysis.scene
    times = analysis.tracks.times
    scores = None
    if labels is not None:
        span = (float(times[0]), float(times[-1]) - analysis.model.smoothing_lag_s)
        pairs, _ = evaluate_results(results, labels, scene, span, max_offset_s=MAX_OFFSET_S)
        scores = {}
        for kind in ("hand", "object"):
            total = sum((p.score for p in pairs if p.kind == kind), TransitionScore())
            scores[kind] = (total.true_positives, total.false_positives, total.false_negatives)
    return BagSummary(
        job.name,
        frames=analysis.tracks.n_frames,
        seconds=float(times[-1] - times[0]),
        hand_phases=sum(len(p.intervals) for p in results.phases if p.a in scene.hands),
        object_phases=sum(len(p.intervals) for p in results.phases if p.a in scene.objects),
        constraints=len(results.constraints),
        scores=scores,
    )


def batch_table(summaries: list[BagSummary]) -> list[str]:
    """One row per bag; precision / recall per bag and over all (matches <= 1 s apart)."""
    lines = [
        f"transitions scored with matches at most {MAX_OFFSET_S:g} s apart (precision P, recall R)",
        f"{'bag':28s} {'frames':>7s} {'s':>7s} {'hand ph':>7s} {'obj ph':>6s} {'constr':>6s} "
        f"{'hand P':>6s} {'hand R':>6s} {'obj P':>6s} {'obj R':>6s}",
    ]
    totals = {kind: TransitionScore() for kind in ("hand", "object")}
    for row in summaries:
        if row.error:
            lines.append(f"{row.name:28s} FAILED: {row.error}")
            continue
        cells = []
        for kind in ("hand", "object"):
            if row.scores is None:
                cells += ["-", "-"]
                continue
            tp, fp, fn = row.scores[kind]
            score = TransitionScore(tp, fp, fn)
            totals[kind] = totals[kind] + score
            cells += [ratio(score.precision), ratio(score.recall)]
        lines.append(
            f"{row.name:28s} {row.frames:7d} {row.seconds:7.1f} {row.hand_phases:7d} "
            f"{row.object_phases:6d} {row.constraints:6d} "
            + " ".join(f"{cell:>6s}" for cell in cells)
        )
    if any(row.scores for row in summaries):
        cells = [
            ratio(getattr(totals[kind], attribute))
            for kind in ("hand", "object")
            for attribute in ("precision", "recall")
        ]
        lines.append(f"{'all labelled bags':28s} {'':51s}" + " ".join(f"{c:>6s}" for c in cells))
    return lines
