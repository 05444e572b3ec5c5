"""Repetitive demonstrations: the repetitions become the trials.

Demonstrations whose number of repetitions differs (peeling strokes: lift, return, press again)
cannot be aligned end to end: DTW must map several strokes of one onto one of another, and the
segment edges mapped back collapse. Here each demonstration is cut into *units*, one contact
each, and every unit of every demonstration is a trial of the criterion: the variance across
trials is then the variance across strokes, which is what must repeat for the robot to
reproduce a stroke. The learned segments of the template unit are mapped back onto every unit
and joined per demonstration.

Contacts of one demonstration, without a task constant: its |force| is split into two levels
by k-means (scikit-learn, 2 clusters: at rest / pressing), a contact is a stretch above the
midpoint of the two levels (and above 3 noise standard deviations) for at least the mode window,
extended to where |force| falls below half the contact's median (the middle of its rise and
fall, as for the pressing episodes of the criterion). Cuts: the middle of every gap between two
contacts. Used only when every demonstration has at least 2 contacts and their numbers differ;
otherwise the demonstrations are aligned whole (equal counts align contact to contact).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import label
from sklearn.cluster import KMeans

from interaction_segmenter.control.demo import DemoFrames
from interaction_segmenter.control.segmentation import SIGNIFICANCE, pressing

FloatArray = NDArray[np.float64]
Unit = tuple[int, int, int]  # demonstration index, first frame, end frame (exclusive)


def contacts(frames: DemoFrames, noise_var: float, window: int) -> list[tuple[int, int]]:
    """(first, end) frame ranges of the contacts of one demonstration."""
    known = np.ones(frames.n_frames, dtype=bool)
    if frames.force_known is not None:  # a stale stretch is no reading: decided around it
        known = frames.force_known
    magnitude = np.linalg.norm(frames.force, axis=1)
    floor = SIGNIFICANCE * float(np.sqrt(3.0 * noise_var))  # |F| of 3 noisy components
    if frames.n_frames < 2 * window or known.sum() < 2 or magnitude.max() <= floor:
        return []
    clusters = KMeans(n_clusters=2, n_init=4, random_state=0).fit(magnitude[known, None])
    centres = clusters.cluster_centers_.ravel()
    rest = magnitude[known][clusters.labels_ == int(np.argmin(centres))]
    # Pressing: beyond the free-motion level by SIGNIFICANCE of its own spread (a tool's weight
    # turning with it), at most the midpoint of the two levels: a light stroke among firm ones
    # is still a stroke. Median and MAD: the lower cluster holds the light strokes too.
    spread = 1.4826 * float(np.median(np.abs(rest - np.median(rest))))
    beyond_rest = float(np.median(rest)) + SIGNIFICANCE * spread
    threshold = max(min(float(centres.mean()), beyond_rest), floor)
    pressed = (magnitude > threshold) & known
    # A stale stretch inside a contact (pressing on both sides of it) is part of it; any other
    # is no contact.
    runs, n_runs = label(~known)
    for run in range(1, n_runs + 1):
        idx = np.flatnonzero(runs == run)
        before, after = idx[0] - 1, idx[-1] + 1
        bridged = before >= 0 and after < len(pressed) and pressed[before] and pressed[after]
        pressed[idx] = bridged
        if not bridged:
            magnitude[idx] = 0.0
    inside = pressing(magnitude, pressed, floor, window)
    labels, n = label(inside)
    out = []
    for k in range(1, n + 1):
        idx = np.flatnonzero(labels == k)
        out.append((int(idx[0]), int(idx[-1]) + 1))
    return out


def units_of(
    demos: Sequence[DemoFrames], noise_var: float, window: int
) -> tuple[list[Unit], list[tuple[int, int]]] | None:
    """The units (one contact each) of every demonstration and each unit's contact (first, end
    frame on the unit's own clock), or None when the demonstrations are not repetitive with
    differing counts."""
    found = [contacts(f, noise_var, window) for f in demos]
    counts = [len(c) for c in found]
    if min(counts) < 2 or len(set(counts)) == 1:
        return None
    units: list[Unit] = []
    inside: list[tuple[int, int]] = []
    for d, (f, episodes) in enumerate(zip(demos, found, strict=True)):
        cuts = [0]
        for (_, end), (start, _) in itertools.pairwise(episodes):
            cuts.append((end + start) // 2)
        cuts.append(f.n_frames)
        units.extend((d, a, b) for a, b in itertools.pairwise(cuts))
        inside.extend(
            (start - a, end - a)
            for (a, _), (start, end) in zip(itertools.pairwise(cuts), episodes, strict=True)
        )
    return units, inside


def cut(frames: DemoFrames, first: int, end: int, index: int) -> DemoFrames:
    """Frames [first, end) of a demonstration as a demonstration of their own."""
    return frames.frames(slice(first, end), name=f"{frames.name} unit {index}")
