"""`interaction-segmenter analyze`: the live pipeline on a recorded bag, as fast as it can.

Writes into DIR:
  results.json   phases (hand-object, finger-object, object-object), constraints, assembly order
  results.mcap   the interaction node's output topics (see io/results_bag.py)
  phases.png     per finger-object pair the phase probability; hand phases (vs labels)
  assembly.png   object-object phases, assembly order and constraints
and prints a summary table. Settings come from the same params file as the live node
(config/interaction_node.yaml by default), so both give the same phases and constraints.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.params import load_params_file
from interaction_segmenter.common.types import PoseTracks, Results, Scene
from interaction_segmenter.io.bag_reader import read_tracks
from interaction_segmenter.io.labels import load_results, save_results
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases.analysis import PhaseTrace, analyze_tracks
from interaction_segmenter.phases.constraint_messages import constraint_array_bytes
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.messages import (
    PhaseArrayEncoder,
    hand_pair_specs,
    hand_pairs_observed,
    pair_specs,
)
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.plots import plot_run
from interaction_segmenter.phases.reporting import evaluation_report, results_table
from interaction_segmenter.phases.results_bag import write_results_bag
from interaction_segmenter.phases.settings import (
    NODE_NAME,
    PARAMETERS,
    frame_clock,
    prepare_model,
)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", required=True, type=Path, help="scene YAML of the recording")
    parser.add_argument("--bag", required=True, type=Path, help="rosbag2 folder or .mcap / .db3")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--model", type=Path, help="CRF model JSON (default: shipped model)")
    parser.add_argument("--labels", type=Path, help="labels JSON: plot and score against it")
    parser.add_argument(
        "--params-file",
        type=Path,
        default=None,
        help="interaction node parameters (default: config/interaction_node.yaml)",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip phases.png, assembly.png")
    parser.add_argument("--force", action="store_true", help="overwrite results in --out")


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
) -> Analysis:
    settings = node_settings(params_file)
    scene = load_scene(scene_path)
    model = prepare_model(model_path, settings)
    step = progress or (lambda label: None)

    step("reading the bag")
    tracks, report = read_tracks(
        bag,
        scene,
        stamps=settings["stamp_source"],
        clock=frame_clock(scene, settings),
        max_stamp_jump_s=settings["max_stamp_jump"],
        expected_frame_id=settings["expected_frame_id"],
    )
    if tracks.n_frames == 0:
        raise UserFacingError(f"{bag}: no frame could be formed from the scene's pose topics")
    step("phases and constraints")
    results, trace = analyze_tracks(
        tracks, scene, model, constraint_period_s=settings["constraint_period"]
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
        read_summary=report.summary(),
    )


def write_outputs(
    analysis: Analysis, out: Path, labels: Results | None, plots: bool, force: bool
) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "results.json", out / "results.mcap"]
    for path in written:
        if path.exists() and not force:
            raise UserFacingError(f"{path} exists (use --force to overwrite)")
    save_results(analysis.results, written[0])
    if written[1].exists():
        _remove_tree(written[1])
    trace, layout = analysis.trace, analysis.layout
    write_results_bag(
        written[1],
        analysis.frame_indices,
        analysis.tracks.times,
        (
            PhaseArrayEncoder(pair_specs(layout)),
            trace.states,
            trace.probabilities,
            analysis.pair_observed,
        ),
        (
            PhaseArrayEncoder(hand_pair_specs(layout)),
            trace.hand_states,
            trace.hand_probabilities,
            analysis.hand_observed,
        ),
        analysis.constraint_messages,
    )
    if plots:
        written += plot_outputs(analysis, out, labels)
    return written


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
    return head + "\n\n" + results_table(analysis.results, analysis.scene)


def run(args: argparse.Namespace) -> int:
    labels = load_results(args.labels) if args.labels else None
    stages = ["reading the bag", "phases and constraints", "writing results"]
    with tqdm(total=len(stages), desc="analyze", unit="step", file=sys.stderr) as bar:

        def progress(label: str) -> None:
            if bar.n or label != stages[0]:
                bar.update(1)
            bar.set_postfix_str(label)

        analysis = analyze_bag(args.scene, args.bag, args.model, args.params_file, progress)
        progress("writing results")
        written = write_outputs(analysis, args.out, labels, not args.no_plots, args.force)
        bar.update(1)
    print(analysis.read_summary)
    print(summary_table(analysis))
    if labels is not None:
        times = analysis.tracks.times
        span = (float(times[0]), float(times[-1]) - analysis.model.smoothing_lag_s)
        print(evaluation_report(analysis.results, labels, analysis.scene, span))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
