"""Stiffness from the segment's reference object frame into the robot's compliance frame.

A diagonal stiffness K in the reference frame o is, in the compliance frame c, K' = R K R^T with
R = R_c^T R_o the rotation from o to c (R_o, R_c the world orientations of the two frames): the
translational and the rotational 3x3 blocks alike. Robot controllers that take six numbers
(FZI's stiffness.trans_x ... rot_z) get diag(K'); what that drops is reported as the
off-diagonal share ||K' - diag(K')||_F / ||K'||_F. diag(K') is a convex combination of K's
diagonal (the rows of R are unit vectors), so it stays inside any clamps K lies in.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def quaternion_matrix(quaternion: FloatArray) -> FloatArray:
    """The rotation matrix of a unit quaternion (x, y, z, w). Written out: building a scipy
    Rotation per update costs more than the rest of it."""
    x, y, z, w = (float(v) for v in quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def relative_rotation(reference: FloatArray, compliance: FloatArray) -> FloatArray:
    """R taking vectors in the reference frame to the compliance frame (quaternions in the
    world)."""
    return quaternion_matrix(compliance).T @ quaternion_matrix(reference)


def rotate_stiffness(diagonal: FloatArray, rotation: FloatArray) -> tuple[FloatArray, float]:
    """(6,) diag of R K R^T for both blocks, and the largest off-diagonal share of the two."""
    out = np.empty(6)
    loss = 0.0
    for block in (slice(0, 3), slice(3, 6)):
        full = rotation @ np.diag(diagonal[block]) @ rotation.T
        out[block] = np.diag(full)
        norm = float(np.linalg.norm(full))
        if norm > 0:
            loss = max(loss, float(np.linalg.norm(full - np.diag(np.diag(full)))) / norm)
    return out, loss
