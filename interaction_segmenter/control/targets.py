"""Targets beside the stiffness: a target wrench on the force axes and a target pose.

Per segment (`force_model.ForceModel`), the segment ``path_lookahead_s`` ahead of the tracked
progress (the targets lead: at the end of a reach the contact segment's force target presses
already, so a surface lower than in the demonstrations is still found):

* **target wrench** — on every force axis a of the segment, the GMR of the learned force given
  the current speed along the surface (the plane orthogonal to a, in the segment's reference
  frame). The learned force is what the sensor measured, the surface's push on the tool; the
  target is what the robot must apply to the surface, its opposite: w_o = -f(v) e_a in the
  reference frame o, rotated into the compliance frame c (R_c^T R_o, as the stiffness). This is
  FZI's convention: its compliance controller drives K e + w_sensor + w_target to zero, so at
  rest w_sensor = -w_target. Torques are not learned: zero.
* **target pose** — position, in a reaching segment with a SEDS field (`control.reaching`):
  p + clip(f(p)) h, the field's velocity at the measured position over the horizon h; else, on
  the position axes, the reference path (the demonstrations' mean, in o) at the demonstrated
  pace from when the tracker entered the segment (`runtime.ControllerRuntime.path_frame`), or
  the segment's attractor (its mean end point in o) for a file without a path; on the force
  axes the measured position (the spring does not fight the force target there); into the
  world through o's tracked pose. Orientation: the end effector's, latched when the segment
  began (held through it). The position moves at most ``max_speed_mps`` and stays within
  ``max_offset_m`` of the measured position, so the spring force a stiff axis can build is
  bounded by k_max * max_offset_m.

`WrenchGuard` and `PoseGuard` are the last steps before a target reaches a robot, as
`guard.SetpointGuard` is for the stiffness: finite or a fault, clamped to the rated force
(the norm), rate-limited on a steady clock. Safe: zero wrench at once; the measured pose held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.force_model import ForceModel, surface_speed
from interaction_segmenter.control.frames import quaternion_matrix
from interaction_segmenter.control.guard import steady_step

FloatArray = NDArray[np.float64]
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class TargetLimits:
    max_force_n: float = 30.0  # rated target force (norm), N
    max_force_rate: float = 100.0  # N per second
    max_offset_m: float = 0.05  # target position from the measured one, m
    max_speed_mps: float = 0.25  # how fast the target position may move, m/s
    reach_horizon_s: float = 0.1  # reaching segments with SEDS: target p + clip(v) * this
    path_lookahead_s: float = 0.2  # the targets come from the segment this far ahead

    def __post_init__(self) -> None:
        names = ("max_force_n", "max_force_rate", "max_offset_m", "max_speed_mps")
        for name in (*names, "reach_horizon_s", "path_lookahead_s"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")


def clip_norm(vector: FloatArray, limit: float) -> FloatArray:
    """`vector` shortened to norm `limit` if longer; finite for any finite input (the norm of
    values near the float maximum overflows: the direction is taken from the scaled vector)."""
    largest = float(np.abs(vector).max(initial=0.0))
    if largest == 0.0:
        return vector
    unit = vector / largest
    norm = largest * float(np.linalg.norm(unit))
    return vector if norm <= limit else unit * (limit / float(np.linalg.norm(unit)))


@dataclass
class WrenchGuard:
    limits: TargetLimits
    current: FloatArray = field(init=False)
    last_time: float | None = field(init=False, default=None)
    counts: dict[str, int] = field(init=False)

    def __post_init__(self) -> None:
        self.current = np.zeros(3)
        self.counts = {"wrench_faults": 0, "wrench_clamped": 0}

    def apply(self, proposed: FloatArray | None, now: float) -> tuple[FloatArray, str | None]:
        """(6,) force and zero torque to send for a proposed (3,) force; None: the safe zero."""
        dt, self.last_time, _ = steady_step(now, self.last_time)
        fault = None
        if proposed is None:
            self.current = np.zeros(3)
            return np.zeros(6), None
        target = np.asarray(proposed, dtype=np.float64)
        if target.shape != (3,) or not np.isfinite(target).all():
            self.counts["wrench_faults"] += 1
            self.current = np.zeros(3)
            return np.zeros(6), f"non-finite or malformed target force {target!r}"
        clipped = clip_norm(target, self.limits.max_force_n)
        if clipped is not target:
            self.counts["wrench_clamped"] += 1
        target = clipped
        step = clip_norm(target - self.current, self.limits.max_force_rate * dt)
        self.current = clip_norm(self.current + step, self.limits.max_force_n)
        return np.concatenate([self.current, np.zeros(3)]), fault


@dataclass
class PoseGuard:
    limits: TargetLimits
    current: FloatArray | None = field(init=False, default=None)
    last_time: float | None = field(init=False, default=None)
    counts: dict[str, int] = field(init=False)

    def __post_init__(self) -> None:
        self.counts = {"pose_target_faults": 0, "pose_target_limited": 0}

    def apply(
        self, proposed: FloatArray | None, measured: FloatArray | None, now: float
    ) -> tuple[FloatArray | None, str | None]:
        """The (3,) target position to send: the proposal moved at most max_speed * dt and kept
        within max_offset of `measured`; None proposed: hold `measured` (the safe target); no
        measured position: nothing to send (None)."""
        dt, self.last_time, _ = steady_step(now, self.last_time)
        if measured is None or not np.isfinite(measured).all():
            self.current = None
            return None, None
        measured = np.asarray(measured, dtype=np.float64)
        if proposed is None:
            self.current = measured.copy()
            return self.current.copy(), None
        target = np.asarray(proposed, dtype=np.float64)
        if target.shape != (3,) or not np.isfinite(target).all():
            self.counts["pose_target_faults"] += 1
            self.current = measured.copy()
            return self.current.copy(), f"non-finite or malformed target position {target!r}"
        start = measured if self.current is None else self.current
        moved = start + clip_norm(target - start, self.limits.max_speed_mps * dt)
        held = measured + clip_norm(moved - measured, self.limits.max_offset_m)
        if float(np.abs(held - target).max()) > 1e-9:
            self.counts["pose_target_limited"] += 1
        self.current = held
        return held.copy(), None


def target_force(model: ForceModel, modes: dict[str, str], velocity_ref: FloatArray) -> FloatArray:
    """(3,) force the robot should apply, in the reference frame: -GMR(speed) on force axes."""
    out = np.zeros(3)
    for a, axis in enumerate(AXES):
        regression = model.regressions.get(axis)
        if modes.get(axis) != "force" or regression is None:
            continue
        speed = float(surface_speed(velocity_ref, a))
        out[a] = -float(regression.predict(speed)[0])
    return out


def target_position(
    goal: FloatArray,
    modes: dict[str, str],
    ee_position: FloatArray,
    origin: FloatArray,
    reference_quaternion: FloatArray,
    follow_force_axes: bool = True,
) -> FloatArray:
    """(3,) world target position: `goal` (reference frame) on position axes, the measured
    position on force axes (unless `follow_force_axes` is False: the goal there too), into the
    world."""
    rotation = quaternion_matrix(reference_quaternion)
    local = rotation.T @ (ee_position - origin)
    follow = [follow_force_axes and modes.get(axis) == "force" for axis in AXES]
    goal = np.where(follow, local, goal)
    return np.asarray(origin + rotation @ goal)
