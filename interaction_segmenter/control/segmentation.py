"""Reference frame and variable of interest per time, segmentation points, segments.

On the reference clock, from the criterion C (T, R, V) of `criterion.variance_criterion`:

* reference frame: per translational axis, the reference whose position criterion C(P_axis) is
  the largest (forces in two frames differ only by a rotation, so they cannot tell frames apart);
  each axis votes with its margin over the runner-up (a tie is no vote), the votes are summed
  over a sliding window of w1 frames and the largest sum wins.
  Its changes are psi1.
* variable of interest: per axis, in the chosen frame, the candidate with the largest criterion
  (position P; force F where the demonstrations press steadily along that axis, see `pressing`;
  velocity V when enabled), majority over w2 frames, then one variable per pressing episode
  (`episode_majority`); changes are psi2.
* a window majority places a change only to within half a window, so every change is refined
  inside its window: the split that best separates "old wins" from "new wins", i.e. the argmin
  of the running sum of (score_new - score_old) over the window (one change point, least
  disagreement on both sides).
* theta = psi1 U psi2, points closer than the merge tolerance merged into their mean; each
  segment gets its majority reference and per-axis mode.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import binary_opening, binary_propagation, label, uniform_filter1d

from interaction_segmenter.control.parameters import AXES, VARIABLE_INDEX

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

ALL_AXES = ("x", "y", "z", "rx", "ry", "rz")
GATED = -2.0  # score of a candidate that is not allowed at that time (C lies in [-1, 1])


@dataclass
class Segment:
    t_start: float
    t_end: float
    reference: str
    modes: dict[str, str]  # ALL_AXES -> "position" | "force" | "velocity"
    stiffness: dict[str, float] = field(default_factory=dict)  # ALL_AXES -> N/m or Nm/rad


@dataclass
class Segmentation:
    times: FloatArray  # reference clock (T,)
    reference_index: IntArray  # (T,) after the w1 majority
    force_allowed: NDArray[np.bool_]  # (T, 3) where force is a candidate on x, y, z
    modes: dict[str, list[str]]  # axis -> per-frame mode (after the w2 majority)
    psi1: list[float]
    psi2: list[float]
    boundaries: list[float]  # theta, merged
    segments: list[Segment]


def candidates(extensions: tuple[str, ...]) -> tuple[str, ...]:
    return ("position", "force", "velocity") if "velocity" in extensions else ("position", "force")


_LETTER = {"position": "P", "force": "F", "velocity": "V"}


def pressing(
    mean_force: FloatArray,
    mean_velocity: FloatArray,
    threshold: float,
    max_speed: float,
    window: int,
) -> NDArray[np.bool_]:
    """Where the demonstrations press steadily along an axis: |mean force| above `threshold`
    while the end effector does not move along it (|mean velocity| below `max_speed`), for at
    least `window` frames (a morphological opening). A force along an axis the tool moves along
    (friction against a stroke) is a reaction to motion on a position axis, not a regulated
    force. Each region found then extends over the connected stretch where |mean force| is
    above half the region's median (its plateau): the edges sit in the middle of the force's
    rise and fall, whatever the contact force."""
    magnitude = np.abs(mean_force)
    above = (magnitude > threshold) & (np.abs(mean_velocity) < max_speed)
    structure = np.ones(max(1, window), dtype=bool)
    steady = binary_opening(above, structure=structure) & above
    labels, n_regions = label(steady)
    out = np.zeros_like(steady)
    for region in range(1, n_regions + 1):
        inside = labels == region
        plateau = float(np.median(magnitude[inside]))
        half = magnitude > max(threshold, 0.5 * plateau)
        out |= binary_propagation(inside & half, mask=half)
    return np.asarray(out)


def episode_majority(labels: IntArray, allowed_force: NDArray[np.bool_], n_labels: int) -> IntArray:
    """One variable per pressing episode: inside every connected stretch where force is a
    candidate, the label most frames chose. A contact is controlled one way from touch to lift;
    without this, a force that wanders between demonstrations as much as the contact height
    does would flip the axis back and forth inside the contact."""
    out = labels.copy()
    episodes, n_episodes = label(allowed_force)
    for episode in range(1, n_episodes + 1):
        inside = episodes == episode
        out[inside] = int(np.bincount(labels[inside], minlength=n_labels).argmax())
    return np.asarray(out)


def candidate_scores(
    criterion: FloatArray,
    reference_index: IntArray,
    allowed_force: NDArray[np.bool_],
    axis: str,
    names: tuple[str, ...],
    moving: NDArray[np.bool_] | None = None,
) -> FloatArray:
    """(T, len(names)) criterion of each candidate variable on `axis` in the chosen frame;
    force only where `allowed_force` (T,), velocity only where the tool moves along the axis
    (`moving`: a velocity that stays ~0 repeats trivially and would win every still stretch)."""
    t = np.arange(len(reference_index))
    scores = np.stack(
        [criterion[t, reference_index, VARIABLE_INDEX[_LETTER[n] + axis]] for n in names], axis=1
    )
    if "force" in names:
        scores[~allowed_force, names.index("force")] = GATED
    if "velocity" in names and moving is not None:
        scores[~moving, names.index("velocity")] = GATED
    return np.asarray(scores)


def window_majority(labels: IntArray, n_labels: int, window: int) -> IntArray:
    """Per frame, the most frequent label in the centred window (ties: the lower label)."""
    counts = np.stack([(labels == k).astype(np.float64) for k in range(n_labels)], axis=1)
    return window_votes(counts, window)


def window_votes(counts: FloatArray, window: int) -> IntArray:
    smoothed = uniform_filter1d(counts, size=window, axis=0, mode="nearest")
    return np.asarray(np.argmax(smoothed + 1e-9 * counts, axis=1), dtype=np.intp)


def refine_change(gain: FloatArray, index: int, half_window: int) -> int:
    """The split s in [index - half, index + half] minimising sum(gain[lo:s]): before s the old
    label wins (gain < 0), from s on the new one (gain > 0)."""
    lo = max(1, index - half_window)
    hi = min(len(gain) - 1, index + half_window)
    if hi <= lo:
        return index
    prefix = np.concatenate([[0.0], np.cumsum(gain[lo:hi])])
    return int(lo + np.argmin(prefix))


def changes(labels: IntArray) -> IntArray:
    return np.asarray(np.flatnonzero(labels[1:] != labels[:-1]) + 1, dtype=np.intp)


def merge_points(points: list[float], tolerance: float) -> list[float]:
    merged: list[list[float]] = []
    for p in sorted(points):
        if merged and p - merged[-1][-1] <= tolerance:
            merged[-1].append(p)
        else:
            merged.append([p])
    return [float(np.mean(group)) for group in merged]


def segment(
    times: FloatArray,
    criterion: FloatArray,
    references: tuple[str, ...],
    mean_force: FloatArray,
    mean_velocity: FloatArray,
    *,
    contact_force_n: float,
    contact_speed: float,
    reference_window: int,
    mode_window: int,
    merge_tolerance_s: float,
    min_segment_s: float,
    extensions: tuple[str, ...],
) -> Segmentation:
    n = len(times)
    # Reference frame: the three translational axes vote for the frame with the largest C(P).
    position = np.stack([criterion[:, :, VARIABLE_INDEX["P" + a]] for a in AXES], axis=2)
    votes = np.zeros((n, len(references)))
    best = np.argmax(position, axis=1)  # (T, 3)
    ordered = np.sort(position, axis=1)
    # Each axis votes with its margin over the runner-up: an axis along which the frames do not
    # differ (z of objects lying on the same table) must not decide by the order of the names.
    margin = ordered[:, -1, :] - ordered[:, -2, :] if len(references) > 1 else np.ones((n, 3))
    for a in range(len(AXES)):
        votes[np.arange(n), best[:, a]] += margin[:, a]
    reference_index = window_votes(votes, reference_window)
    psi1_index = []
    for k in changes(reference_index):
        old, new = reference_index[k - 1], reference_index[k]
        gain = (position[:, new, :] - position[:, old, :]).sum(axis=1)
        psi1_index.append(refine_change(gain, int(k), reference_window // 2))
    reference_index = _relabel(reference_index, psi1_index)

    names = candidates(extensions)
    modes: dict[str, list[str]] = {}
    psi2_index: list[int] = []
    frames_t = np.arange(n)
    force_allowed = np.zeros((n, 3), dtype=bool)
    for a, axis in enumerate(AXES):
        allowed = pressing(
            mean_force[frames_t, reference_index, a],
            mean_velocity[frames_t, reference_index, a],
            contact_force_n,
            contact_speed,
            mode_window,
        )
        force_allowed[:, a] = allowed
        moving = np.abs(mean_velocity[frames_t, reference_index, a]) >= contact_speed
        scores = candidate_scores(criterion, reference_index, allowed, axis, names, moving)
        labels = window_majority(np.argmax(scores, axis=1), len(names), mode_window)
        labels = episode_majority(labels, allowed, len(names))
        refined = []
        for k in changes(labels):
            gain = scores[:, labels[k]] - scores[:, labels[k - 1]]
            refined.append(refine_change(gain, int(k), mode_window // 2))
        labels = _relabel(labels, refined)
        psi2_index.extend(refined)
        modes[axis] = [names[i] for i in labels]
    rotation_names = ("position", "force") if "torque" in extensions else ("position",)
    for axis in AXES:
        scores = np.stack(
            [
                criterion[np.arange(n), reference_index, VARIABLE_INDEX[letter + axis]]
                for letter in ("O", "T")[: len(rotation_names)]
            ],
            axis=1,
        )
        if len(rotation_names) > 1:
            contact = (
                np.linalg.norm(mean_force[frames_t, reference_index], axis=1) > contact_force_n
            )
            scores[~contact, 1] = GATED
        labels = window_majority(np.argmax(scores, axis=1), len(rotation_names), mode_window)
        modes["r" + axis] = [rotation_names[i] for i in labels]

    psi1 = [float(times[k]) for k in psi1_index]
    psi2 = [float(times[k]) for k in psi2_index]
    merged = merge_points(psi1 + psi2, merge_tolerance_s)
    boundaries = [
        b for b in merged if b - times[0] >= min_segment_s and times[-1] - b >= min_segment_s
    ]
    boundaries = _drop_short(boundaries, min_segment_s)
    edges = [float(times[0]), *boundaries, float(times[-1])]
    segments = []
    for t0, t1 in itertools.pairwise(edges):
        inside = (times >= t0) & (times < t1) if t1 < times[-1] else times >= t0
        ref = int(np.bincount(reference_index[inside], minlength=len(references)).argmax())
        segment_modes = {}
        for axis in ALL_AXES:
            values, counts = np.unique(np.asarray(modes[axis])[inside], return_counts=True)
            segment_modes[axis] = str(values[np.argmax(counts)])
        segments.append(Segment(t0, t1, references[ref], segment_modes))
    return Segmentation(
        times, reference_index, force_allowed, modes, psi1, psi2, boundaries, segments
    )


def _relabel(labels: IntArray, refined: list[int]) -> IntArray:
    """Move each change of `labels` to its refined index (labels in between take the side)."""
    out = labels.copy()
    for k, s in zip(changes(labels), refined, strict=True):
        if s < k:
            out[s:k] = labels[k]
        elif s > k:
            out[k:s] = labels[k - 1]
    return out


def _drop_short(boundaries: list[float], min_segment_s: float) -> list[float]:
    kept: list[float] = []
    for b in boundaries:
        if kept and b - kept[-1] < min_segment_s:
            kept[-1] = 0.5 * (kept[-1] + b)
        else:
            kept.append(b)
    return kept
