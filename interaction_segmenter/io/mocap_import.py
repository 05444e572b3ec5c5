"""A motion-capture take (`io.mocap_files`) as the scene's bodies: metres, Z up, stamps, gaps.

API
---
``ImportOptions(up="auto", rename={}, rigid={}, hands={}, start_time=0.0)``
    ``up``: the file's up axis, ``"y"``, ``"z"`` or ``"auto"`` (what the file says: Motive is
    Y-up, Vicon Z-up, a C3D its POINT:Y_SCREEN, else Z); ``rename``: file name -> body name
    (``--map``); ``rigid``: body name -> the file's markers that form it (three or more, its
    orientation from their shape); ``hands``: hand name -> its finger bodies.
``to_bodies(take, options) -> Imported``
    Every body as `BodySamples` (the frames where it is seen; a gap is no sample, as a live
    driver sends none), the scene skeleton naming every body, and one report line per body.

Conventions (stated in the report and the skeleton): positions in metres; a Y-up world is
turned into the scene's Z-up one by +90 degrees about X ((x, y, z) -> (x, -z, y)), the
bodies' own axes unchanged (q -> q_x(90) * q); stamps are ``start_time`` plus the time since
the take's first frame. A single marker has no orientation: its quaternion is the identity
and the skeleton says so.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import BodySamples, FloatArray, Scene
from interaction_segmenter.io.mocap_files import MocapTake
from interaction_segmenter.io.scene import MAX_BODIES, ROS_NAME_TOKEN

POSE_TOPIC = "/mocap/{body}/pose"
Y_UP_TO_Z_UP = Rotation.from_euler("x", 90, degrees=True)


@dataclass
class ImportOptions:
    up: str = "auto"
    rename: dict[str, str] = field(default_factory=dict)
    rigid: dict[str, tuple[str, ...]] = field(default_factory=dict)
    hands: dict[str, tuple[str, ...]] = field(default_factory=dict)
    start_time: float = 0.0


@dataclass
class Imported:
    scene: Scene
    bodies: dict[str, BodySamples]
    point_bodies: tuple[str, ...]  # single markers: position only
    report: list[str]
    up_axis: str


def body_name(name: str) -> str:
    """A file's body or marker name as a ROS name token (``Hand:Thumb`` -> ``Hand_Thumb``)."""
    token = re.sub(r"[^A-Za-z0-9_]", "_", name.strip())
    if not token or not re.match(r"[A-Za-z_]", token[0]):
        token = f"_{token}"
    return token


def _kabsch(reference: FloatArray, frames: FloatArray) -> FloatArray:
    """Rotations (T, 3, 3) that best carry the centred `reference` (K, 3) onto each frame's
    centred markers (T, K, 3) in the least-squares sense (Kabsch, reflection excluded)."""
    covariance = np.einsum("ki,tkj->tij", reference, frames)
    u, _, vt = np.linalg.svd(covariance)
    d = np.sign(np.linalg.det(np.einsum("tij,tjk->tik", u, vt)))
    correction = np.ones((len(frames), 3))
    correction[:, 2] = d
    return np.einsum("tji,tj,tkj->tik", vt, correction, u)


def rigid_from_markers(markers: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Position (centroid) and orientation of a marker cluster (T, K, 3), K >= 3; identity
    orientation at the first frame where every marker is seen; NaN where one is missing."""
    seen = np.isfinite(markers).all(axis=(1, 2))
    positions = np.full((len(markers), 3), np.nan)
    quaternions = np.full((len(markers), 4), np.nan)
    if not seen.any():
        return positions, quaternions
    centroids = markers[seen].mean(axis=1)
    centred = markers[seen] - centroids[:, None, :]
    reference = centred[0]
    if np.linalg.matrix_rank(reference - reference.mean(axis=0), tol=1e-9) < 2:
        raise UserFacingError("the markers of a rigid body lie on one line: no orientation")
    positions[seen] = centroids
    quaternions[seen] = Rotation.from_matrix(_kabsch(reference, centred)).as_quat()
    return positions, quaternions


def _up_axis(take: MocapTake, up: str) -> str:
    if up not in ("auto", "y", "z"):
        raise UserFacingError(f"--up {up!r}: expected auto, y or z")
    return (take.up_axis or "z") if up == "auto" else up


def _gaps(seen: np.ndarray, rate_hz: float) -> str:
    missing = int((~seen).sum())
    if missing == 0:
        return "no gap"
    edges = np.diff(np.concatenate([[0], (~seen).astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    longest = int((ends - starts).max())
    return (
        f"{missing} frames missing in {len(starts)} gaps, the longest "
        f"{longest / rate_hz:.3f} s ({longest} frames)"
    )


def to_bodies(take: MocapTake, options: ImportOptions) -> Imported:
    up = _up_axis(take, options.up)
    unknown = set(options.rename) - set(take.rigid_positions) - set(take.markers)
    if unknown:
        raise UserFacingError(
            f"--map names {', '.join(sorted(unknown))}: not in {take.source} "
            f"(it has {', '.join(sorted([*take.rigid_positions, *take.markers])[:20])})"
        )
    raw: dict[str, tuple[FloatArray, FloatArray | None]] = {}
    for name, positions in take.rigid_positions.items():
        raw[options.rename.get(name, body_name(name))] = (
            positions,
            take.rigid_quaternions[name],
        )
    used: set[str] = set()
    for body, members in options.rigid.items():
        missing = [m for m in members if m not in take.markers]
        if missing:
            raise UserFacingError(f"--rigid {body}: no marker {', '.join(missing)} in the file")
        if len(members) < 3:
            raise UserFacingError(f"--rigid {body}: needs three markers or more")
        try:
            raw[body] = rigid_from_markers(np.stack([take.markers[m] for m in members], axis=1))
        except UserFacingError as error:
            raise UserFacingError(f"--rigid {body}: {error}") from error
        used.update(members)
    for name, positions in take.markers.items():
        if name not in used:
            raw[options.rename.get(name, body_name(name))] = (positions, None)
    if len(raw) != len(take.rigid_positions) + len(options.rigid) + len(take.markers) - len(used):
        raise UserFacingError("two bodies of the file get one name: rename one with --map")
    if not raw:
        raise UserFacingError(f"{take.source}: no rigid body and no labelled marker")
    if len(raw) > MAX_BODIES:
        raise UserFacingError(f"{take.source}: {len(raw)} bodies: at most {MAX_BODIES}")
    for name in raw:
        if not ROS_NAME_TOKEN.fullmatch(name):
            raise UserFacingError(f"body name {name!r} is not a ROS name token (--map it)")
    if not math.isfinite(options.start_time) or options.start_time < 0:
        raise UserFacingError(f"--start-time {options.start_time}: a time >= 0 in seconds")

    report = [
        f"{take.format} {take.source}: {len(take.times)} frames at {take.rate_hz:g} Hz, "
        f"{take.times[-1]:.2f} s; lengths x {take.metres_per_unit:g} to metres; "
        + ("Y-up turned to Z-up ((x, y, z) -> (x, -z, y))" if up == "y" else "Z-up kept"),
        *take.notes,
    ]
    bodies: dict[str, BodySamples] = {}
    points: list[str] = []
    for name, (positions, quaternions) in raw.items():
        metres = positions * take.metres_per_unit
        point = quaternions is None
        if quaternions is None:
            points.append(name)
            quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (len(metres), 1))
        norms = np.linalg.norm(quaternions, axis=1)
        seen = np.isfinite(metres).all(axis=1) & np.isfinite(quaternions).all(axis=1)
        seen &= norms > 1e-6  # Motive writes 0 0 0 0 for a body it lost
        q = quaternions[seen] / norms[seen, None]
        p = metres[seen]
        if up == "y":
            p = Y_UP_TO_Z_UP.apply(p) if len(p) else p
            if len(q) and not point:  # a marker's identity stays: it has no orientation
                q = (Y_UP_TO_Z_UP * Rotation.from_quat(q)).as_quat()
        bodies[name] = BodySamples(
            stamps=options.start_time + take.times[seen],
            positions=np.ascontiguousarray(p, dtype=np.float64),
            quaternions=np.ascontiguousarray(q, dtype=np.float64),
        )
        kind = "single marker (position only)" if point else "rigid body"
        report.append(f"  {name}: {kind}, {_gaps(seen, take.rate_hz)}")
        if not seen.any():
            report[-1] += ": never seen, left out of the bag"
    fingers = {f for members in options.hands.values() for f in members}
    not_bodies = sorted(fingers - set(raw))
    if not_bodies:
        raise UserFacingError(f"--hand names {', '.join(not_bodies)}: no such body")
    scene = Scene(
        rate_hz=float(take.rate_hz),
        pose_topic=POSE_TOPIC,
        hands={hand: tuple(members) for hand, members in options.hands.items()},
        objects=tuple(name for name in raw if name not in fingers),
        point_bodies=tuple(points),
    )
    return Imported(scene, bodies, tuple(points), report, up)
