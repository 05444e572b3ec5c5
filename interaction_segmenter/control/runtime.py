"""The controller as the live node runs it, without ROS: inputs in, setpoints out.

`ControllerRuntime` keeps the latest end-effector pose, wrench, tactile and object poses
(times are arrival times on the node's clock), estimates the wrench bias from the first
``bias_window_s`` of wrench samples (as `learn` does), builds the alignment features of
`learn.AlignmentFeatures`, steps the `ProgressTracker` at the controller's own rate and turns
progress into setpoints with the `StiffnessScheduler`. Inputs older than ``stale_timeout_s``
(no end-effector pose, or no wrench while the controller uses force) make the setpoint the safe
stiffness; so does the warm-up before the bias is known. A wrench sample that repeats the
previous one exactly (a stalled driver) does not count as fresh.

`segment_new_demo` is the offline counterpart for a demonstration that was not learned from:
the whole demonstration aligned to the reference by banded DTW and the segments mapped onto
its clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.demo import DemoInput, resample_demo
from interaction_segmenter.control.dtw import band_frames, dtw_path
from interaction_segmenter.control.learn import map_segments
from interaction_segmenter.control.model_file import ControllerModel
from interaction_segmenter.control.segmentation import Segment
from interaction_segmenter.control.tracker import (
    Limits,
    ProgressTracker,
    Setpoint,
    StiffnessScheduler,
)

FloatArray = NDArray[np.float64]


@dataclass
class RuntimeStatus:
    setpoint: Setpoint
    progress: int
    reference_time: float
    stale_reasons: list[str] = field(default_factory=list)


class ControllerRuntime:
    def __init__(self, model: ControllerModel, limits: Limits, stale_timeout_s: float) -> None:
        self.model = model
        self.limits = limits
        self.stale_timeout_s = stale_timeout_s
        self.tracker = ProgressTracker(model.reference_features)
        self.scheduler = StiffnessScheduler(model.segments, limits)
        self.step_period = 1.0 / model.settings.rate_hz
        self.objects = model.features.objects
        self.reset()

    def reset(self) -> None:
        self.tracker.reset()
        self.scheduler = StiffnessScheduler(self.model.segments, self.limits)
        self.ee: tuple[float, FloatArray, FloatArray] | None = None  # time, position, quat
        self.wrench: tuple[float, FloatArray] | None = None
        self.last_wrench_values: FloatArray | None = None
        self.tactile_time: float | None = None
        self.object_poses: dict[str, tuple[float, FloatArray]] = {}
        self.bias_samples: list[FloatArray] = []
        self.bias: FloatArray | None = None
        self.first_wrench_time: float | None = None
        self.last_step_time: float | None = None
        self.last_step_position: FloatArray | None = None
        self.counts = {
            "poses": 0,
            "wrenches": 0,
            "repeated_wrenches": 0,
            "tactile": 0,
            "rejected": 0,
        }

    # --- inputs ---------------------------------------------------------------------

    def on_end_effector(self, now: float, position: FloatArray, quaternion: FloatArray) -> None:
        norm = float(np.linalg.norm(quaternion))
        if not (np.isfinite(position).all() and np.isfinite(quaternion).all() and norm > 1e-9):
            self.counts["rejected"] += 1
            return
        self.ee = (now, np.asarray(position, float), np.asarray(quaternion, float) / norm)
        self.counts["poses"] += 1

    def on_object(self, name: str, now: float, position: FloatArray) -> None:
        if name in self.objects and np.isfinite(position).all():
            self.object_poses[name] = (now, np.asarray(position, float))

    def on_wrench(self, now: float, values: FloatArray) -> bool:
        """Returns True when the sample is fresh (not a repeat, finite)."""
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (6,) or not np.isfinite(values).all():
            self.counts["rejected"] += 1
            return False
        if self.last_wrench_values is not None and np.array_equal(values, self.last_wrench_values):
            self.counts["repeated_wrenches"] += 1
            return False
        self.last_wrench_values = values
        self.counts["wrenches"] += 1
        if self.bias is None:
            if self.first_wrench_time is None:
                self.first_wrench_time = now
            if now - self.first_wrench_time <= self.model.settings.bias_window_s:
                self.bias_samples.append(values)
            else:
                self.bias = np.median(np.stack(self.bias_samples), axis=0)
        self.wrench = (now, values)
        return True

    def on_tactile(self, now: float) -> None:
        self.tactile_time = now
        self.counts["tactile"] += 1

    # --- output ---------------------------------------------------------------------

    def stale_reasons(self, now: float) -> list[str]:
        reasons = []
        if self.ee is None or now - self.ee[0] > self.stale_timeout_s:
            reasons.append("no end-effector pose")
        if self.wrench is None or now - self.wrench[0] > self.stale_timeout_s:
            reasons.append("no wrench")
        elif self.bias is None:
            reasons.append("estimating the wrench bias")
        missing = [o for o in self.objects if o not in self.object_poses]
        if missing:
            reasons.append(f"object never seen: {', '.join(missing)}")
        return reasons

    def features(self, now: float) -> FloatArray | None:
        if self.ee is None or self.wrench is None or self.bias is None:
            return None
        _, position, quaternion = self.ee
        force = rotate(quaternion, (self.wrench[1] - self.bias)[:3])
        velocity = np.zeros(3)
        if self.last_step_position is not None and self.last_step_time is not None:
            dt = now - self.last_step_time
            if dt > 0:
                velocity = (position - self.last_step_position) / dt
        objects = {
            name: (pose[1][None, :], np.zeros((1, 4))) for name, pose in self.object_poses.items()
        }
        raw = self.model.features.raw(position[None, :], velocity[None, :], force[None, :], objects)
        return self.model.features.normalise(raw)[0]

    def update(self, now: float) -> RuntimeStatus:
        reasons = self.stale_reasons(now)
        stale = bool(reasons)
        if not stale and (
            self.last_step_time is None or now - self.last_step_time >= 0.999 * self.step_period
        ):
            row = self.features(now)
            if row is not None:
                self.tracker.step(row)
                assert self.ee is not None
                self.last_step_time, self.last_step_position = now, self.ee[1]
        progress = self.tracker.progress
        reference_time = float(self.model.times[progress])
        setpoint = self.scheduler.update(now, reference_time, stale)
        return RuntimeStatus(setpoint, progress, reference_time, reasons)


def rotate(quaternion: FloatArray, vector: FloatArray) -> FloatArray:
    """v rotated by the unit quaternion (x, y, z, w): v + 2 w (u x v) + 2 u x (u x v). Written
    out because building a scipy Rotation costs more than the rest of an update."""
    u, w = quaternion[:3], quaternion[3]
    uv = np.cross(u, vector)
    return np.asarray(vector + 2.0 * w * uv + 2.0 * np.cross(u, uv))


def segment_new_demo(model: ControllerModel, demo: DemoInput) -> list[Segment]:
    """Offline: the model's segments on a new demonstration's own clock (banded DTW)."""
    frames = resample_demo(demo, model.settings.rate_hz, model.settings.bias_window_s)
    rows = model.features(frames)
    window = band_frames(len(model.reference_features), model.settings.dtw_band)
    _, path = dtw_path(model.reference_features, rows, window)
    return map_segments(model.segments, path, model.times, frames.times)
