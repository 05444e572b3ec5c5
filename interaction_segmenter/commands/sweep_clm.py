"""`interaction-segmenter sweep-clm`: the paper's experiments on simulated glove sequences.

    interaction-segmenter sweep-clm --out DIR [--runs R] [--ks 100,160,220,280 | --full-grid]
        [--lambdas 10] [--train-style person_a] [--new-style person_b]

Run r trains on a ``--train-style`` sequence (seed 1000 + r) and scores a ``--new-style``
sequence (seed 2000 + r); k-means is seeded with r. Writes ``DIR/sweep.json`` (every point and
table row), ``DIR/fig5.png`` (accuracy over lambda between its bounds, one line per K, binary
and continuous: the paper's Fig. 5) and ``DIR/tables.md`` (Tables I/II: training and new
sequence, binary CLM, continuous CLM, FFNN; mean and standard deviation over the runs). The
paper's grid is ``--full-grid --runs 30`` (K = 100..280 step 20); the default is small enough
for a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.features import ActionFeatures, compute_features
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
    if args.runs < 1 or args.lambdas < 1 or min(ks) < 2:
        raise UserFacingError("--runs and --lambdas must be >= 1 and every K >= 2")
    check_output_dir(args.out, args.force)
    settings = clm.ClmSettings()
    points: list[SweepPoint] = []
    rows: list[TableRow] = []
    for r in tqdm(range(args.runs), desc="runs", unit="run"):
        train = _labelled(1000 + r, args.train_style)
        new = _labelled(2000 + r, args.new_style)
        points += sweep_run(r, train, new, ks, args.lambdas, settings)
        rows.append(table_run(r, train, new, settings))
    args.out.mkdir(parents=True, exist_ok=True)
    command = (
        f"interaction-segmenter sweep-clm --out {args.out} --runs {args.runs} "
        + ("--full-grid" if args.full_grid else f"--ks {args.ks}")
        + f" --lambdas {args.lambdas} --train-style {args.train_style} "
        f"--new-style {args.new_style}"
    )
    write_text_atomic(
        args.out / "sweep.json",
        json.dumps(
            {
                "command": command,
                "points": [asdict(p) for p in points],
                "tables": [asdict(t) for t in rows],
            },
            indent=1,
        )
        + "\n",
    )
    _plot(points, ks, args.out / "fig5.png")
    text = _tables(rows, command, settings)
    write_text_atomic(args.out / "tables.md", text)
    print(text)
    print(f"wrote {args.out}/sweep.json, fig5.png, tables.md")
    return 0


def _tables(rows: list[TableRow], command: str, settings: clm.ClmSettings) -> str:
    def cell(values: list[float]) -> str:
        return f"{np.mean(values):.3f} ± {np.std(values):.3f}"

    lines = [
        f"Made by `{command}` (K = {settings.prototypes}, lambda {settings.lam_position:.0%} "
        f"of the way between its bounds; accuracy after the optimal label permutation; mean ± "
        f"standard deviation over {len(rows)} runs).",
        "",
        "| method | training sequence (Table I) | new sequence (Table II) |",
        "|---|---|---|",
    ]
    for name, key in (
        ("CLM, binary interactions", "clm_binary"),
        ("CLM, continuous interactions", "clm_continuous"),
        ("FFNN (9 hidden, lr 0.2, decay 0.005)", "ffnn"),
        ("CLM, continuous, 1 surplus layer, layer names (not a permutation)", "clm_surplus_named"),
    ):
        train = [getattr(r, key)[0] for r in rows]
        new = [getattr(r, key)[1] for r in rows]
        lines.append(f"| {name} | {cell(train)} | {cell(new)} |")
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
