"""The offline pipeline of `interaction-segmenter analyze`: one bag read, analysed and written.

`analyze_bag` (or `analyze_segments` for a bag whose stamps jump) gives an `Analysis`, everything
the run produced; `write_outputs` writes results.json, results.mcap, the Foxglove layout and the
plots into a folder, all or nothing. `commands/analyze.py` is the command line around it and
`phases/batch.py` the per-bag jobs of a batch; tests and the demo use these functions directly.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.frames import tracks_from_samples
from interaction_segmenter.common.params import load_params_file
from interaction_segmenter.common.types import PoseTracks, Results, Scene
from interaction_segmenter.io.bag_reader import read_segments, read_tracks
from interaction_segmenter.io.labels import results_metadata, save_results
from interaction_segmenter.io.outputs import staged_outputs, write_text_atomic
from interaction_segmenter.io.scene import load_scene_for_phases
from interaction_segmenter.phases.analysis import PhaseTrace, analyze_tracks
from interaction_segmenter.phases.constraint_messages import constraint_array_bytes
from interaction_segmenter.phases.foxglove_layout import foxglove_layout_json
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.messages import hand_pairs_observed
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.plots import plot_run
from interaction_segmenter.phases.reporting import results_table, start_publications
from interaction_segmenter.phases.results_bag import (
    ResultsContent,
    write_results_file,
    write_results_file_beside,
)
from interaction_segmenter.phases.settings import (
    NODE_NAME,
    PARAMETERS,
    decoder_preset,
    frame_clock,
    prepare_model,
)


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
    shutil.rmtree(path) if path.is_dir() else path.unlink()


def summary_table(analysis: Analysis) -> str:
    span = analysis.tracks.times[-1] - analysis.tracks.times[0]
    head = f"{analysis.tracks.n_frames} frames, {span:.1f} s, {len(analysis.scene.bodies)} bodies"
    table = results_table(analysis.results, analysis.scene, float(analysis.tracks.times[0]))
    return head + "\n\n" + table
