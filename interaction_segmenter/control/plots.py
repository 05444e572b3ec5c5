"""Figures of a learned controller, like the method's own: aligned data with variance envelopes
per reference frame, the criteria, the reference-frame and mode choice with the segmentation
points, and the stiffness profile per axis. Matplotlib, Agg backend."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from interaction_segmenter.control.learn import Learned
from interaction_segmenter.control.parameters import AXES, VARIABLE_INDEX
from interaction_segmenter.control.segmentation import ALL_AXES
from interaction_segmenter.io.outputs import atomic_path

MODE_COLOURS = {"position": "tab:blue", "force": "tab:red", "velocity": "tab:green"}


def _save(figure: Figure, path: Path) -> Path:
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=90, format="png")
    plt.close(figure)
    return path


def _boundaries(axes: Axes, learned: Learned) -> None:
    for b in learned.segmentation.boundaries:
        axes.axvline(b, color="k", lw=0.8, ls="--", alpha=0.7)


def plot_aligned(learned: Learned, path: Path) -> Path:
    """Per reference frame (column) and variable (row): mean and +-1 std across the aligned
    demonstrations."""
    rows = [f"P{a}" for a in AXES] + [f"F{a}" for a in AXES]
    t = learned.times - learned.times[0]
    figure, grid = plt.subplots(
        len(rows),
        len(learned.references),
        figsize=(3.2 * len(learned.references), 10),
        sharex=True,
        squeeze=False,
    )
    for r, reference in enumerate(learned.references):
        for v, name in enumerate(rows):
            axes = grid[v, r]
            values = learned.aligned[:, :, r, VARIABLE_INDEX[name]]
            mean, std = values.mean(axis=0), values.std(axis=0)
            axes.plot(t, values.T, color="0.75", lw=0.5)
            axes.plot(t, mean, color="tab:blue", lw=1.2)
            axes.fill_between(t, mean - std, mean + std, color="tab:blue", alpha=0.25)
            for b in learned.segmentation.boundaries:
                axes.axvline(b - learned.times[0], color="k", lw=0.8, ls="--", alpha=0.7)
            if v == 0:
                axes.set_title(f"frame: {reference}")
            if r == 0:
                axes.set_ylabel(f"{name} [{'m' if name[0] == 'P' else 'N'}]")
    for axes in grid[-1]:
        axes.set_xlabel("aligned time [s]")
    return _save(figure, path)


def plot_criteria(learned: Learned, path: Path) -> Path:
    """C = Var*_win - Var*_trial of position and force per axis, one line per reference."""
    t = learned.times
    figure, grid = plt.subplots(3, 2, figsize=(11, 7.5), sharex=True, sharey=True)
    for a, axis in enumerate(AXES):
        for col, letter in enumerate("PF"):
            axes = grid[a, col]
            for r, reference in enumerate(learned.references):
                axes.plot(
                    t,
                    learned.criterion.criterion[:, r, VARIABLE_INDEX[letter + axis]],
                    lw=1.0,
                    label=reference,
                )
            _boundaries(axes, learned)
            axes.set_title(f"C({letter}{axis})")
            axes.axhline(0.0, color="0.6", lw=0.5)
    grid[0, 0].legend(fontsize=7, loc="lower left")
    for axes in grid[-1]:
        axes.set_xlabel("aligned time [s]")
    return _save(figure, path)


def plot_choice(learned: Learned, path: Path) -> Path:
    """Reference frame per time, variable of interest per axis, psi1 / psi2 and theta."""
    seg = learned.segmentation
    t = learned.times
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(11, 5), sharex=True)
    top.step(t, seg.reference_index, where="post", color="tab:purple")
    top.set_yticks(range(len(learned.references)), learned.references)
    top.set_title("reference frame (after the w1 majority); psi1 (purple ticks)")
    for p in seg.psi1:
        top.axvline(p, color="tab:purple", lw=1.5, alpha=0.6)
    labelled: set[str] = set()  # each mode in the legend once, on whichever axis has it
    for a, axis in enumerate(AXES):
        modes = np.asarray(seg.modes[axis])
        for mode, colour in MODE_COLOURS.items():
            on = modes == mode
            if on.any():
                bottom.fill_between(
                    t,
                    a - 0.4,
                    a + 0.4,
                    where=on,
                    color=colour,
                    step="post",
                    label=None if mode in labelled else mode,
                )
                labelled.add(mode)
    for p in seg.psi2:
        bottom.plot([p], [-0.7], marker="^", color="k")
    bottom.set_yticks(range(3), list(AXES))
    bottom.set_title("variable of interest per axis (after the w2 majority); psi2 (triangles)")
    bottom.legend(fontsize=7, loc="upper right")
    for axes in (top, bottom):
        _boundaries(axes, learned)
    bottom.set_xlabel("aligned time [s]; dashed: segmentation points theta")
    return _save(figure, path)


def plot_stiffness(learned: Learned, path: Path) -> Path:
    t = learned.times
    figure, (trans, rot) = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True)
    for i, axis in enumerate(ALL_AXES):
        axes = trans if i < 3 else rot
        line = axes.plot(t, learned.stiffness[:, i], lw=0.8, alpha=0.6)[0]
        for s in learned.segmentation.segments:
            axes.plot(
                [s.t_start, s.t_end],
                [s.stiffness[axis]] * 2,
                color=line.get_color(),
                lw=2.2,
                label=axis if s is learned.segmentation.segments[0] else None,
            )
    trans.set_ylabel("N/m")
    rot.set_ylabel("Nm/rad")
    trans.set_title("stiffness profile (thin) and per segment (thick), Kd = Kb * lambda*")
    for axes in (trans, rot):
        _boundaries(axes, learned)
        axes.legend(fontsize=7, ncol=3)
    rot.set_xlabel("aligned time [s]")
    return _save(figure, path)


def plot_all(learned: Learned, out_dir: Path) -> list[Path]:
    return [
        plot_aligned(learned, out_dir / "aligned.png"),
        plot_criteria(learned, out_dir / "criteria.png"),
        plot_choice(learned, out_dir / "segmentation.png"),
        plot_stiffness(learned, out_dir / "stiffness.png"),
    ]
