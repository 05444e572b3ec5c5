"""The controller as the live node runs it, without ROS: inputs in, guarded setpoints out.

`ControllerRuntime` keeps the latest end-effector pose, wrench, tactile and object poses
(times are arrival times on a steady clock: the node passes time.monotonic(), so a wall clock
or /clock that jumps changes neither the stale fallback nor the ramps), estimates the wrench
bias from the first ``bias_window_s`` of wrench samples (as `learn` does), builds the alignment
features of `learn.AlignmentFeatures`, steps the `ProgressTracker` at the controller's own rate
on the end-effector samples' own clock (their stamps, as the offline resampling does) and
turns progress into setpoints: the segment's stiffness in its reference frame, rotated into the
compliance frame (`control.frames`), through the `SetpointGuard` (finite, clamped,
rate-limited); and the segment's targets (`control.targets`): a target wrench on its force axes
from the GMR force model, in the compliance frame, and a target pose, each through its guard.
Inputs older than ``stale_timeout_s`` (no end-effector pose, or no wrench while the controller
uses force) make the setpoint the safe one (stiffness; zero wrench; the measured pose); so do
the warm-up before the bias is known and a missing orientation of the frames it is rotated
between. A
wrench sample that repeats the previous one exactly (a stalled driver) does not count as fresh;
`control.inputs` drops pose glitches and out-of-range wrenches before they reach the tracker.
No end-effector pose for ``auto_reset_s``: the next run starts from the beginning (`reset`).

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
from interaction_segmenter.control.frames import (
    IDENTITY,
    quaternion_matrix,
    relative_rotation,
    rotate_stiffness,
)
from interaction_segmenter.control.guard import Limits, SetpointGuard
from interaction_segmenter.control.inputs import PoseGate, WrenchGate
from interaction_segmenter.control.learn import map_segments
from interaction_segmenter.control.model_file import ControllerModel
from interaction_segmenter.control.reaching import reach_target
from interaction_segmenter.control.segmentation import Segment
from interaction_segmenter.control.targets import (
    PoseGuard,
    TargetLimits,
    WrenchGuard,
    target_force,
    target_position,
)
from interaction_segmenter.control.tracker import ProgressTracker, SegmentSchedule

FloatArray = NDArray[np.float64]
WORLD = "world"
MAX_STEP_GAP_S = 1.0  # end-effector stamps further apart (or going back): the speed restarts
END_EFFECTOR = "end_effector"


@dataclass
class RuntimeOptions:
    stale_timeout_s: float = 0.2
    compliance_frame: str = END_EFFECTOR  # or "world", or one of the controller's objects
    pose_gate: bool = True
    max_speed_mps: float = 1.0
    pose_tolerance_m: float = 0.005
    pose_reanchor_s: float = 0.25
    max_force_n: float = 200.0
    max_torque_nm: float = 20.0
    auto_reset_s: float = 5.0
    cost_cap: float | None = 4.0  # per feature, z-scored units; None: off
    # False: no target wrench, and the target pose follows the path on the force axes too (the
    # fixed controllers of the closed-loop comparison: position control along the same path)
    force_targets: bool = True
    # the targets' segment ends after its demonstrated duration if the tracker has not left it
    segment_clock: bool = False


@dataclass
class Setpoint:
    stiffness: FloatArray  # (6,) guarded, in the compliance frame
    segment_index: int
    segment: Segment
    stale: bool
    fault: str | None = None  # the guard replaced the proposal by the safe stiffness: why
    off_diagonal: float = 0.0  # share of R K R^T dropped by sending its diagonal
    wrench: FloatArray = field(default_factory=lambda: np.zeros(6))  # compliance frame, guarded
    target_position: FloatArray | None = None  # world, guarded; None: no end-effector pose yet
    target_orientation: FloatArray | None = None  # world quaternion (x, y, z, w)
    target_fault: str | None = None  # a target guard replaced the proposal by the safe one
    target_segment: int = 0  # the segment the targets came from (path_lookahead_s ahead)


@dataclass
class RuntimeStatus:
    setpoint: Setpoint
    progress: int
    reference_time: float
    stale_reasons: list[str] = field(default_factory=list)


class ControllerRuntime:
    def __init__(
        self,
        model: ControllerModel,
        limits: Limits,
        stale_timeout_s: float | None = None,
        options: RuntimeOptions | None = None,
        target_limits: TargetLimits | None = None,
    ) -> None:
        self.model = model
        self.limits = limits
        self.options = options or RuntimeOptions()
        if stale_timeout_s is not None:
            self.options.stale_timeout_s = stale_timeout_s
        self.stale_timeout_s = self.options.stale_timeout_s
        frame = self.options.compliance_frame
        if frame not in (END_EFFECTOR, WORLD, *model.features.objects):
            raise ValueError(
                f"compliance_frame {frame!r}: not end_effector, world or one of the "
                f"controller's objects {list(model.features.objects)}"
            )
        self.tracker = ProgressTracker(model.reference_features, cost_cap=self.options.cost_cap)
        self.schedule = SegmentSchedule(model.segments)
        self.guard = SetpointGuard(limits)
        self.target_limits = target_limits or TargetLimits()
        self.wrench_guard = WrenchGuard(self.target_limits)
        self.pose_guard = PoseGuard(self.target_limits)
        self.force_models = {m.segment_index: m for m in model.force_models}
        self.step_period = 1.0 / model.settings.rate_hz
        self.objects = model.features.objects
        o = self.options
        self.pose_gate = PoseGate(
            o.max_speed_mps, o.pose_tolerance_m, o.pose_reanchor_s, o.pose_gate
        )
        self.wrench_gate = WrenchGate(o.max_force_n, o.max_torque_nm)
        self.counts = {
            "poses": 0,
            "wrenches": 0,
            "repeated_wrenches": 0,
            "tactile": 0,
            "rejected": 0,
            "resets": 0,
            "auto_resets": 0,
        }
        self.reset()
        self.counts["resets"] = 0

    def reset(self) -> None:
        """A new run: progress from the beginning, the wrench bias estimated again. The guard
        keeps its last output (the ramps hold across a reset)."""
        self.tracker.reset()
        self.pose_gate.reset()
        self.ee: tuple[float, FloatArray, FloatArray] | None = None  # time, position, quat
        self.ee_sample_time: float | None = None  # its stamp (arrival time without one)
        self.wrench: tuple[float, FloatArray] | None = None
        self.last_wrench_values: FloatArray | None = None
        self.tactile_time: float | None = None
        self.object_poses: dict[str, tuple[float, FloatArray, FloatArray]] = {}
        self.bias_samples: list[FloatArray] = []
        self.bias: FloatArray | None = None
        self.first_wrench_time: float | None = None
        self.last_step_time: float | None = None
        self.last_step_position: FloatArray | None = None
        self.velocity = np.zeros(3)  # world, from the last two tracker steps
        self.latched: tuple[int, FloatArray] | None = None  # segment, orientation at its start
        self.entered: tuple[int, float] | None = None  # target segment, when the targets entered
        self.tracked: tuple[int, float] | None = None  # the tracker's segment, since when
        self.counts["resets"] += 1

    @property
    def all_counts(self) -> dict[str, int]:
        gates = {**self.pose_gate.counts, **self.wrench_gate.counts}
        targets = {**self.wrench_guard.counts, **self.pose_guard.counts}
        return {**self.counts, **gates, **self.guard.counts, **targets}

    # --- inputs ---------------------------------------------------------------------

    def on_end_effector(
        self,
        now: float,
        position: FloatArray,
        quaternion: FloatArray,
        stamp: float | None = None,
    ) -> None:
        """`stamp`: the sample's header stamp (s) when it has one; only the pose gate uses it."""
        position = np.asarray(position, dtype=np.float64)
        quaternion = np.asarray(quaternion, dtype=np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            norm = float(np.linalg.norm(quaternion))
        if not (np.isfinite(position).all() and np.isfinite(quaternion).all() and norm > 1e-9):
            self.counts["rejected"] += 1
            return
        if self.ee is not None and now - self.ee[0] > self.options.auto_reset_s:
            self.reset()
            self.counts["auto_resets"] += 1
        if not self.pose_gate.accept(now, position, stamp):
            return
        self.ee = (now, position, quaternion / norm)
        self.ee_sample_time = now if stamp is None else stamp
        self.counts["poses"] += 1
        self.step(now)

    def on_object(
        self, name: str, now: float, position: FloatArray, quaternion: FloatArray | None = None
    ) -> None:
        position = np.asarray(position, dtype=np.float64)
        q = IDENTITY if quaternion is None else np.asarray(quaternion, dtype=np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            norm = float(np.linalg.norm(q))
        finite = np.isfinite(position).all() and np.isfinite(q).all()
        if name in self.objects and finite and norm > 1e-9:
            self.object_poses[name] = (now, position, q / norm)
            return
        self.counts["rejected"] += 1

    def on_wrench(self, now: float, values: FloatArray) -> bool:
        """Returns True when the sample is fresh (not a repeat, finite, in range)."""
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (6,) or not np.isfinite(values).all():
            self.counts["rejected"] += 1
            return False
        if not self.wrench_gate.accept(values):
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

    def step(self, now: float) -> None:
        """Advance the tracker by the end-effector sample just accepted, once per step period of
        the samples' own clock (their stamps): samples that queued in transport and arrive in a
        burst still step it as often as they were taken. Not while an input is stale."""
        assert self.ee is not None and self.ee_sample_time is not None
        sample_time = self.ee_sample_time
        if self.last_step_time is not None:
            dt = sample_time - self.last_step_time
            jumped = not 0.0 <= dt <= MAX_STEP_GAP_S  # a stamp jump: restart the speed
            if not jumped and dt < 0.999 * self.step_period:
                return
            if jumped:
                self.last_step_time = self.last_step_position = None
        if self.stale_reasons(now):
            return
        row = self.features(sample_time)
        if row is not None:
            self.tracker.step(row)
            self.last_step_time, self.last_step_position = sample_time, self.ee[1]

    def features(self, sample_time: float) -> FloatArray | None:
        if self.ee is None or self.wrench is None or self.bias is None:
            return None
        _, position, quaternion = self.ee
        force = rotate(quaternion, (self.wrench[1] - self.bias)[:3])
        velocity = np.zeros(3)
        if self.last_step_position is not None and self.last_step_time is not None:
            dt = sample_time - self.last_step_time
            if dt > 0:
                velocity = (position - self.last_step_position) / dt
        self.velocity = velocity
        objects = {
            name: (pose[1][None, :], np.zeros((1, 4))) for name, pose in self.object_poses.items()
        }
        raw = self.model.features.raw(position[None, :], velocity[None, :], force[None, :], objects)
        return self.model.features.normalise(raw)[0]

    def orientation(self, frame: str) -> FloatArray | None:
        if frame == WORLD:
            return IDENTITY
        if frame == END_EFFECTOR:
            return None if self.ee is None else self.ee[2]
        pose = self.object_poses.get(frame)
        return None if pose is None else pose[2]

    def origin(self, frame: str) -> FloatArray:
        pose = self.object_poses.get(frame)
        return np.zeros(3) if pose is None else pose[1]

    def path_frame(self, index: int, now: float) -> int:
        """The frame of segment `index`'s reference path to aim at: its first frame plus the time
        since the tracker entered the segment, at the demonstrated pace (the first frame while
        the targets lead into it, the last one once run through).
        The demonstrations' pace, not the tracked progress: a target that led the progress would
        make the robot lead the demonstration, the tracker follow it and the target lead further
        (seen in the closed loop: the strokes ran 1.6 times too fast, or stalled)."""
        tracked = self.tracked is not None and self.tracked[0] == index
        since = self.tracked[1] if tracked and self.tracked is not None else now
        segment = self.schedule.segments[index]
        times = self.model.times
        first = int(np.searchsorted(times, segment.t_start))
        last = max(first, int(np.searchsorted(times, segment.t_end, side="right")) - 1)
        frame = first + round((now - since) * self.model.settings.rate_hz)
        return int(np.clip(frame, first, min(last, len(times) - 1)))

    def targets(
        self,
        index: int,
        segment: Segment,
        reference: FloatArray,
        compliance: FloatArray,
        now: float,
    ) -> tuple[FloatArray | None, FloatArray | None]:
        """Proposed (force in the compliance frame, world position) of segment `index`."""
        model = self.force_models.get(index)
        if model is None or self.ee is None:
            return None, None
        rotation = quaternion_matrix(reference)
        force = np.zeros(3)
        if self.options.force_targets:
            force = target_force(model, segment.modes, rotation.T @ self.velocity)
        force_compliance = quaternion_matrix(compliance).T @ rotation @ force
        origin = self.origin(segment.reference)
        field = self.model.reaching.get(index)
        if field is not None:
            limits = self.target_limits
            return force_compliance, reach_target(
                field, self.ee[1], origin, reference, limits.max_speed_mps, limits.reach_horizon_s
            )
        goal = model.attractor
        path = self.model.reference_path
        if path is not None:
            goal = path[self.path_frame(index, now)]
        follow = self.options.force_targets
        return force_compliance, target_position(
            goal, segment.modes, self.ee[1], origin, reference, follow
        )

    def update(self, now: float) -> RuntimeStatus:
        if self.ee is not None and now - self.ee[0] > self.options.auto_reset_s:
            self.reset()
            self.counts["auto_resets"] += 1
        reasons = self.stale_reasons(now)
        progress = self.tracker.progress
        reference_time = float(self.model.times[progress])
        index = self.schedule.index(reference_time)
        segment = self.schedule.segments[index]
        reference = self.orientation(segment.reference)
        compliance = self.orientation(self.options.compliance_frame)
        if reference is None or compliance is None:
            reasons.append("no orientation of the reference or the compliance frame")
        off_diagonal = 0.0
        force, position = None, None
        if reasons:
            proposed = self.limits.safe_stiffness
        else:
            assert reference is not None and compliance is not None
            proposed, off_diagonal = rotate_stiffness(
                self.schedule.stiffness(index), relative_rotation(reference, compliance)
            )
            ahead = self.clocked(self.target_segment(progress), now)
            if self.entered is None or self.entered[0] != ahead:
                self.entered = (ahead, now)
            if self.tracked is None or self.tracked[0] != index:
                self.tracked = (index, now)
            ahead_reference = self.orientation(self.schedule.segments[ahead].reference)
            if ahead_reference is not None:
                force, position = self.targets(
                    ahead, self.schedule.segments[ahead], ahead_reference, compliance, now
                )
        guarded = self.guard.apply(proposed, now)
        wrench, wrench_fault = self.wrench_guard.apply(force, now)
        measured = None if self.ee is None else self.ee[1]
        target, pose_fault = self.pose_guard.apply(position, measured, now)
        setpoint = Setpoint(
            guarded.stiffness, index, segment, bool(reasons), guarded.fault, off_diagonal
        )
        setpoint.wrench = wrench
        setpoint.target_position = target
        setpoint.target_orientation = self.target_orientation(index, bool(reasons))
        setpoint.target_fault = wrench_fault or pose_fault
        setpoint.target_segment = self.entered[0] if self.entered else self.target_segment(progress)
        return RuntimeStatus(setpoint, progress, reference_time, reasons)

    def clocked(self, ahead: int, now: float) -> int:
        """With ``segment_clock``: the targets never go back to an earlier segment, and a segment
        that is not a SEDS reach hands them to the next one once the tracker has been in it as
        long as the demonstration was, if it has not moved on by then (a robot holding still
        at the end of its strokes looks like many reference frames, and the tracker may wait
        there for good: seen in the closed loop)."""
        if not self.options.segment_clock or self.entered is None:
            return ahead
        current = self.entered[0]
        if ahead > current:
            return ahead
        if self.tracked is None or self.tracked[0] != current:
            return current  # the tracker is not in it yet: its clock has not started
        segment = self.schedule.segments[current]
        last = len(self.schedule.segments) - 1
        timed = current < last and current not in self.model.reaching
        if timed and now - self.tracked[1] >= segment.t_end - segment.t_start:
            return current + 1
        return current

    def target_segment(self, progress: int) -> int:
        """The segment the targets come from: the one ``path_lookahead_s`` ahead of the progress
        (the targets lead, as a teacher's hand does: at the end of a reach onto a surface the
        coming contact segment's force target already presses, so a surface lower than in the
        demonstrations is still found)."""
        ahead = round(self.target_limits.path_lookahead_s * self.model.settings.rate_hz)
        frame = min(progress + ahead, len(self.model.times) - 1)
        return self.schedule.index(float(self.model.times[frame]))

    def target_orientation(self, index: int, stale: bool) -> FloatArray | None:
        """The end effector's orientation when segment `index` began (the present one while
        inputs are stale: the safe target holds the measured pose)."""
        if self.ee is None:
            self.latched = None
            return None
        if stale or self.latched is None or self.latched[0] != index:
            self.latched = (index, self.ee[2].copy())
        return self.latched[1].copy()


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
