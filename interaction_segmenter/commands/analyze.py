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
import sys
from pathlib import Path
from typing import Any

from tqdm import tqdm

from interaction_segmenter.commands.arguments import add_allow_damaged
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.io.labels import holds_phase_labels
from interaction_segmenter.io.outputs import check_output_dir, write_text_atomic
from interaction_segmenter.io.scene import scene_next_to
from interaction_segmenter.phases.batch import (
    MAX_OFFSET_S,
    BagJob,
    BagSummary,
    analyze_job,
    batch_table,
    check_times,
    checked_labels,
    processes_per_bag,
)
from interaction_segmenter.phases.pipeline import (
    analyze_bag,
    analyze_segments,
    summary_table,
    write_outputs,
)
from interaction_segmenter.phases.reporting import detection_latency_lines, evaluation_report
from interaction_segmenter.phases.settings import DECODER_PRESETS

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
        check_times(labels, analysis, job)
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
