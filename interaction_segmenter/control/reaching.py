"""SEDS fields of a learned controller's reaching segments (`control.seds`), and the target they
give the live node.

A reaching segment is one without a force axis in which the demonstrations move (the mean
path is longer than ``MIN_PATH_M``). Its field is fitted in the segment's reference frame on the
aligned demonstrations' positions inside the segment (the DTW-warped clock of `learn`, so all
demonstrations have the segment's frames), each translated to end at their mean end point (the
attractor: SEDS needs every demonstration to end there; the translation keeps each one's shape).

Live (`reach_target`): with p the end effector in the reference frame and v = f(p) the field,
the target is p + clip(v) h, clip to the target speed limit and h the horizon: the spring of an
impedance controller then pulls along the field, and the robot follows it to the attractor.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.frames import quaternion_matrix
from interaction_segmenter.control.learn import Learned
from interaction_segmenter.control.seds import SedsError, SedsModel, fit_seds
from interaction_segmenter.control.targets import clip_norm

FloatArray = NDArray[np.float64]
MIN_PATH_M = 0.02
COMPONENTS = 3


def reaching_segments(learned: Learned) -> list[int]:
    """Indices of the segments without a force axis whose mean path is at least MIN_PATH_M."""
    out = []
    for index, segment in enumerate(learned.segmentation.segments):
        if "force" in (segment.modes[a] for a in ("x", "y", "z")):
            continue
        positions = segment_positions(learned, index)
        if positions is None:
            continue
        mean = positions.mean(axis=0)
        if float(np.linalg.norm(np.diff(mean, axis=0), axis=1).sum()) >= MIN_PATH_M:
            out.append(index)
    return out


def segment_positions(learned: Learned, index: int) -> FloatArray | None:
    """(N, T_seg, 3) aligned end-effector positions in segment `index`'s reference frame."""
    segment = learned.segmentation.segments[index]
    times = learned.times
    inside = np.flatnonzero((times >= segment.t_start) & (times <= segment.t_end))
    if len(inside) < 3:
        return None
    r = learned.references.index(segment.reference)
    return np.asarray(learned.aligned[:, inside, r, 1:4])


def fit_reaching(learned: Learned, seed: int = 0) -> dict[int, SedsModel]:
    """A SEDS field per reaching segment (reference-frame coordinates). A segment whose fit
    fails (too few samples) keeps the attractor target: it is left out, not an error."""
    out = {}
    dt = 1.0 / learned.settings.rate_hz
    for index in reaching_segments(learned):
        positions = segment_positions(learned, index)
        assert positions is not None
        attractor = positions[:, -1].mean(axis=0)
        demos = [p + (attractor - p[-1]) for p in positions]
        try:
            out[index] = fit_seds(demos, dt, attractor, n_components=COMPONENTS, seed=seed)
        except SedsError:
            continue
    return out


def reference_path(learned: Learned) -> FloatArray:
    """(T, 3): per aligned frame the demonstrations' mean end-effector position in the reference
    frame of the segment that frame lies in (the path the live target follows by progress)."""
    times = learned.times
    segments = learned.segmentation.segments
    ends = [s.t_end for s in segments[:-1]]
    index = np.searchsorted(ends, times, side="right")
    columns = np.array([learned.references.index(segments[i].reference) for i in index])
    frames = np.arange(len(times))
    return np.asarray(learned.aligned[:, frames, columns, 1:4].mean(axis=0))


def reach_target(
    model: SedsModel,
    ee_position: FloatArray,
    origin: FloatArray,
    reference_quaternion: FloatArray,
    max_speed: float,
    horizon_s: float,
) -> FloatArray:
    """World target position p + clip(f(p)) h, computed in the reference frame."""
    rotation = quaternion_matrix(reference_quaternion)
    local = rotation.T @ (np.asarray(ee_position) - origin)
    velocity = clip_norm(np.asarray(model.velocity(local)), max_speed)
    return np.asarray(origin + rotation @ (local + velocity * horizon_s))
