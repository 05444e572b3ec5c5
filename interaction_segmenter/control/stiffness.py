"""Stiffness profile from the criterion: lambda = C(P) - C(F) per axis, Kd = Kb * lambda*.

lambda* is min-max normalised over time *jointly over the three translational axes* (and
separately over the three rotational ones, lambda = C(O) - C(T)), not per axis: normalising each
axis on its own would stretch an axis that is force-driven all along to the full range and lose
the comparison between axes that says which one must be soft. Kd is clamped to [k_min, k_max]
(N/m, Nm/rad); the damping ratio is constant. Without the torque extension the rotational
lambda is C(O) alone.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.criterion import min_max
from interaction_segmenter.control.parameters import AXES, VARIABLE_INDEX
from interaction_segmenter.control.segmentation import ALL_AXES, Segment
from interaction_segmenter.control.settings import ControlSettings

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def stiffness_profile(
    criterion: FloatArray,
    reference_index: IntArray,
    settings: ControlSettings,
    force_allowed: NDArray[np.bool_] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(T, 6) lambda and (T, 6) clamped stiffness [x y z rx ry rz] in the chosen frame.

    Where force is not a candidate on an axis (`force_allowed` False: no steady press along
    it), C(F) counts as -1, its least value: the axis is not force-controlled there, so its
    stiffness follows C(P) alone, as its mode does."""
    t = np.arange(len(reference_index))

    def c(name: str) -> FloatArray:
        return np.asarray(criterion[t, reference_index, VARIABLE_INDEX[name]])

    lam = np.zeros((len(t), 6))
    for i, axis in enumerate(AXES):
        force = c("F" + axis)
        if force_allowed is not None:
            force = np.where(force_allowed[:, i], force, -1.0)
        lam[:, i] = c("P" + axis) - force
        lam[:, 3 + i] = c("O" + axis) - (c("T" + axis) if "torque" in settings.extensions else 0.0)
    stiffness = np.zeros_like(lam)
    for block, base, low, high in (
        (
            slice(0, 3),
            settings.k_base_translation,
            settings.k_min_translation,
            settings.k_max_translation,
        ),
        (slice(3, 6), settings.k_base_rotation, settings.k_min_rotation, settings.k_max_rotation),
    ):
        normalised = min_max(lam[:, block].reshape(-1, 1)).reshape(-1, 3)
        stiffness[:, block] = np.clip(base * normalised, low, high)
    return lam, stiffness


def segment_stiffness(times: FloatArray, stiffness: FloatArray, segments: list[Segment]) -> None:
    """Per segment the median of the profile inside it (already within the clamps)."""
    for seg in segments:
        inside = (times >= seg.t_start) & (times <= seg.t_end)
        values = np.median(stiffness[inside], axis=0)
        seg.stiffness = {axis: float(v) for axis, v in zip(ALL_AXES, values, strict=True)}
