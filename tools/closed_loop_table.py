"""Closed-loop grating table (docs/control.md, issue 22 must-show 2).

    .venv/bin/python tools/closed_loop_table.py [--tasks 20] [--task-seed 5000] \\
        [--learn-seed 31] [--demos 6] [--plot docs/images/closed_loop.png]

Learns a controller (learn, SEDS reaches, reference path: as learn-controller does) from
`--demos` simulated kinesthetic grating demonstrations (seed `--learn-seed`), then runs it and
the two fixed controllers (`control.closed_loop`) on `--tasks` task instances drawn with seeds
task-seed, task-seed + 1, ... (grater and bowl pose, vegetable length, start: none of them a
demonstration learned from). Prints the table and, per task, each controller's outcome.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))  # the learning set-up lives with the tests

import numpy as np  # noqa: E402
from support.grating_controller import learned_grating_controller  # noqa: E402

from interaction_segmenter.control.closed_loop import (  # noqa: E402
    BAND,
    CONTROLLERS,
    GRATE_MIN_N,
    NOMINAL_LENGTH_M,
    Outcome,
    Run,
    run_episode,
    score,
    stroke_distance,
)
from interaction_segmenter.control.model_file import ControllerModel  # noqa: E402
from interaction_segmenter.sim.closed_loop import draw_task  # noqa: E402
from interaction_segmenter.sim.kinesthetic import PLACEMENT  # noqa: E402


def evaluate(
    model: ControllerModel, force_n: float, task_seeds: list[int]
) -> tuple[dict[str, list[Outcome]], dict[str, Run]]:
    required = stroke_distance(model)
    band = (BAND[0] * force_n, BAND[1] * force_n)
    outcomes: dict[str, list[Outcome]] = {c: [] for c in CONTROLLERS}
    first: dict[str, Run] = {}
    for seed in task_seeds:
        task = draw_task(
            np.random.default_rng(seed),
            np.asarray(PLACEMENT["grater"]),
            np.asarray(PLACEMENT["bowl"]),
            NOMINAL_LENGTH_M,
        )
        line = [f"task {seed}: length {task.vegetable_length * 100:.1f} cm"]
        for controller in CONTROLLERS:
            run = run_episode(model, task, controller, seed=seed)
            outcome = score(run, required, band, GRATE_MIN_N)
            outcomes[controller].append(outcome)
            first.setdefault(controller, run)
            line.append(
                f"{controller} {'ok' if outcome.success else 'FAIL'} "
                f"{outcome.grated_m:.2f} m peak {outcome.peak_force_n:.1f} N "
                f"band {outcome.in_band:.2f}"
            )
        print("; ".join(line), flush=True)
    return outcomes, first


def table(outcomes: dict[str, list[Outcome]], required: float, band: tuple[float, float]) -> str:
    rows = [
        "| controller | success | grated length, m (mean, min) | peak normal force, N "
        "(median, max) | time in band (mean) |",
        "|---|---|---|---|---|",
    ]
    for controller, found in outcomes.items():
        grated = np.array([o.grated_m for o in found])
        peak = np.array([o.peak_force_n for o in found])
        band_share = np.array([o.in_band for o in found])
        wins = sum(o.success for o in found)
        rows.append(
            f"| {controller} | {wins}/{len(found)} ({100 * wins / len(found):.0f} %) | "
            f"{grated.mean():.2f}, {grated.min():.2f} | {np.median(peak):.1f}, {peak.max():.1f} "
            f"| {band_share.mean():.2f} |"
        )
    rows.append("")
    rows.append(
        f"required: grated >= {0.8 * required:.2f} m (80 % of the demonstrated "
        f"{required:.2f} m), band {band[0]:.1f}-{band[1]:.1f} N"
    )
    return "\n".join(rows)


def plot(first: dict[str, Run], band: tuple[float, float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for controller, run in first.items():
        axes[0].plot(run.times, run.normal_force, label=controller, linewidth=1)
        axes[1].plot(run.times, run.grated, label=controller)
    axes[0].axhspan(*band, color="0.9", label="band")
    axes[0].set_ylabel("normal force (N)")
    axes[1].set_ylabel("grated (m)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(loc="upper right")
    axes[0].set_title("closed loop, first held-out task: one run per controller")
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=20)
    parser.add_argument("--task-seed", type=int, default=5000)
    parser.add_argument("--learn-seed", type=int, default=31)
    parser.add_argument("--demos", type=int, default=6)
    parser.add_argument("--plot", type=Path, default=None)
    args = parser.parse_args()
    started = time.perf_counter()
    model, force_n = learned_grating_controller(args.learn_seed, args.demos)
    seeds = list(range(args.task_seed, args.task_seed + args.tasks))
    outcomes, first = evaluate(model, force_n, seeds)
    band = (BAND[0] * force_n, BAND[1] * force_n)
    print(table(outcomes, stroke_distance(model), band))
    if args.plot is not None:
        plot(first, band, args.plot)
    print(f"{time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
