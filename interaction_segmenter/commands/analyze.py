"""`interaction-segmenter analyze`: the live pipeline on a recorded bag, as fast as it can.

Writes into DIR:
  results.json   phases (hand-object, finger-object, object-object), constraints, assembly order
  results.mcap   one MCAP file for Foxglove and replay: input poses, /tf, markers, the node's
                 outputs, constraints on /tf_static (phases/results_bag.py); --no-mcap skips it
  foxglove_layout.json  a Foxglove layout for this scene's results.mcap
  phases.png     per finger-object pair the phase probability; hand phases (vs labels)
  assembly.png   object-object phases, assembly order and constraints
and prints a summary table. Settings come from the same params file as the live node
(config/interaction_node.yaml by default), so both give the same phases and constraints.

Many bags: repeat `--bag` (with one `--scene` for all, or one per bag; `--labels` one per bag),
or give a folder holding bags with their scenes beside them (NAME and NAME.scene.yaml, and
NAME.labels.json when labelled: the layout of `simulate` and of bags/). Each bag gets
DIR/NAME/, and DIR/summary.txt / summary.json hold one row per bag (scores when labelled).
`--workers N` runs N worker processes (concurrent.futures); `--scheduler tcp://host:8786`
runs the same jobs on an existing Dask cluster (the optional extra "cluster": distributed).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from interaction_segmenter.commands.arguments import add_allow_damaged
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.frames import tracks_from_samples
from interaction_segmenter.common.params import load_params_file
from interaction_segmenter.common.types import PoseTracks, Results, Scene
from interaction_segmenter.io.bag_reader import read_segments, read_tracks
from interaction_segmenter.io.labels import (
    check_label_times,
    holds_phase_labels,
    labels_for_scene,
    load_results,
    results_metadata,
    save_results,
)
from interaction_segmenter.io.outputs import check_output_dir, staged_outputs, write_text_atomic
from interaction_segmenter.io.scene import load_scene, load_scene_for_phases, scene_next_to
from interaction_segmenter.phases.analysis import PhaseTrace, analyze_tracks
from interaction_segmenter.phases.constraint_messages import constraint_array_bytes
from interaction_segmenter.phases.foxglove_layout import foxglove_layout_json
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.messages import (
    hand_pairs_observed,
)
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.plots import plot_run
from interaction_segmenter.phases.reporting import (
    detection_latency_lines,
    evaluation_report,
    ratio,
    results_table,
    start_publications,
)
from interaction_segmenter.phases.results_bag import (
    ResultsContent,
    write_results_file,
    write_results_file_beside,
)
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.phases.settings import (
    DECODER_PRESETS,
    NODE_NAME,
    PARAMETERS,
    decoder_preset,
    frame_clock,
    prepare_model,
)

# No tqdm monitor thread: analyze forks only from a single-threaded process (common.forked).
# The bars are drawn only on a terminal (disable=None): a redirected log gets no "\r" lines.
tqdm.monitor_interval = 0


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene",
        action="append",
        type=Path,
        help="scene YAML (once for all bags or once per bag; default for a folder of bags: "
        "NAME.scene.yaml beside each bag)",
    )
    parser.add_argument(
        "--bag",
        action="append",
        required=True,
        type=Path,
        help="rosbag2 folder or .mcap / .db3, or a folder of bags (repeatable)",
    )
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--model", type=Path, help="CRF model JSON (default: shipped model)")
    parser.add_argument(
        "--labels",
        action="append",
        type=Path,
        help="labels JSON: plot and score against it (one per bag)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="bags analysed at once, in worker processes (default 1)",
    )
    parser.add_argument(
        "--processes",
        type=int,
        default=None,
        help="processes for one bag: 2 splits its pairs and writes results.mcap beside the rest "
        "(default: 2 when the machine has two cores per worker, else 1; 1 on a --scheduler)",
    )
    parser.add_argument(
        "--scheduler",
        help="address of a Dask scheduler (tcp://host:8786): run the bags on that cluster",
    )
    parser.add_argument(
        "--params-file",
        type=Path,
        default=None,
        help="interaction node parameters (default: config/interaction_node.yaml)",
    )
    parser.add_argument(
        "--decoder",
        choices=DECODER_PRESETS,
        default="model",
        help="how phases are decided: 'model' as the model file says (default); 'paper' as "
        "Baisero et al.: every pair's MAP sequence (Viterbi) and the majority vote, object "
        "pairs by their CRF, no stillness gate or rigid attachment tracker",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip phases.png, assembly.png")
    parser.add_argument(
        "--no-mcap",
        action="store_true",
        help="skip results.mcap and foxglove_layout.json (the Foxglove / replay file: about 5 s "
        "for 10 minutes of 16 bodies, docs/foxglove.md)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite results in --out")
    parser.add_argument(
        "--split-on-time-jump",
        action="store_true",
        help="a bag whose header stamps jump: analyse each part between the jumps on its own "
        "(OUT/segment_K/), as the live node starts afresh at each jump",
    )
    add_allow_damaged(parser)


@dataclasses.dataclass
class Analysis:
    """Everything one analysis produced (what `analyze` writes, for tests and the demo)."""

    scene: Scene
    model: InteractionModel
    tracks: PoseTracks
    layout: PairLayout
    results: Results
    trace: PhaseTrace
    pair_observed: np.ndarray  # (P, T)
    hand_observed: np.ndarray  # (H, T)
    frame_indices: np.ndarray  # (T,)
    constraint_messages: list[tuple[float, bytes]]
    read_summary: str
    frame_id: str = "world"  # the input poses' frame (the world frame of results.mcap)


def node_settings(params_file: Path | None) -> dict[str, Any]:
    return load_params_file(
        params_file or paths.config_path("interaction_node.yaml"), NODE_NAME, PARAMETERS
    )


def analyze_bag(
    scene_path: Path,
    bag: Path,
    model_path: Path | None = None,
    params_file: Path | None = None,
    progress: Any = None,
    processes: int = 1,
    decoder: str = "model",
    allow_damaged: bool = False,
) -> Analysis:
    """Read and analyse one bag; `processes` > 1 splits its pairs over that many processes;
    `decoder`: a preset of `DECODER_PRESETS`."""
    settings = node_settings(params_file)
    scene = load_scene_for_phases(scene_path)
    model = decoder_preset(prepare_model(model_path, settings), decoder)
    step = progress or (lambda label: None)

    step("reading the bag")
    tracks, report = read_tracks(
        bag,
        scene,
        stamps=settings["stamp_source"],
        clock=frame_clock(scene, settings),
        allow_damaged=allow_damaged,
        max_stamp_jump_s=settings["max_stamp_jump"],
        expected_frame_id=settings["expected_frame_id"],
    )
    step("phases and constraints")
    analysis = analysis_of(
        tracks, scene, model, settings, report.summary(), bag, report.frame_id, step, processes
    )
    return with_metadata(analysis, bag, scene_path, model_path)


def with_metadata(
    analysis: Analysis, bag: Path, scene_path: Path, model_path: Path | None
) -> Analysis:
    """Record in the results where they came from and their time origin (results.json)."""
    analysis.results.metadata = results_metadata(
        float(analysis.tracks.times[0]),
        bag=bag.name,
        scene=scene_path.name,
        model=model_path.name if model_path else "default_model.json (shipped)",
    )
    return analysis


def analyze_segments(
    scene_path: Path,
    bag: Path,
    model_path: Path | None = None,
    params_file: Path | None = None,
    processes: int = 1,
    decoder: str = "model",
    allow_damaged: bool = False,
) -> list[Analysis]:
    """`analyze_bag` for a bag whose header stamps jump: one analysis per segment between the
    jumps (`--split-on-time-jump`), as the live node starts afresh at each."""
    settings = node_settings(params_file)
    scene = load_scene_for_phases(scene_path)
    model = decoder_preset(prepare_model(model_path, settings), decoder)
    recordings, report = read_segments(
        bag,
        scene,
        stamps=settings["stamp_source"],
        allow_damaged=allow_damaged,
        max_stamp_jump_s=settings["max_stamp_jump"],
        expected_frame_id=settings["expected_frame_id"],
    )
    clock = frame_clock(scene, settings)
    return [
        with_metadata(
            analysis_of(
                tracks_from_samples(scene.tracked_bodies, recording.bodies, clock),
                scene,
                model,
                settings,
                report.summary(),
                bag,
                report.frame_id,
                processes=processes,
            ),
            bag,
            scene_path,
            model_path,
        )
        for recording in recordings
    ]


def analysis_of(
    tracks: PoseTracks,
    scene: Scene,
    model: InteractionModel,
    settings: dict[str, Any],
    read_summary: str,
    bag: Path,
    frame_id: str | None = None,
    progress: Any = None,
    processes: int = 1,
) -> Analysis:
    if tracks.n_frames == 0:
        raise UserFacingError(f"{bag}: no frame could be formed from the scene's pose topics")
    results, trace = analyze_tracks(
        tracks,
        scene,
        model,
        constraint_period_s=settings["constraint_period"],
        progress=progress,
        processes=processes,
    )
    layout = PairLayout.for_scene(scene)
    pair_valid = trace.observed
    messages = [
        (u.stamp, constraint_array_bytes(u.estimates, u.assembly_order, u.stamp))
        for u in trace.constraint_updates
    ]
    return Analysis(
        scene=scene,
        model=model,
        tracks=tracks,
        layout=layout,
        results=results,
        trace=trace,
        pair_observed=pair_valid,
        hand_observed=hand_pairs_observed(layout, pair_valid),
        frame_indices=np.round(tracks.times * scene.rate_hz).astype(np.int64),
        constraint_messages=messages,
        read_summary=read_summary,
        frame_id=frame_id or "world",
    )


def write_outputs(
    analysis: Analysis,
    out: Path,
    labels: Results | None,
    plots: bool,
    force: bool,
    mcap: bool = True,
    processes: int = 1,
) -> list[Path]:
    names = ["results.json", *(["results.mcap", "foxglove_layout.json"] if mcap else [])]
    for name in names:
        if (out / name).exists() and not force:
            raise UserFacingError(f"{out / name} exists (use --force to overwrite)")
    # Everything is written into a staging folder first and moved into `out` only when all of
    # it is written: a full disk leaves the previous results whole (io/outputs.py).
    with staged_outputs(out) as staging:
        written = _write_outputs_into(analysis, staging, labels, plots, mcap, processes)
    return [out / path.name for path in written]


def _write_outputs_into(
    analysis: Analysis,
    out: Path,
    labels: Results | None,
    plots: bool,
    mcap: bool,
    processes: int,
) -> list[Path]:
    written = [out / "results.json"]
    if mcap:
        written += [out / "results.mcap", out / "foxglove_layout.json"]
    extra: list[Path] = []

    def other_outputs() -> None:
        analysis.results.metadata["detection"] = detection_metadata(analysis)
        save_results(analysis.results, written[0])
        if mcap:
            write_text_atomic(written[2], foxglove_layout_json(analysis.scene, analysis.frame_id))
        if plots:
            extra.extend(plot_outputs(analysis, out, labels))

    if mcap and processes > 1:
        # results.mcap takes longest: a forked child writes its later part meanwhile. The
        # plots take about a fifth of the file's time (analyze benchmark: 0.7 of 3.1 s), so
        # the child then takes a little more than half of it.
        write_results_mcap(analysis, written[1], other_outputs, 0.6 if plots else 0.5)
    else:
        other_outputs()
        if mcap:
            write_results_mcap(analysis, written[1])
    written += extra
    return written


def detection_metadata(analysis: Analysis) -> dict[str, Any]:
    """When the live node would confirm each phase start (results.json metadata.detection)."""
    object_pairs = [analysis.trace.pairs[int(k)] for k in analysis.layout.object_pairs]
    lag = analysis.model.smoothing_lag_s
    published = start_publications(analysis.results, analysis.trace, object_pairs, lag)
    return {
        "what": "per phase, the time (bag clock) the live node confirms each interval's start: "
        "the dated start plus the smoothing lag, for object pairs once the attachment is known; "
        "null if never",
        "smoothing_lag_s": float(lag),
        "phases": [
            {
                "a": a,
                "b": b,
                "start_published": [t if math.isfinite(t) else None for t in times],
            }
            for (a, b), times in published.items()
        ],
    }


def results_content(analysis: Analysis) -> ResultsContent:
    return ResultsContent(
        scene=analysis.scene,
        tracks=analysis.tracks,
        frame_indices=analysis.frame_indices,
        trace=analysis.trace,
        layout=analysis.layout,
        pair_observed=analysis.pair_observed,
        hand_observed=analysis.hand_observed,
        constraint_messages=analysis.constraint_messages,
        frame_id=analysis.frame_id,
    )


def write_results_mcap(
    analysis: Analysis,
    path: Path,
    meanwhile: Callable[[], None] | None = None,
    child_share: float = 0.5,
) -> None:
    """results.mcap, replacing an existing one (a file, or the folder older versions wrote);
    with `meanwhile`, written by two processes while this one runs it
    (`write_results_file_beside`)."""
    if path.exists():
        _remove_tree(path)
    if meanwhile is None:
        write_results_file(path, results_content(analysis))
    else:
        write_results_file_beside(
            path, results_content(analysis), meanwhile, child_share=child_share
        )


def plot_outputs(analysis: Analysis, out: Path, labels: Results | None) -> list[Path]:
    trace = analysis.trace
    return plot_run(
        out, analysis.scene, trace.times, trace.pairs, trace.probabilities, analysis.results, labels
    )


def _remove_tree(path: Path) -> None:
    import shutil

    shutil.rmtree(path) if path.is_dir() else path.unlink()


def summary_table(analysis: Analysis) -> str:
    span = analysis.tracks.times[-1] - analysis.tracks.times[0]
    head = f"{analysis.tracks.n_frames} frames, {span:.1f} s, {len(analysis.scene.bodies)} bodies"
    table = results_table(analysis.results, analysis.scene, float(analysis.tracks.times[0]))
    return head + "\n\n" + table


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


def is_bag(path: Path) -> bool:
    return (path / "metadata.yaml").is_file() or (
        path.is_file() and path.suffix in (".mcap", ".db3")
    )


def _stem(bag: Path) -> Path:
    return bag.with_suffix("") if bag.is_file() else bag


def batch_jobs(args: argparse.Namespace) -> list[BagJob]:
    """The bags of `--bag` (folders of bags expanded) with their scenes and labels."""
    bags: list[Path] = []
    beside: list[bool] = []
    for given in args.bag:
        if is_bag(given):
            bags.append(given)
            beside.append(False)
        elif given.is_dir():
            found = sorted(p for p in given.iterdir() if is_bag(p))
            if not found:
                raise UserFacingError(f"{given}: neither a bag nor a folder holding bags")
            bags += found
            beside += [True] * len(found)
        else:
            raise UserFacingError(f"{given}: no such bag")
    scenes = args.scene or []
    if scenes and len(scenes) not in (1, len(bags)):
        raise UserFacingError(f"{len(scenes)} --scene for {len(bags)} bags: give one, or one each")
    labels = args.labels or []
    if labels and len(labels) != len(bags):
        raise UserFacingError(f"{len(bags)} bags but {len(labels)} --labels: give one per bag")
    names = [_stem(bag).name for bag in bags]
    if len(set(names)) != len(names):
        raise UserFacingError("two bags have the same name: their results folders would clash")
    jobs = []
    single = len(bags) == 1 and not beside[0]
    for index, (bag, name) in enumerate(zip(bags, names, strict=True)):
        # Without --scene, the scene by the bag, found as `run` finds it.
        given_scene = scenes[index] if len(scenes) > 1 else scenes[0] if scenes else None
        scene = given_scene or scene_next_to(bag)
        label: Path | None = labels[index] if labels else None
        if label is None and beside[index]:
            candidate = _stem(bag).with_name(f"{name}.labels.json")
            if candidate.is_file():
                if holds_phase_labels(candidate):
                    label = candidate
                else:  # e.g. a glove bag's action labels (bags/)
                    print(
                        f"note: {candidate} holds no phase labels: {name} is analysed unscored",
                        file=sys.stderr,
                    )
        out = args.out if single else args.out / name
        jobs.append(
            BagJob(
                name,
                scene,
                bag,
                out,
                label,
                args.model,
                args.params_file,
                not args.no_plots,
                args.force,
                not args.no_mcap,
                processes_per_bag(
                    args.processes, 1 if single else args.workers, bool(args.scheduler)
                ),
                args.decoder,
                args.allow_damaged,
            )
        )
    return jobs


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


def _check_times(labels: Results | None, analysis: Analysis, job: BagJob) -> None:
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
        _check_times(labels, analysis, job)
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


def run_batch(args: argparse.Namespace, jobs: list[BagJob]) -> int:
    """Analyse every job in worker processes (or on a Dask cluster), with progress."""
    import json
    from concurrent.futures import Executor, ProcessPoolExecutor, as_completed

    if args.workers < 1:
        raise UserFacingError("--workers must be >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    client = None
    executor: Executor
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise UserFacingError(
                "--scheduler needs Dask distributed (pip install 'interaction_segmenter[cluster]')"
            ) from None
        try:
            client = Client(args.scheduler, timeout=10)
        except OSError as error:
            raise UserFacingError(f"--scheduler {args.scheduler}: {error}") from None
        executor = client.get_executor()
    else:
        executor = ProcessPoolExecutor(max_workers=args.workers)
    summaries: dict[str, BagSummary] = {}
    try:
        futures = [executor.submit(analyze_job, job) for job in jobs]
        with tqdm(
            total=len(jobs), desc="analyze", unit="bag", file=sys.stderr, disable=None
        ) as bar:
            for future in as_completed(futures):
                summary = future.result()
                summaries[summary.name] = summary
                bar.set_postfix_str(summary.name)
                bar.update(1)
    finally:
        executor.shutdown()
        if client is not None:
            client.close()
    ordered = [summaries[job.name] for job in jobs]
    table = batch_table(ordered)
    print("\n".join(table))
    write_text_atomic(args.out / "summary.txt", "\n".join(table) + "\n")
    write_text_atomic(
        args.out / "summary.json",
        json.dumps([dataclasses.asdict(row) for row in ordered], indent=1) + "\n",
    )
    print(f"wrote {args.out / 'summary.txt'} and one results folder per bag")
    return 2 if any(row.error for row in ordered) else 0


def check_out(out: Path, force: bool) -> None:
    """Before any work: `out` can hold the results (not a file, writable), and results
    already there are only replaced with --force."""
    check_output_dir(out, force=True)
    for name in ("results.json", "results.mcap", "foxglove_layout.json", "summary.txt"):
        if (out / name).exists() and not force:
            raise UserFacingError(f"{out / name} exists (use --force to overwrite)")


def run(args: argparse.Namespace) -> int:
    check_out(args.out, args.force)
    jobs = batch_jobs(args)
    if args.split_on_time_jump:
        return run_segments(args, jobs)
    if len(jobs) > 1 or args.scheduler or jobs[0].out != args.out:
        return run_batch(args, jobs)
    job = jobs[0]
    labels = checked_labels(job)
    stages = ["reading the bag", "phases and constraints", "writing results"]
    with tqdm(total=len(stages), desc="analyze", unit="step", file=sys.stderr, disable=None) as bar:

        def progress(label: str) -> None:
            # analyze_tracks reports its stages too: they only rename the current step.
            if label in stages[1:]:
                bar.update(1)
            bar.set_postfix_str(label)

        analysis = analyze_bag(
            job.scene,
            job.bag,
            job.model,
            job.params_file,
            progress,
            job.processes,
            decoder=job.decoder,
            allow_damaged=job.allow_damaged,
        )
        _check_times(labels, analysis, job)
        progress("writing results")
        written = write_outputs(
            analysis, args.out, labels, not args.no_plots, args.force, job.mcap, job.processes
        )
        bar.update(1)
    print(analysis.read_summary)
    print(summary_table(analysis))
    if labels is not None:
        times = analysis.tracks.times
        span = (float(times[0]), float(times[-1]) - analysis.model.smoothing_lag_s)
        print(
            "scoring: transitions matched by the block rule alone (Baisero et al.); the "
            f"batch summary and `evaluate` match them at most {MAX_OFFSET_S:g} s apart"
        )
        print(evaluation_report(analysis.results, labels, analysis.scene, span))
    object_pairs = [analysis.trace.pairs[int(k)] for k in analysis.layout.object_pairs]
    print()
    print(
        "\n".join(
            detection_latency_lines(
                analysis.results, analysis.trace, object_pairs, analysis.model.smoothing_lag_s
            )
        )
    )
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def run_segments(args: argparse.Namespace, jobs: list[Any]) -> int:
    """--split-on-time-jump: each bag's segments analysed on their own, OUT/segment_K/."""
    if len(jobs) != 1:
        raise UserFacingError("--split-on-time-jump takes one --bag")
    job = jobs[0]
    labels = checked_labels(job)
    analyses = analyze_segments(
        job.scene,
        job.bag,
        job.model,
        job.params_file,
        job.processes,
        decoder=job.decoder,
        allow_damaged=job.allow_damaged,
    )
    print(analyses[0].read_summary)
    for index, analysis in enumerate(analyses):
        out = args.out / f"segment_{index}"
        check_out(out, args.force)
        segment_labels = labels if labels is not None and len(analyses) == 1 else None
        written = write_outputs(
            analysis, out, segment_labels, not args.no_plots, args.force, job.mcap, job.processes
        )
        times = analysis.tracks.times
        print(f"segment {index}: {times[0]:.3f} to {times[-1]:.3f} s")
        print(summary_table(analysis))
        print("wrote " + ", ".join(str(p) for p in written))
    if labels is not None and len(analyses) > 1:
        print("labels are not scored per segment (their times span the whole recording)")
    return 0
