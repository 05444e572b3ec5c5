"""Shared pieces of the simulators: minimum-jerk profiles, rigid poses, smooth noise.

Poses are 4x4 homogeneous matrices (float64) inside the simulators: the frame loops compose
many small transforms per frame, and plain matrix products are far cheaper there than
building a `scipy.spatial.transform.Rotation` per call. Conversions to and from quaternions
happen in bulk with `Rotation` at the edges.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]

UP = np.array([0.0, 0.0, 1.0])


def minimum_jerk(progress: FloatArray | float) -> FloatArray:
    """Flash & Hogan's minimum-jerk time scaling s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5.

    Zero velocity and acceleration at both ends: the bell-shaped speed profile of human
    point-to-point reaches.
    """
    tau = np.clip(np.asarray(progress, dtype=np.float64), 0.0, 1.0)
    return np.asarray(tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2), dtype=np.float64)


def lift_bump(progress: float) -> float:
    """A smooth 0 -> 1 -> 0 bump (peak at the middle, zero slope at both ends)."""
    s = min(max(progress, 0.0), 1.0)
    return 16.0 * s * s * (1.0 - s) * (1.0 - s)


_IDENTITY_3 = np.eye(3)
_IDENTITY_4 = np.eye(4)


def make_pose(rotation: FloatArray, position: FloatArray) -> FloatArray:
    pose = _IDENTITY_4.copy()
    pose[:3, :3] = rotation
    pose[:3, 3] = position
    return pose


def invert_pose(pose: FloatArray) -> FloatArray:
    inverse = _IDENTITY_4.copy()
    rotation_t = pose[:3, :3].T
    inverse[:3, :3] = rotation_t
    inverse[:3, 3] = -rotation_t @ pose[:3, 3]
    return inverse


def rotation_about_z(angle: float) -> FloatArray:
    return np.asarray(Rotation.from_euler("z", angle).as_matrix(), dtype=np.float64)


def rotvec_matrix(rotvec: FloatArray) -> FloatArray:
    """Rotation matrix of a rotation vector (Rodrigues' formula).

    Hand-written because it runs several times per simulated frame on single vectors,
    where a `Rotation` object costs ~20 us per call; bulk conversions use `Rotation`.
    """
    angle = math.sqrt(float(rotvec @ rotvec))
    if angle < 1e-12:
        return _IDENTITY_3.copy()
    axis = rotvec / angle
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    result: FloatArray = (
        _IDENTITY_3 + math.sin(angle) * cross + (1.0 - math.cos(angle)) * (cross @ cross)
    )
    return result


def rotation_angle(rotation: FloatArray) -> float:
    """Angle (radians) of a rotation matrix."""
    cosine = (np.trace(rotation) - 1.0) / 2.0
    return float(np.arccos(np.clip(cosine, -1.0, 1.0)))


class PoseInterpolator:
    """Straight-line position and constant-axis rotation (slerp) between two poses."""

    def __init__(self, start: FloatArray, end: FloatArray) -> None:
        self.start = start.copy()
        self.end = end.copy()
        relative = start[:3, :3].T @ end[:3, :3]
        self._rotvec = np.asarray(Rotation.from_matrix(relative).as_rotvec(), dtype=np.float64)

    @property
    def angle(self) -> float:
        return float(np.linalg.norm(self._rotvec))

    def at(self, s: float) -> FloatArray:
        pose = _IDENTITY_4.copy()
        pose[:3, :3] = self.start[:3, :3] @ rotvec_matrix(s * self._rotvec)
        pose[:3, 3] = (1.0 - s) * self.start[:3, 3] + s * self.end[:3, 3]
        return pose


def smooth_noise(
    rng: np.random.Generator,
    n_samples: int,
    n_dims: int,
    sample_rate_hz: float,
    cutoff_hz: float,
    std: float,
) -> FloatArray:
    """Gaussian noise low-pass filtered below `cutoff_hz` (zero phase), scaled to `std`.

    Models the coloured noise of real trackers (their internal filters) and the slow drift
    of a resting hand, rather than white noise only.
    """
    if n_samples == 0 or std == 0.0:
        return np.zeros((n_samples, n_dims))
    white = rng.standard_normal((n_samples + 64, n_dims))
    normalized_cutoff = min(cutoff_hz / (sample_rate_hz / 2.0), 0.99)
    sos = butter(2, normalized_cutoff, output="sos")
    filtered = sosfiltfilt(sos, white, axis=0)[32 : 32 + n_samples]
    scale = filtered.std(axis=0)
    scale[scale == 0.0] = 1.0
    return np.asarray(filtered / scale * std, dtype=np.float64)


def matrices_to_arrays(poses: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(..., 4, 4) poses -> positions (..., 3) and sign-continuous quaternions (..., 4) xyzw.

    Along the second-to-last axis of the result (time), the quaternion sign is chosen to
    stay continuous, so ideal tracks are smooth in quaternion space too.
    """
    shape = poses.shape[:-2]
    flat = poses.reshape(-1, 4, 4)
    positions = flat[:, :3, 3].reshape((*shape, 3))
    quaternions = Rotation.from_matrix(flat[:, :3, :3]).as_quat().reshape((*shape, 4))
    if len(shape) >= 1 and shape[-1] > 1:
        dots = np.sum(quaternions[..., 1:, :] * quaternions[..., :-1, :], axis=-1)
        flips = np.cumsum(dots < 0.0, axis=-1) % 2 == 1
        quaternions[..., 1:, :][flips] *= -1.0
    return np.asarray(positions, dtype=np.float64), np.asarray(quaternions, dtype=np.float64)


def sign_continuous(quaternions: FloatArray) -> FloatArray:
    """The same rotations (N, 4) with the sign chosen so consecutive rows never jump."""
    out = np.asarray(quaternions, dtype=np.float64).copy()
    if len(out) > 1:
        dots = np.sum(out[1:] * out[:-1], axis=1)
        out[1:][np.cumsum(dots < 0.0) % 2 == 1] *= -1.0
    return out


def intervals_from_mask(times: FloatArray, mask: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """Runs of True frames as [first time, last time] intervals."""
    if not mask.any():
        return []
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, ends = edges[0::2], edges[1::2] - 1
    return [(float(times[s]), float(times[e])) for s, e in zip(starts, ends, strict=True)]
