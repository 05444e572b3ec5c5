"""Quick-look plots of simulated demonstrations: trajectories and ground truth (PNG, Agg)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import pair_name

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from interaction_segmenter.common.types import PairPhases
    from interaction_segmenter.sim.assembly import SimulatedAssembly
    from interaction_segmenter.sim.glove import SimulatedGlove
    from interaction_segmenter.sim.kinesthetic import SimulatedKinesthetic


def _save(figure: Figure, path: str | Path) -> Path:
    path = Path(path)
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _phase_chart(axes: Axes, phases: list[PairPhases], end: float) -> None:
    """One row per pair, a bar per interval."""
    colors = plt.get_cmap("tab10")
    for row, phase in enumerate(phases):
        spans = [(t0, max(t1 - t0, 1e-3)) for t0, t1 in phase.intervals]
        axes.broken_barh(spans, (row - 0.4, 0.8), color=colors(row % 10))
    axes.set_yticks(range(len(phases)), [pair_name(p.a, p.b) for p in phases], fontsize=7)
    axes.set_ylim(-0.6, len(phases) - 0.4)
    axes.invert_yaxis()
    axes.set_xlim(0.0, end)
    axes.grid(axis="x", alpha=0.3)


def plot_assembly(sim: SimulatedAssembly, path: str | Path) -> Path:
    """Top view of every trajectory, heights over time, and the hand / object phases."""
    truth, scene = sim.truth, sim.scene
    figure = plt.figure(figsize=(13, 9))
    grid = figure.add_gridspec(2, 2, width_ratios=(1, 1.6), height_ratios=(1, 1.2))
    top, heights, chart = (
        figure.add_subplot(grid[0, 0]),
        figure.add_subplot(grid[0, 1]),
        figure.add_subplot(grid[1, :]),
    )
    hand_colors = dict(zip(scene.hands, ("tab:red", "tab:blue", "tab:green"), strict=False))
    for body in scene.bodies:
        xyz = truth.positions[truth.index(body)]
        if body in scene.objects:
            top.plot(xyz[:, 0], xyz[:, 1], lw=2.0, label=body)
            heights.plot(truth.times, xyz[:, 2], lw=1.5, label=body)
        else:
            color = hand_colors[scene.hand_of(body)]
            top.plot(xyz[:, 0], xyz[:, 1], lw=0.5, color=color, alpha=0.5)
            heights.plot(truth.times, xyz[:, 2], lw=0.4, color=color, alpha=0.5)
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("top view (thin: finger markers, red right / blue left)", fontsize=9)
    top.legend(fontsize=7)
    heights.set_xlabel("time (s)")
    heights.set_ylabel("z (m)")
    heights.set_title("heights over time", fontsize=9)
    shown = [p for p in sim.labels.phases if p.a not in scene.fingers]
    _phase_chart(chart, shown, float(truth.times[-1]))
    chart.set_xlabel("time (s)")
    chart.set_title(
        f"ground-truth phases (hands: 2-of-3 finger vote); order: "
        f"{', '.join(sim.labels.assembly_order)}",
        fontsize=9,
    )
    figure.suptitle(f"assembly, seed {sim.seed}: {sim.duration:.1f} s, {len(scene.objects)} parts")
    figure.tight_layout()
    return _save(figure, path)


def plot_kinesthetic(sim: SimulatedKinesthetic, path: str | Path) -> Path:
    """Per demonstration: the end effector in each segment's reference frame, the contact force
    (world, ideal) and the recorded wrench magnitude (sensor frame); boundaries dashed."""
    figure, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    for demo in sim.demonstrations:
        local = np.zeros_like(demo.ee_positions)
        for segment in demo.segments:
            inside = (demo.times >= segment.start) & (demo.times <= segment.end)
            if segment.reference in demo.object_poses:
                origin, quaternion = demo.object_poses[segment.reference]
                rotation = Rotation.from_quat(quaternion)
                local[inside] = rotation.inv().apply(demo.ee_positions[inside] - origin)
            else:
                local[inside] = demo.ee_positions[inside]
        (line,) = axes[0].plot(demo.times, local[:, 2], lw=1, label=f"demo {demo.index}")
        axes[0].plot(demo.times, local[:, 0], lw=0.6, ls=":", color=line.get_color())
        axes[1].plot(demo.times, demo.force_world[:, 2], lw=0.7, color=line.get_color())
        wrench = demo.wrench
        axes[2].plot(
            wrench.stamps,
            np.linalg.norm(wrench.values[:, :3], axis=1),
            lw=0.6,
            color=line.get_color(),
        )
        for boundary in demo.boundaries:
            for ax in axes:
                ax.axvline(boundary, color=line.get_color(), lw=0.6, ls="--", alpha=0.6)
    axes[0].set_ylabel("EE in the segment's\nreference frame (m)\nsolid z, dotted x")
    axes[0].legend(fontsize=7, ncol=4)
    axes[1].set_ylabel("contact force z,\nworld (N)")
    axes[2].set_ylabel("|F| recorded,\nsensor frame (N)")
    axes[2].set_xlabel("time (s); dashed: segment boundaries")
    names = " | ".join(
        f"{s.name} ({s.reference}{', z: force' if s.variable_of_interest['z'] == 'force' else ''})"
        for s in sim.demonstrations[0].segments
    )
    figure.suptitle(f"kinesthetic {sim.style.task}, seed {sim.seed}: {names}", fontsize=9)
    figure.tight_layout()
    return _save(figure, path)


def plot_glove(sim: SimulatedGlove, path: str | Path) -> Path:
    """Hand and object paths, joint angles, and the per-frame held-object label."""
    from interaction_segmenter.sim.glove import JOINT_STATE_TOPIC

    truth = sim.truth
    figure = plt.figure(figsize=(12, 8))
    grid = figure.add_gridspec(3, 2, width_ratios=(1, 2), height_ratios=(3, 3, 1))
    top = figure.add_subplot(grid[:, 0])
    joints_axes = figure.add_subplot(grid[0:2, 1])
    label_axes = figure.add_subplot(grid[2, 1], sharex=joints_axes)
    for body in truth.bodies:
        xyz = truth.positions[truth.index(body)]
        top.plot(xyz[:, 0], xyz[:, 1], lw=1.5 if body != "hand" else 0.7, label=body)
    top.set_aspect("equal")
    top.legend(fontsize=7)
    top.set_title("top view", fontsize=9)
    joints = sim.streams[JOINT_STATE_TOPIC]
    image = joints_axes.imshow(
        joints.values.T,
        aspect="auto",
        extent=(float(joints.stamps[0]), float(joints.stamps[-1]), len(joints.names), 0),
        cmap="viridis",
    )
    joints_axes.set_yticks(np.arange(len(joints.names)) + 0.5, joints.names, fontsize=6)
    figure.colorbar(image, ax=joints_axes, label="rad")
    codes = {"": 0, **{obj: i + 1 for i, obj in enumerate(("cup", "box"))}}
    values = np.array([codes.get(label, 0) for label in sim.frame_labels])
    label_axes.step(joints.stamps, values, where="mid")
    label_axes.set_yticks([0, 1, 2], ["empty", "cup", "box"])
    label_axes.set_xlabel("time (s)")
    figure.suptitle(f"data glove, seed {sim.seed}: {len(joints.stamps)} frames")
    figure.tight_layout()
    return _save(figure, path)
