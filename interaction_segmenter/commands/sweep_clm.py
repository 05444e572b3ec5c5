"""`interaction-segmenter sweep-clm`: the paper's experiments on simulated glove sequences.

    interaction-segmenter sweep-clm --out DIR [--runs R] [--ks 100,160,220,280 | --full-grid]
        [--lambdas 10] [--train-style person_a] [--new-style person_b] [--same-data]
        [--held-out] [--training-sizes 1,2,3,4,5] [--jobs J]

Run r trains on a ``--train-style`` sequence (seed 1000 + r) and scores a ``--new-style``
sequence (seed 2000 + r); k-means and the FFNN are seeded with r. ``--same-data``: the paper's
protocol, every run on the same two sequences (seeds 1000 and 2000), only the seeds of k-means
and the FFNN differ. ``--held-out`` adds ``DIR/heldout.md``: every glove style on seeds no
default was chosen on, CLM against FFNN in each run (`actions.heldout`); ``--training-sizes``
adds ``DIR/training_sizes.md``: accuracy on new people against the number of training
sequences. Writes ``DIR/sweep.json`` (every point and
table row), ``DIR/fig5.png`` (accuracy over lambda between its bounds, one line per K, binary
and continuous: the paper's Fig. 5) and ``DIR/tables.md`` (Tables I/II: training and new
sequence, binary CLM, continuous CLM, FFNN; mean and standard deviation over the runs). The
paper's grid is ``--full-grid --runs 30`` (K = 100..280 step 20); the default is small enough
for a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from dataclasses import asdict
from functools import partial
from pathlib import Path

import numpy as np
from tqdm import tqdm

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.features import ActionFeatures, compute_features
from interaction_segmenter.actions.heldout import (
    ABLATIONS,
    TRAINING_PEOPLE,
    SizeScore,
    StyleScore,
    heldout_run,
    heldout_table,
    sizes_table,
    training_size_run,
)
from interaction_segmenter.actions.sweep import SweepPoint, TableRow, sweep_run, table_run
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.io.outputs import atomic_path, check_output_dir, write_text_atomic
from interaction_segmenter.sim.glove import GLOVE_STYLES, HAND, JOINT_STATE_TOPIC, simulate_glove


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--force", action="store_true", help="write into a non-empty --out")
    parser.add_argument("--runs", type=int, default=3, help="runs (seeds); the paper: 30")
    parser.add_argument("--ks", default="100,160,220,280", help="prototype counts K, comma list")
    parser.add_argument("--full-grid", action="store_true", help="K = 100..280 step 20")
    parser.add_argument("--lambdas", type=int, default=10, help="lambdas between the bounds")
    parser.add_argument("--train-style", default="person_a", choices=sorted(GLOVE_STYLES))
    parser.add_argument("--new-style", default="person_b", choices=sorted(GLOVE_STYLES))
    parser.add_argument(
        "--same-data", action="store_true", help="every run on the same sequences (the paper)"
    )
    parser.add_argument("--held-out", action="store_true", help="also every glove style")
    parser.add_argument(
        "--ablations", type=int, default=0, help="held-out: the first N runs also ablated"
    )
    parser.add_argument(
        "--ablation-names",
        default="",
        help="held-out ablations: only these (comma list of the table's column names)",
    )
    parser.add_argument(
        "--training-sizes", default="", help="also train on 1..5 sequences, e.g. 1,2,3,4,5"
    )
    parser.add_argument("--no-sweep", action="store_true", help="skip the K x lambda grid")
    parser.add_argument("--no-table", action="store_true", help="skip Tables I/II")
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel processes")


def _labelled(seed: int, style: str) -> tuple[ActionFeatures, list[str]]:
    sim = simulate_glove(seed, GLOVE_STYLES[style])
    joints = sim.streams[JOINT_STATE_TOPIC]
    objects = [b for b in sim.scene.objects if b != HAND]
    bodies = [HAND, *objects]
    features = compute_features(
        joints.stamps,
        joints.values,
        [sim.samples[b].stamps for b in bodies],
        [sim.samples[b].positions for b in bodies],
        objects,
    )
    return features, list(sim.frame_labels)


def run(args: argparse.Namespace) -> int:
    try:
        ks = list(range(100, 281, 20)) if args.full_grid else [int(k) for k in args.ks.split(",")]
    except ValueError as error:
        raise UserFacingError(f"--ks: not a comma list of integers: {args.ks}") from error
    unknown = {n.strip() for n in args.ablation_names.split(",") if n.strip()} - set(ABLATIONS)
    if unknown:
        raise UserFacingError(
            f"--ablation-names: unknown {sorted(unknown)}; known {list(ABLATIONS)}"
        )
    if args.runs < 1 or args.lambdas < 1 or min(ks) < 2:
        raise UserFacingError("--runs and --lambdas must be >= 1 and every K >= 2")
    try:
        sizes = [int(n) for n in args.training_sizes.split(",")] if args.training_sizes else []
    except ValueError as error:
        raise UserFacingError(
            f"--training-sizes: not a comma list: {args.training_sizes}"
        ) from error
    if any(not 1 <= n <= len(TRAINING_PEOPLE) for n in sizes) or args.jobs < 1:
        raise UserFacingError(
            f"--training-sizes must lie in 1..{len(TRAINING_PEOPLE)} and --jobs be >= 1"
        )
    check_output_dir(args.out, args.force)
    settings = clm.ClmSettings()
    points: list[SweepPoint] = []
    rows: list[TableRow] = []
    held: list[StyleScore] = []
    size_scores: list[SizeScore] = []
    job = partial(_one_run, args=args, ks=ks, sizes=sizes, settings=settings)
    with ProcessPoolExecutor(args.jobs) if args.jobs > 1 else nullcontext() as pool:
        mapped = pool.map(job, range(args.runs)) if pool else map(job, range(args.runs))
        for run_points, row, run_held, run_sizes in tqdm(
            mapped, total=args.runs, desc="runs", unit="run"
        ):
            points += run_points
            rows += [row] if row else []
            held += run_held
            size_scores += run_sizes
    args.out.mkdir(parents=True, exist_ok=True)
    command = (
        f"interaction-segmenter sweep-clm --out {args.out} --runs {args.runs} "
        + ("--full-grid" if args.full_grid else f"--ks {args.ks}")
        + f" --lambdas {args.lambdas} --train-style {args.train_style} "
        f"--new-style {args.new_style}"
        + (" --same-data" if args.same_data else "")
        + (" --held-out" if args.held_out else "")
        + (f" --ablations {args.ablations}" if args.ablations else "")
        + (f' --ablation-names "{args.ablation_names}"' if args.ablation_names else "")
        + (f" --training-sizes {args.training_sizes}" if sizes else "")
        + (" --no-sweep" if args.no_sweep else "")
        + (" --no-table" if args.no_table else "")
    )
    if held:
        write_text_atomic(args.out / "heldout.md", heldout_table(held, command))
        print(heldout_table(held, command))
    if size_scores:
        write_text_atomic(args.out / "training_sizes.md", sizes_table(size_scores, command))
        print(sizes_table(size_scores, command))
    write_text_atomic(
        args.out / "sweep.json",
        json.dumps(
            {
                "command": command,
                "points": [asdict(p) for p in points],
                "tables": [asdict(t) for t in rows],
                "held_out": [asdict(h) for h in held],
                "training_sizes": [asdict(s) for s in size_scores],
            },
            indent=1,
        )
        + "\n",
    )
    if points:
        _plot(points, ks, args.out / "fig5.png")
    if rows:
        text = _tables(rows, command, settings)
        write_text_atomic(args.out / "tables.md", text)
        print(text)
    print(f"wrote {args.out}/sweep.json and the tables")
    return 0


def _one_run(
    r: int, args: argparse.Namespace, ks: list[int], sizes: list[int], settings: clm.ClmSettings
) -> tuple[list[SweepPoint], TableRow | None, list[StyleScore], list[SizeScore]]:
    train = _labelled(1000 + (0 if args.same_data else r), args.train_style)
    new = _labelled(2000 + (0 if args.same_data else r), args.new_style)
    points = [] if args.no_sweep else sweep_run(r, train, new, ks, args.lambdas, settings)
    row = None if args.no_table else table_run(r, train, new, settings)
    held = (
        heldout_run(
            r,
            _labelled,
            settings,
            ablations=r < args.ablations,
            ablation_names=[n.strip() for n in args.ablation_names.split(",") if n.strip()] or None,
        )
        if args.held_out
        else []
    )
    size_scores = training_size_run(r, _labelled, settings, sizes) if sizes else []
    return points, row, held, size_scores


def _tables(rows: list[TableRow], command: str, settings: clm.ClmSettings) -> str:
    def cell(values: list[float]) -> str:
        return f"{np.mean(values):.3f} ± {np.std(values):.3f}"

    lines = [
        f"Made by `{command}` (K = {settings.prototypes}, lambda {settings.lam_position:.0%} "
        f"of the way between its bounds, per-sequence units {settings.per_sequence}, anchor "
        f"weight {settings.anchor_weight}; accuracy after the optimal label permutation; mean ± "
        f"standard deviation over {len(rows)} runs; worst run in brackets).",
        "",
        "| method | training sequence (Table I) | new sequence (Table II) | paper, real data "
        "(I / II) |",
        "|---|---|---|---|",
    ]
    for name, key, paper in (
        ("CLM, binary interactions {+1, -1}", "clm_binary", ""),
        ("CLM, binary interactions {1, 0} (the paper's)", "clm_binary01", ""),
        ("CLM, continuous interactions", "clm_continuous", "0.840 / 0.801 (CLM)"),
        ("CLM, continuous, plain (global units, no anchors)", "clm_plain", ""),
        ("FFNN, ours (mini-batches, stopped on the training loss)", "ffnn", ""),
        ("FFNN, the paper's (10 000 episodes of one frame)", "ffnn_paper", "0.563 / 0.457"),
        (
            "CLM, continuous, 1 surplus layer, layer names (not a permutation)",
            "clm_surplus_named",
            "",
        ),
    ):
        train = [getattr(r, key)[0] for r in rows]
        new = [getattr(r, key)[1] for r in rows]
        lines.append(f"| {name} | {cell(train)} | {cell(new)} [{min(new):.3f}] | {paper} |")
    return "\n".join(lines) + "\n"


def _plot(points: list[SweepPoint], ks: list[int], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    cmap = plt.get_cmap("viridis")
    for ax, kind in zip(axes, ("binary", "continuous"), strict=True):
        for i, k in enumerate(ks):
            chosen = [p for p in points if p.k == k and p.kind == kind]
            positions = sorted({p.lam_position for p in chosen})
            new = [
                np.mean([p.new_accuracy for p in chosen if p.lam_position == x]) for x in positions
            ]
            train = [
                np.mean([p.train_accuracy for p in chosen if p.lam_position == x])
                for x in positions
            ]
            colour = cmap(i / max(1, len(ks) - 1))
            ax.plot(positions, new, "-o", ms=3, color=colour, label=f"K = {k}")
            ax.plot(positions, train, ":", color=colour)
        ax.set_title(f"{kind} interactions")
        ax.set_xlabel("lambda: position between its lower (0) and upper (1) bound")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("accuracy (solid: new sequence, dotted: training)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=90, format="png")
    plt.close(fig)
