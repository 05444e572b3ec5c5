"""Scoring of a learned controller against the kinesthetic simulator's ground truth, and the
change-point peer (ruptures Binseg, RBF cost, on end-effector speed and force magnitude)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_segmenter.control.demo import DemoFrames, DemoInput, PoseStream, VectorStream
from interaction_segmenter.control.learn import Learned, frame_velocity
from interaction_segmenter.sim.kinesthetic import (
    END_EFFECTOR,
    KinestheticDemonstration,
    SimulatedKinesthetic,
)


def demo_input(demo: KinestheticDemonstration, name: str = "") -> DemoInput:
    ee = demo.samples[END_EFFECTOR]
    objects = {
        body: PoseStream(s.stamps, s.positions, s.quaternions)
        for body, s in demo.samples.items()
        if body != END_EFFECTOR
    }
    return DemoInput(
        PoseStream(ee.stamps, ee.positions, ee.quaternions),
        VectorStream(demo.wrench.stamps, demo.wrench.values),
        VectorStream(demo.tactile.stamps, demo.tactile.values),
        objects,
        name or f"demo{demo.index}",
    )


def boundary_errors(estimated: list[float], truth: list[float], duration: float) -> list[float]:
    """Per true boundary, the distance to the nearest estimate, as % of the duration."""
    if not estimated:
        return [100.0 for _ in truth]
    return [100.0 * min(abs(e - t) for e in estimated) / duration for t in truth]


@dataclass
class DemoScore:
    boundary_errors: list[float]  # % of duration, per true boundary
    extra_boundaries: int  # estimates beyond the number of true boundaries
    reference_correct: float  # fraction of time
    modes_correct: float  # fraction of (time, axis)
    force_axes_softer: bool  # in every estimated segment with a force axis


def score_demo(learned: Learned, index: int, demo: KinestheticDemonstration) -> DemoScore:
    segments = learned.demo_segments(index)
    estimated = [s.t_end for s in segments[:-1]]
    grid = np.arange(demo.times[0], demo.times[-1], 0.01)
    truth_index = np.searchsorted([s.end for s in demo.segments[:-1]], grid, side="right")
    est_index = np.searchsorted(estimated, grid, side="right")
    ref_ok = np.array(
        [
            demo.segments[t].reference == segments[e].reference
            for t, e in zip(truth_index, est_index, strict=True)
        ]
    )

    def same(truth: str, estimate: str) -> bool:
        # Velocity (an extension) moves the axis like position does: the truth names only
        # position or force.
        return truth == estimate or (truth == "position" and estimate == "velocity")

    mode_ok = np.array(
        [
            [same(demo.segments[t].variable_of_interest[a], segments[e].modes[a]) for a in "xyz"]
            for t, e in zip(truth_index, est_index, strict=True)
        ]
    )
    softer = True
    for s in segments:
        force = [s.stiffness[a] for a in "xyz" if s.modes[a] == "force"]
        position = [s.stiffness[a] for a in "xyz" if s.modes[a] != "force"]
        if force and position and max(force) >= min(position):
            softer = False
    return DemoScore(
        boundary_errors(estimated, demo.boundaries, demo.duration),
        max(0, len(estimated) - len(demo.boundaries)),
        float(ref_ok.mean()),
        float(mode_ok.mean()),
        softer,
    )


def binseg_boundaries(frames: DemoFrames, n_breakpoints: int) -> list[float]:
    """The peer: ruptures Binseg with the RBF cost on (speed, |force|), z-scored."""
    import ruptures

    signal = np.stack(
        [np.linalg.norm(frame_velocity(frames), axis=1), np.linalg.norm(frames.force, axis=1)], 1
    )
    signal = (signal - signal.mean(axis=0)) / np.maximum(signal.std(axis=0), 1e-9)
    ends = ruptures.Binseg(model="rbf", jump=2).fit(signal).predict(n_bkps=n_breakpoints)
    return [float(frames.times[min(e, frames.n_frames - 1)]) for e in ends[:-1]]


@dataclass
class TaskScore:
    method_error: float  # mean boundary error, % of duration
    peer_error: float
    reference_correct: float
    modes_correct: float
    force_axes_softer: bool
    extra_boundaries: int


def score_task(learned: Learned, sim: SimulatedKinesthetic) -> TaskScore:
    scores = [score_demo(learned, i, d) for i, d in enumerate(sim.demonstrations)]
    peer = []
    for frames, demo in zip(learned.sources or learned.demos, sim.demonstrations, strict=True):
        estimate = binseg_boundaries(frames, len(demo.boundaries))
        peer.extend(boundary_errors(estimate, demo.boundaries, demo.duration))
    return TaskScore(
        float(np.mean([e for s in scores for e in s.boundary_errors])),
        float(np.mean(peer)),
        float(np.mean([s.reference_correct for s in scores])),
        float(np.mean([s.modes_correct for s in scores])),
        all(s.force_axes_softer for s in scores),
        sum(s.extra_boundaries for s in scores),
    )
