"""Reference frame and variable of interest per time, segmentation points, segments.

On the reference clock, from the criterion C (T, R, V) of `criterion.variance_criterion` and the
raw variances, without task constants (docs/control.md, "Segmentation"):

* reference frame: the frame whose position trial covariance has the least trace (rotation-
  invariant), majority over w1 frames; its changes are psi1, refined inside their window to the
  split that best separates the old from the new winner (argmin of a running sum).
  (Option: the old per-axis votes on C(P) with the runner-up's margin.)
* force candidates per axis of the chosen frame: where every demonstration pushes the same way
  (`consistent`: the mean beyond 3 standard errors and the measured noise floor) on the largest
  component of the mean force; from a core of w2/2, extended to half its plateau, an episode
  of at least w2 (`pressing`). (Option: the old task prior, 1.5 N and 0.03 m/s.) Also in the
  held tool's own frame, for a contact where the chosen frame has no force (`Evidence.tool`).
* force or position once per episode (`episode_prefers_force`); its edges are psi2. Velocity
  (extension) per segment, tactile (extension) inside an episode's decision: neither makes a
  point. (Option: per-frame argmax, window majority and episode majority, refined.)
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


SIGNIFICANCE = 3.0  # a mean is "consistently non-zero" when it exceeds 3 of its standard errors


def consistent(mean: FloatArray, trial_var: FloatArray, noise_var: float) -> NDArray[np.bool_]:
    """Where every demonstration pushes (or moves) the same way along an axis: the mean over
    the demonstrations exceeds SIGNIFICANCE times both the spread across them and the sensor's
    own noise at rest (estimated from the data). No task constant: a zero force is no candidate
    (it repeats trivially but nothing is pressed), a force whose sign or size differs between
    demonstrations is no regulated force."""
    spread = np.sqrt(np.maximum(trial_var, 0.0) + noise_var)
    return np.asarray(np.abs(mean) > SIGNIFICANCE * spread)


def pressing(
    mean_force: FloatArray,
    candidate: NDArray[np.bool_],
    floor: float,
    window: int,
) -> NDArray[np.bool_]:
    """Episodes where force is a candidate: `candidate` for at least `window` // 2 frames (a
    morphological opening), each extended over the connected stretch where |mean force| is
    above half that stretch's median (its plateau) and above `floor`, kept when the extended
    stretch lasts at least `window` frames: the edges sit in the middle of the force's rise and
    fall, whatever the contact force. (The consistent core of a short stroke whose edges vary
    between repetitions is shorter than the stroke: docs/control.md.)"""
    magnitude = np.abs(mean_force)
    structure = np.ones(max(1, window // 2), dtype=bool)
    steady = binary_opening(candidate, structure=structure) & candidate
    labels, n_regions = label(steady)
    out = np.zeros_like(steady)
    for region in range(1, n_regions + 1):
        inside = labels == region
        plateau = float(np.median(magnitude[inside]))
        half = magnitude > max(floor, 0.5 * plateau)
        episode = binary_propagation(inside & half, mask=half)
        if episode.sum() >= window:
            out |= episode
    return np.asarray(out)


def task_prior(
    mean_force: FloatArray, mean_velocity: FloatArray, force_n: float, speed: float
) -> NDArray[np.bool_]:
    """The optional task prior (``force_prior``): |mean force| above `force_n` while the tool
    does not move along the axis (|mean velocity| below `speed`)."""
    return np.asarray((np.abs(mean_force) > force_n) & (np.abs(mean_velocity) < speed))


@dataclass
class Evidence:
    """Per frame of the reference clock and every reference frame (T, R, 3): the mean over the
    aligned demonstrations and the variance across them of force and velocity, and the noise
    variances at rest of one force component and one velocity component."""

    mean_force: FloatArray
    var_force: FloatArray
    mean_velocity: FloatArray
    var_velocity: FloatArray
    force_noise_var: float
    velocity_noise_var: float
    var_win: FloatArray  # (T, R, V) raw window variance of every parameter
    var_trial: FloatArray  # (T, R, V) raw trial variance
    prior: tuple[float, float] | None = None  # (force N, speed m/s): the old gate, off
    per_episode: bool = True  # force vs position decided once per pressing episode (below)
    frame_trace: bool = True  # reference frame from the trace over x, y, z (below)
    tool: int | None = None  # index of the held tool's own frame among the frames: force only


def episode_prefers_force(
    var_win: FloatArray, var_trial: FloatArray, episode: NDArray[np.bool_], margin: int
) -> bool:
    """Force or position on one axis for one pressing episode: the criterion
    C = Var*_win - Var*_trial of each (columns 0 = position, 1 = force; rows = time), both
    variances divided by the largest window variance the variable reaches around the episode
    (the episode widened by `margin` frames on each side: entering the contact, the force steps
    up and the position comes to rest). The scale is the variable's own change at this contact,
    not its largest change anywhere in the task (a long reach elsewhere would make any height
    difference at the contact look small). Force where its mean C over the episode is larger:
    it repeats across demonstrations better than the position does, relative to how each
    changes here."""
    idx = np.flatnonzero(episode)
    lo, hi = max(0, idx[0] - margin), min(len(episode), idx[-1] + 1 + margin)
    scale = np.maximum(var_win[lo:hi].max(axis=0), 1e-300)
    c = (var_win[episode] - var_trial[episode]) / scale
    return bool(c[:, 1].mean() > c[:, 0].mean())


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


def _translational(
    criterion: FloatArray,
    reference_index: IntArray,
    evidence: Evidence,
    names: tuple[str, ...],
    mode_window: int,
    extensions: tuple[str, ...],
) -> tuple[dict[str, IntArray], NDArray[np.bool_], dict[str, FloatArray]]:
    """Per translational axis of the frames `reference_index` (T,): the variable of interest per
    frame (index into `names`), where force is a candidate (T, 3), and C(V) - C(P) where the
    tool moves consistently along the axis (NaN elsewhere)."""
    n = len(reference_index)
    out: dict[str, IntArray] = {}
    frames_t = np.arange(n)
    force_allowed = np.zeros((n, 3), dtype=bool)

    def chosen(values: FloatArray, a: int) -> FloatArray:
        return np.asarray(values[frames_t, reference_index, a])

    dominant = np.argmax(np.abs(evidence.mean_force[frames_t, reference_index]), axis=1)
    velocity_scores: dict[str, FloatArray] = {}  # axis -> C(V) - C(P) where moving
    for a, axis in enumerate(AXES):
        force = chosen(evidence.mean_force, a)
        if evidence.prior is None:
            candidate = consistent(force, chosen(evidence.var_force, a), evidence.force_noise_var)
            # ... and the largest component of the mean force: with one contact and a friction
            # coefficient below 1 the friction along a stroke never exceeds the pressing force.
            candidate &= dominant == a
            floor = SIGNIFICANCE * float(np.sqrt(evidence.force_noise_var))
        else:
            candidate = task_prior(force, chosen(evidence.mean_velocity, a), *evidence.prior)
            floor = evidence.prior[0]
        allowed = pressing(force, candidate, floor, mode_window)
        force_allowed[:, a] = allowed
        moving = consistent(
            chosen(evidence.mean_velocity, a),
            chosen(evidence.var_velocity, a),
            evidence.velocity_noise_var,
        )
        scores = candidate_scores(criterion, reference_index, allowed, axis, names, moving)
        if evidence.per_episode:
            # Position until a pressing episode says force; velocity, a description of the same
            # motion, is chosen per segment below and makes no segmentation point of its own.
            labels = np.full(n, names.index("position"), dtype=np.intp)
            velocity_scores[axis] = np.where(moving, scores[:, -1] - scores[:, 0], np.nan)
            pair = [VARIABLE_INDEX["P" + axis], VARIABLE_INDEX["F" + axis]]
            win = evidence.var_win[frames_t, reference_index][:, pair]
            trial = evidence.var_trial[frames_t, reference_index][:, pair]
            episodes, n_episodes = label(allowed)
            pressure = [VARIABLE_INDEX["P" + axis], VARIABLE_INDEX["tactile"]]
            for e in range(1, n_episodes + 1):
                inside = episodes == e
                # tactile: the contact pressure (frame-free) may speak for force too; it makes
                # no episode of its own, so it cannot add a segmentation point.
                if episode_prefers_force(win, trial, inside, mode_window) or (
                    "tactile" in extensions
                    and episode_prefers_force(
                        evidence.var_win[frames_t, reference_index][:, pressure],
                        evidence.var_trial[frames_t, reference_index][:, pressure],
                        inside,
                        mode_window,
                    )
                ):
                    labels[inside] = names.index("force")
        else:
            labels = window_majority(np.argmax(scores, axis=1), len(names), mode_window)
            labels = episode_majority(labels, allowed, len(names))
        refined = []
        force_label = names.index("force")
        for k in changes(labels):
            if evidence.per_episode and force_label in (labels[k], labels[k - 1]):
                refined.append(int(k))  # an episode edge: the middle of the force's rise or fall
                continue
            gain = scores[:, labels[k]] - scores[:, labels[k - 1]]
            refined.append(refine_change(gain, int(k), mode_window // 2))
        out[axis] = _relabel(labels, refined)
    for axis in AXES:
        velocity_scores.setdefault(axis, np.full(n, np.nan))
    return out, force_allowed, velocity_scores


def segment(
    times: FloatArray,
    criterion: FloatArray,
    references: tuple[str, ...],
    evidence: Evidence,
    *,
    reference_window: int,
    mode_window: int,
    merge_tolerance_s: float,
    min_segment_s: float,
    extensions: tuple[str, ...],
    open_ends: bool = False,
) -> Segmentation:
    n = len(times)
    # Reference frame: the three translational axes vote for the frame with the largest C(P).
    position = np.stack([criterion[:, :, VARIABLE_INDEX["P" + a]] for a in AXES], axis=2)
    if evidence.tool is not None:
        position[:, evidence.tool, :] = GATED
    votes = np.zeros((n, len(references)))
    best = np.argmax(position, axis=1)  # (T, 3)
    ordered = np.sort(position, axis=1)
    # Each axis votes with its margin over the runner-up: an axis along which the frames do not
    # differ (z of objects lying on the same table) must not decide by the order of the names.
    margin = ordered[:, -1, :] - ordered[:, -2, :] if len(references) > 1 else np.ones((n, 3))
    if evidence.frame_trace:
        # Rotation-invariant: the trace of the position's trial covariance in each frame (the
        # window variance's trace is the same in every frame of a static object), so the frame
        # in which the motion repeats best wins whatever the objects' orientation.
        p = [VARIABLE_INDEX["P" + a] for a in AXES]
        trace = evidence.var_trial[:, :, p].sum(axis=2)
        votes = -trace / np.maximum(evidence.var_win[:, :, p].sum(axis=2).max(), 1e-300)
        position = np.repeat(votes[:, :, None], 3, axis=2)
    else:
        for a in range(len(AXES)):
            votes[np.arange(n), best[:, a]] += margin[:, a]
    if evidence.tool is not None:
        # The tool frame turns with the tool: no frame to place a position in, whatever its
        # variance says (it is a frame for the force a held tool feels).
        votes[:, evidence.tool] = votes.min() - 1.0
    reference_index = window_votes(votes, reference_window)
    psi1_index = []
    for k in changes(reference_index):
        old, new = reference_index[k - 1], reference_index[k]
        gain = (position[:, new, :] - position[:, old, :]).sum(axis=1)
        psi1_index.append(refine_change(gain, int(k), reference_window // 2))
    reference_index = _relabel(reference_index, psi1_index)

    names = candidates(extensions)
    labels, force_allowed, velocity_scores = _translational(
        criterion, reference_index, evidence, names, mode_window, extensions
    )
    if evidence.tool is not None:
        # The held tool's own frame, for force only (its position is always zero): a contact
        # where no reference frame has a force that repeats across the demonstrations but the
        # tool frame has (a tool held the other way round in another demonstration: the force
        # repeats only in the sensor's frame) is controlled in the tool frame.
        tool_labels, tool_allowed, tool_velocity = _translational(
            criterion,
            np.full(n, evidence.tool, dtype=np.intp),
            evidence,
            names,
            mode_window,
            extensions,
        )
        force_label = names.index("force")
        in_reference = np.asarray(np.stack([labels[a] == force_label for a in AXES]).any(axis=0))
        in_tool = np.asarray(np.stack([tool_labels[a] == force_label for a in AXES]).any(axis=0))
        contacts, n_contacts = label(in_reference | in_tool)
        for c in range(1, n_contacts + 1):
            inside = contacts == c
            if in_reference[inside].any():
                continue  # the reference frame speaks for this contact
            reference_index[inside] = evidence.tool
            force_allowed[inside] = tool_allowed[inside]
            for axis in AXES:
                labels[axis][inside] = tool_labels[axis][inside]
                velocity_scores[axis][inside] = tool_velocity[axis][inside]
    modes = {axis: [names[i] for i in labels[axis]] for axis in AXES}
    psi2_index = [int(k) for axis in AXES for k in changes(labels[axis])]
    rotation_names = ("position", "force") if "torque" in extensions else ("position",)
    for axis in AXES:
        scores = np.stack(
            [
                criterion[np.arange(n), reference_index, VARIABLE_INDEX[letter + axis]]
                for letter in ("O", "T")[: len(rotation_names)]
            ],
            axis=1,
        )
        if len(rotation_names) > 1:  # torque competes where some axis is pressed
            scores[~force_allowed.any(axis=1), 1] = GATED
        rotation = window_majority(np.argmax(scores, axis=1), len(rotation_names), mode_window)
        modes["r" + axis] = [rotation_names[i] for i in rotation]

    psi1 = [float(times[k]) for k in psi1_index]
    psi2 = [float(times[k]) for k in psi2_index]
    merged = merge_points(psi1 + psi2, merge_tolerance_s)
    # open_ends: the clock is one repetition, whose first and last segments continue into the
    # neighbouring repetitions: they may be short here.
    end_gap = 0.0 if open_ends else min_segment_s
    boundaries = [b for b in merged if b - times[0] >= end_gap and times[-1] - b >= end_gap]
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
            gain = velocity_scores.get(axis, np.full(n, np.nan))[inside]
            if segment_modes[axis] == "position" and "velocity" in names and _mostly(gain):
                segment_modes[axis] = "velocity"
        segments.append(Segment(t0, t1, references[ref], segment_modes))
    return Segmentation(
        times, reference_index, force_allowed, modes, psi1, psi2, boundaries, segments
    )


def _mostly(gain: FloatArray) -> bool:
    """Velocity for a segment's axis: where the tool moves consistently along it (finite gain)
    for most of the segment, C(V) beats C(P) on average there."""
    moving = np.isfinite(gain)
    return bool(moving.mean() > 0.5 and gain[moving].mean() > 0.0)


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
