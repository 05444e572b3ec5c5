"""The variance criterion over aligned demonstrations (after Ureche et al.).

Given the parameters of N demonstrations warped onto the reference clock, shape (N, T, ...):

* Var_trial(t): the variance across the demonstrations at t;
* Var_win(t): the variance over a centred sliding window of ``window`` frames, within each
  demonstration, averaged over the demonstrations;
* each min-max normalised over time per parameter (a constant parameter normalises to 0), and
  C = Var*_win - Var*_trial: high where a variable moves a lot within a demonstration but
  repeats across them — what the robot must reproduce.

Alternative normalisation ``shared``: both variances divided by one scale per parameter (the
largest value either reaches over time), so C compares how much a variable varies across trials
with how much it varies within one. docs/control.md has the measured comparison; ``separate``
is the default.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

FloatArray = NDArray[np.float64]


@dataclass
class Criterion:
    var_trial: FloatArray  # (T, ...) raw
    var_win: FloatArray  # (T, ...) raw
    criterion: FloatArray  # (T, ...) Var*_win - Var*_trial, in [-1, 1]


def trial_variance(aligned: FloatArray) -> FloatArray:
    return np.asarray(aligned.var(axis=0))


def window_variance(aligned: FloatArray, window: int) -> FloatArray:
    """Mean over demonstrations of the centred sliding-window variance (edges: nearest)."""
    mean = uniform_filter1d(aligned, size=window, axis=1, mode="nearest")
    mean_sq = uniform_filter1d(aligned**2, size=window, axis=1, mode="nearest")
    return np.asarray(np.maximum(mean_sq - mean**2, 0.0).mean(axis=0))


def min_max(values: FloatArray) -> FloatArray:
    """Min-max normalisation over axis 0 (time), per remaining index; constant -> 0."""
    low = values.min(axis=0, keepdims=True)
    span = values.max(axis=0, keepdims=True) - low
    scaled = np.divide(values - low, span, out=np.zeros_like(values), where=span > 1e-300)
    return np.asarray(scaled)


NORMALISATIONS = ("separate", "shared")


def shared_scale(var_win: FloatArray, var_trial: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Both variances divided by one scale per parameter: the largest of either over time."""
    scale = np.maximum(var_win.max(axis=0, keepdims=True), var_trial.max(axis=0, keepdims=True))
    safe = np.where(scale > 1e-300, scale, 1.0)
    return np.asarray(var_win / safe), np.asarray(var_trial / safe)


def variance_criterion(
    aligned: FloatArray, window: int, normalisation: str = "separate"
) -> Criterion:
    """``separate``: each variance min-max normalised over time on its own (the paper's
    criterion); ``shared``: both on the same per-parameter scale (see docs/control.md)."""
    return combine(trial_variance(aligned), window_variance(aligned, window), normalisation)


def combine(var_trial: FloatArray, var_win: FloatArray, normalisation: str) -> Criterion:
    if normalisation == "separate":
        return Criterion(var_trial, var_win, min_max(var_win) - min_max(var_trial))
    if normalisation == "shared":
        win, trial = shared_scale(var_win, var_trial)
        return Criterion(var_trial, var_win, win - trial)
    raise ValueError(f"unknown normalisation {normalisation!r}; known: {NORMALISATIONS}")


def known_variances(
    values: FloatArray, known: NDArray[np.bool_], window: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean, trial variance and window variance (as above) of `values` (N, T, ...) over the
    demonstrations whose reading is known at each t (`known` (N, T)): a stale sensor stretch
    takes no part. Where fewer than 2 demonstrations are known nothing repeats or varies
    measurably: the mean is 0, the trial variance the largest found elsewhere, the window
    variance 0 (C at its least)."""
    w = known.reshape(known.shape + (1,) * (values.ndim - 2)).astype(np.float64)
    count = w.sum(axis=0)
    enough = count >= 2
    safe = np.maximum(count, 1.0)
    mean = (w * values).sum(axis=0) / safe
    var_trial = (w * (values - mean) ** 2).sum(axis=0) / safe
    # per demonstration, the window variance over its known frames of the window
    inside = uniform_filter1d(w, size=window, axis=1, mode="nearest")
    m1 = uniform_filter1d(w * values, size=window, axis=1, mode="nearest")
    m2 = uniform_filter1d(w * values**2, size=window, axis=1, mode="nearest")
    filled = inside > 0.5
    local = np.where(
        filled,
        np.maximum(m2 / np.maximum(inside, 1e-12) - (m1 / np.maximum(inside, 1e-12)) ** 2, 0.0),
        0.0,
    )
    usable = w * filled
    var_win = (usable * local).sum(axis=0) / np.maximum(usable.sum(axis=0), 1.0)
    enough = np.broadcast_to(enough, var_trial.shape)
    worst = np.where(enough, var_trial, 0.0).max(axis=0, keepdims=True)
    mean = np.where(enough, mean, 0.0)
    var_trial = np.where(enough, var_trial, worst)
    var_win = np.where(enough, var_win, 0.0)
    return np.asarray(mean), np.asarray(var_trial), np.asarray(var_win)
