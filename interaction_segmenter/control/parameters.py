"""Parameters per reference frame and per frame of a resampled demonstration.

For each reference o_i (``world``, every object, and the held tool's own frame ``end_effector``):
the distance D_i from o_i's origin to the end effector, the end-effector position P_x,y,z and the
force F_x,y,z expressed in o_i's frame;
extensions: the orientation O (rotation vector of the end effector relative to o_i, measured
from the demonstrations' mean relative orientation so it stays away from the +-pi wrap), the
torque T in o_i's frame, the end-effector velocity V relative to o_i in o_i's frame, and the
total tactile pressure (frame-independent). Everything is computed for every reference; which
variables compete for an axis is decided by the settings' extensions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from interaction_segmenter.control.demo import DemoFrames

FloatArray = NDArray[np.float64]

WORLD = "world"
# The held tool's own frame (the end effector's orientation, the world's origin): the frame of
# a force sensor on the flange. A frame for force only (segmentation.py); the live node knows
# its orientation from the end-effector pose.
TOOL = "end_effector"
AXES = ("x", "y", "z")
VARIABLES = (
    "D",
    *(f"P{a}" for a in AXES),
    *(f"F{a}" for a in AXES),
    *(f"O{a}" for a in AXES),
    *(f"T{a}" for a in AXES),
    *(f"V{a}" for a in AXES),
    "tactile",
)
VARIABLE_INDEX = {name: i for i, name in enumerate(VARIABLES)}


def references_of(frames: DemoFrames) -> tuple[str, ...]:
    return (WORLD, *sorted(frames.objects))


def reference_rotation(frames: DemoFrames, reference: str) -> tuple[FloatArray, Rotation]:
    """Origin (T, 3) and orientation of `reference` at every frame."""
    n = frames.n_frames
    if reference == WORLD:
        return np.zeros((n, 3)), Rotation.from_quat(np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)))
    if reference == TOOL:
        return np.zeros((n, 3)), Rotation.from_quat(frames.ee_quaternions)
    positions, quaternions = frames.objects[reference]
    return positions, Rotation.from_quat(quaternions)


def nominal_orientations(
    demos: Sequence[DemoFrames], references: Sequence[str]
) -> dict[str, FloatArray]:
    """Per reference, the mean orientation of the end effector relative to it (quaternion)."""
    nominal = {}
    for reference in references:
        relatives = []
        for frames in demos:
            _, rotation = reference_rotation(frames, reference)
            relatives.append((rotation.inv() * Rotation.from_quat(frames.ee_quaternions)).as_quat())
        nominal[reference] = Rotation.from_quat(np.concatenate(relatives)).mean().as_quat()
    return nominal


def frame_parameters(
    frames: DemoFrames, references: Sequence[str], nominal: dict[str, FloatArray]
) -> FloatArray:
    """(T, R, V) every variable of VARIABLES in every reference frame."""
    n = frames.n_frames
    out = np.zeros((n, len(references), len(VARIABLES)))
    ee_rotation = Rotation.from_quat(frames.ee_quaternions)
    tactile = frames.tactile.sum(axis=1) if frames.tactile.shape[1] else np.zeros(n)
    dt = 1.0 / (frames.times[1] - frames.times[0]) if n > 1 else 1.0
    for r, reference in enumerate(references):
        origin, rotation = reference_rotation(frames, reference)
        inverse = rotation.inv()
        position = inverse.apply(frames.ee_positions - origin)
        relative = Rotation.from_quat(nominal[reference]).inv() * inverse * ee_rotation
        out[:, r, VARIABLE_INDEX["D"]] = np.linalg.norm(position, axis=1)
        out[:, r, 1:4] = position
        out[:, r, 4:7] = inverse.apply(frames.force)
        out[:, r, 7:10] = relative.as_rotvec()
        out[:, r, 10:13] = inverse.apply(frames.torque)
        out[:, r, 13:16] = np.gradient(position, axis=0) * dt if n > 1 else 0.0
        out[:, r, VARIABLE_INDEX["tactile"]] = tactile
    return out
