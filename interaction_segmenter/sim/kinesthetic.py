"""Kinesthetic demonstrations (a robot guided by hand) of tasks made of reference-frame segments,
with ground truth.

A task is a list of segments; each segment names its reference frame (``world`` or an object),
whether the tool is in contact (pressing along the reference frame's -z with a regulated normal
force, sliding along its surface; the contact and lift boundaries are the middle of the force's
rise and fall) and a path of keyframes *in that reference frame*. Objects are
placed anew for every demonstration, so only the motion relative to a segment's own reference
repeats across demonstrations: that is the physical truth the variance criterion looks for.
At a change of reference the teacher's motion crossfades (minimum jerk, ``blend_s``, centred on
the boundary) from the old frame's path to the new one's, so the frame in which the motion
repeats changes at the boundary itself.

Variable of interest per axis of the segment's reference frame (the truth): every axis
``position``, except in contact segments: z ``force`` — the normal force is regulated to the same
value every time while the height varies (tool or carrot length, sponge thickness differ between
demonstrations).

Tasks:

* ``grating`` (3 segments, reference changes once): above the grater -> descend
  (``reach_grater``, grater) | ``grate`` strokes along the grater's x (grater, contact) |
  ``reach_bowl`` (bowl);
* ``stations`` (5 segments, reference changes grater -> bowl -> world): press on the ``pad``,
  move to the ``plate`` and press there, return home in the world;
* ``wiping`` (3 segments, no objects, world only): approach the table | wipe pressing along the
  tool axis | retract; like real recordings: 3 demonstrations, F/T at 80-100 Hz with stretches
  where the sensor repeats its last value, tool weight in the sensor reading.

Recorded streams: the end-effector pose (robot driver: regular, nearly noise-free), the object
poses (motion capture, with the tracker's imperfections), the wrench in the sensor frame (= the
end-effector frame; force N, torque Nm) with bias, noise and the tool's weight, each at its own
rate; 4 tactile channels (no header).

Ground truth per demonstration (``truth_dict``): segments with start/end on the header clock,
reference, per-axis variable of interest, and ``boundaries`` (interior segment ends).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from interaction_segmenter.common.types import BodySamples, Scene, StreamSamples
from interaction_segmenter.sim.motion import FloatArray, minimum_jerk, smooth_noise
from interaction_segmenter.sim.tracker import TrackerStyle, quantized_stamps, track_body

WORLD = "world"
END_EFFECTOR = "ee"
EE_TOPIC = "/ee/pose"
WRENCH_TOPIC = "/ft_sensor/wrench"
TACTILE_TOPIC = "/tactile/pressure"
SENSOR_FRAME = "ft_sensor"
AXES = ("x", "y", "z")
GRAVITY = 9.81
ROBOT_TRACKER = TrackerStyle(
    rate_fraction=(1.0, 1.0),
    stamp_jitter_s=0.00005,
    drop_probability=0.0,
    occlusions_per_minute=0.0,
    position_noise_m=0.00002,
    position_white_noise_m=0.00001,
    rotation_noise_rad=0.0001,
    sign_flips_per_minute=0.0,
    single_flip_probability=0.0,
)


@dataclass(frozen=True)
class SegmentSpec:
    name: str
    reference: str
    duration_s: tuple[float, float]
    keyframes: tuple[tuple[float, float, float], ...]  # positions in the reference frame
    contact: bool = False
    strokes: int = 0  # contact: back-and-forth strokes along the reference x
    stroke_length_m: float = 0.05


@dataclass(frozen=True)
class KinestheticStyle:
    task: str = "grating"
    n_demonstrations: int = 12
    rate_hz: float = 100.0  # end-effector pose
    object_rate_hz: float = 120.0
    wrench_rate_hz: tuple[float, float] = (180.0, 220.0)
    tactile_rate_hz: float = 50.0
    object_shift_m: float = 0.10
    object_yaw_rad: float = 0.4
    blend_s: float = 0.2
    time_scale: float = 1.0  # segment durations (and numbers of strokes) times this
    time_warp: float = 0.3  # non-uniform stroke speed
    normal_force_n: float = 8.0
    normal_force_spread_n: float = 0.3
    force_ripple_n: float = 0.3
    friction: tuple[float, float] = (0.15, 0.5)  # coefficient, drawn per demonstration
    height_spread_m: float = 0.06  # tool length differences -> contact height varies
    wrench_noise_n: float = 0.12
    wrench_bias_n: float = 0.3
    tool_mass_kg: float = 0.0
    ramp_in_s: tuple[float, float] = (0.15, 0.15)  # force rise at contact, per demonstration
    ramp_out_s: tuple[float, float] = (0.12, 0.12)  # force fall at lift
    force_wander_n: float = 0.0  # slow wander of the pressing force (smooth noise std)
    tilt_rad: float = 0.0  # the tool rocks about its x axis while in contact
    stale_per_s: float = 0.0  # rate of stretches where the sensor repeats its last value
    stale_s: tuple[float, float] = (0.05, 0.25)
    tactile_noise_n: float = 0.03
    # Harder variations (sim/kinesthetic_hard.py), all off by default; each draws random numbers
    # only when on, so the streams of the plain tasks stay as they were.
    object_tilt_rad: tuple[float, float] = (0.0, 0.0)  # surface inclined about its own y
    stroke_spread: int = 0  # contact strokes per demonstration: nominal +- this
    speed_spread: float = 0.0  # per-demonstration time scale drawn in 1 +- this
    wrench_drift_n: float = 0.0  # force sensor drift over the demonstration (N, random axis)
    consume_m: float = 0.0  # the contact height sinks by this during a contact (grated away)
    stroke_rise_m: float = 0.0  # the surface rises by this along a stroke (not flat in its frame)
    object_tracker: TrackerStyle = field(
        default_factory=lambda: TrackerStyle(occlusions_per_minute=1.0)
    )


def kinesthetic_style(task: str, **overrides: Any) -> KinestheticStyle:
    """The style of a named task (its defaults), with overrides."""
    base = KinestheticStyle(task=task)
    if task == "wiping":
        base = replace(
            base,
            n_demonstrations=3,
            wrench_rate_hz=(80.0, 100.0),
            normal_force_n=21.0,
            normal_force_spread_n=1.0,
            force_ripple_n=1.0,
            friction=(0.3, 0.6),
            height_spread_m=0.08,
            wrench_noise_n=0.4,
            wrench_bias_n=0.8,
            tool_mass_kg=0.2,
            stale_per_s=0.4,
            ramp_in_s=(0.3, 1.0),  # people press gradually
            ramp_out_s=(0.2, 0.6),
            force_wander_n=1.0,
            tilt_rad=0.08,
        )
    elif task not in TASKS:
        raise ValueError(f"unknown kinesthetic task {task!r}; known: {sorted(TASKS)}")
    return replace(base, **overrides)


TASKS: dict[str, tuple[tuple[str, ...], tuple[SegmentSpec, ...]]] = {
    "grating": (
        ("grater", "bowl"),
        (
            SegmentSpec("reach_grater", "grater", (1.6, 2.4), ((0.0, 0.0, 0.20), (-0.025, 0, 0))),
            SegmentSpec("grate", "grater", (4.0, 5.5), ((-0.025, 0.0, 0.0),), True, 5, 0.05),
            SegmentSpec(
                "reach_bowl",
                "bowl",
                (2.0, 2.8),
                ((0.05, -0.4, 0.10), (0.0, 0.0, 0.15), (0.0, 0.0, 0.15)),
            ),
        ),
    ),
    "stations": (
        ("pad", "plate"),
        (
            SegmentSpec("reach_pad", "pad", (1.5, 2.2), ((0.0, 0.0, 0.18), (0.0, 0.0, 0.0))),
            SegmentSpec("press_pad", "pad", (1.5, 2.0), ((0.0, 0.0, 0.0),), True, 2, 0.03),
            SegmentSpec("reach_plate", "plate", (1.8, 2.4), ((0.0, -0.35, 0.12), (0.0, 0.0, 0.0))),
            SegmentSpec("press_plate", "plate", (1.5, 2.0), ((0.0, 0.0, 0.0),), True, 2, 0.03),
            SegmentSpec(
                "return_home",
                WORLD,
                (1.8, 2.4),
                ((0.55, 0.25, 0.15), (0.40, 0.0, 0.35), (0.40, 0.0, 0.35)),
            ),
        ),
    ),
    "wiping": (
        (),
        (
            SegmentSpec("approach", WORLD, (2.5, 3.5), ((0.45, 0.0, 0.30), (0.55, -0.1, 0.05))),
            SegmentSpec("wipe", WORLD, (6.0, 9.0), ((0.55, -0.1, 0.05),), True, 4, 0.20),
            SegmentSpec(
                "retract",
                WORLD,
                (2.0, 3.0),
                ((0.55, -0.1, 0.05), (0.45, 0.0, 0.30), (0.45, 0.0, 0.30)),
            ),
        ),
    ),
}
PLACEMENT = {
    "grater": (0.55, -0.15, 0.03),
    "bowl": (0.50, 0.25, 0.05),
    "pad": (0.55, -0.20, 0.02),
    "plate": (0.55, 0.20, 0.02),
}


@dataclass
class KinestheticSegment:
    name: str
    start: float
    end: float
    reference: str
    variable_of_interest: dict[str, str]  # x, y, z -> position | force


@dataclass
class KinestheticDemonstration:
    index: int
    times: FloatArray  # ideal clock
    ee_positions: FloatArray  # ideal (T, 3)
    ee_quaternions: FloatArray  # ideal (T, 4)
    force_world: FloatArray  # ideal contact force on the tool (T, 3), world
    samples: dict[str, BodySamples]  # ee + objects as recorded
    wrench: StreamSamples  # sensor frame, as recorded (bias, noise, weight, stale stretches)
    tactile: StreamSamples
    segments: list[KinestheticSegment]
    object_poses: dict[str, tuple[FloatArray, FloatArray]]
    normal_force_n: float
    friction: float

    @property
    def boundaries(self) -> list[float]:
        return [s.end for s in self.segments[:-1]]

    @property
    def streams(self) -> dict[str, StreamSamples]:
        return {WRENCH_TOPIC: self.wrench, TACTILE_TOPIC: self.tactile}

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def truth_dict(self) -> dict[str, Any]:
        return {
            "family": "kinesthetic",
            "demonstration": self.index,
            "duration": self.duration,
            "normal_force_n": self.normal_force_n,
            "objects": {
                name: {"translation": t.tolist(), "rotation": q.tolist()}
                for name, (t, q) in self.object_poses.items()
            },
            "segments": [
                {
                    "name": s.name,
                    "start": s.start,
                    "end": s.end,
                    "reference_object": s.reference,
                    "variable_of_interest": dict(s.variable_of_interest),
                }
                for s in self.segments
            ],
            "boundaries": self.boundaries,
        }


@dataclass
class SimulatedKinesthetic:
    seed: int
    style: KinestheticStyle
    objects: tuple[str, ...]
    demonstrations: list[KinestheticDemonstration]

    @property
    def scene(self) -> Scene:
        return kinesthetic_scene(self.style)


def kinesthetic_scene(style: KinestheticStyle) -> Scene:
    """The robot driver's end-effector pose on its own topic beside the mocap objects."""
    return Scene(
        rate_hz=style.rate_hz,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=TASKS[style.task][0],
        wrench_topic=WRENCH_TOPIC,
        tactile_topic=TACTILE_TOPIC,
        body_topics={END_EFFECTOR: EE_TOPIC},
        end_effector=END_EFFECTOR,
    )


def simulate_kinesthetic(seed: int, style: KinestheticStyle | None = None) -> SimulatedKinesthetic:
    """Demonstrations of ``style.task``, deterministic per (seed, style); a style from
    `kinesthetic_style` carries the task's own defaults."""
    style = style or KinestheticStyle()
    objects, specs = TASKS[style.task]
    rng = np.random.default_rng(seed)
    demos = [_demonstration(rng, style, objects, specs, i) for i in range(style.n_demonstrations)]
    return SimulatedKinesthetic(seed, style, objects, demos)


def _demonstration(
    rng: np.random.Generator,
    style: KinestheticStyle,
    objects: tuple[str, ...],
    specs: tuple[SegmentSpec, ...],
    index: int,
) -> KinestheticDemonstration:
    placements: dict[str, tuple[FloatArray, Rotation]] = {WORLD: (np.zeros(3), Rotation.identity())}
    for name in objects:
        shift = rng.uniform(-0.5, 0.5, 2) * style.object_shift_m
        centre = np.asarray(PLACEMENT[name])
        yaw = Rotation.from_euler("z", rng.uniform(-1.0, 1.0) * style.object_yaw_rad)
        if np.any(style.object_tilt_rad):
            yaw = yaw * Rotation.from_euler("y", rng.uniform(*style.object_tilt_rad))
        placements[name] = (centre + np.array([shift[0], shift[1], 0.0]), yaw)
    height = rng.uniform(-0.5, 0.5) * style.height_spread_m  # tool length difference
    normal_force = style.normal_force_n + rng.normal(0.0, style.normal_force_spread_n)
    friction = rng.uniform(*style.friction)
    # Drawn only when the style asks for them, so the other tasks' random streams stay as they
    # were.
    ramp_in = rng.uniform(*style.ramp_in_s) if np.ptp(style.ramp_in_s) else style.ramp_in_s[0]
    ramp_out = rng.uniform(*style.ramp_out_s) if np.ptp(style.ramp_out_s) else style.ramp_out_s[0]
    wander_phase = rng.uniform(0, 2 * np.pi, 3) if style.force_wander_n or style.tilt_rad else None
    idle = rng.uniform(0.4, 0.8)
    speed = 1.0 + rng.uniform(-1.0, 1.0) * style.speed_spread if style.speed_spread else 1.0
    durations = [rng.uniform(*spec.duration_s) * style.time_scale * speed for spec in specs]
    strokes = [max(1, round(spec.strokes * style.time_scale)) for spec in specs]
    if style.stroke_spread:
        for k, spec in enumerate(specs):
            if spec.contact:  # each stroke takes as long as before: more strokes, longer contact
                extra = int(rng.integers(-style.stroke_spread, style.stroke_spread + 1))
                durations[k] *= max(1, strokes[k] + extra) / strokes[k]
                strokes[k] = max(1, strokes[k] + extra)
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    edges[1:] += idle  # the first segment starts with the teacher holding still
    end = edges[-1] + rng.uniform(0.4, 0.8)
    times = np.arange(0.0, end, 1.0 / style.rate_hz)
    down = Rotation.from_euler("x", np.pi)  # tool axis (EE z) pointing down

    def local_path(k: int, t: FloatArray) -> FloatArray:
        """Segment k's path in its reference frame (held before / after the segment)."""
        spec = specs[k]
        t0, t1 = edges[k], edges[k + 1]
        keys = np.asarray(spec.keyframes, dtype=np.float64) + np.array([0.0, 0.0, height])
        if spec.contact:
            tau = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
            warped = tau - style.time_warp * np.sin(2 * np.pi * tau) / (2 * np.pi)
            phase = strokes[k] * warped
            x = keys[0, 0] + spec.stroke_length_m / 2 * (1.0 - np.cos(2 * np.pi * phase))
            out = np.tile(keys[0], (len(t), 1))
            out[:, 0] = x
            out[:, 2] -= style.consume_m * tau
            out[:, 2] += style.stroke_rise_m / 2 * (1.0 - np.cos(2 * np.pi * phase))
            return out
        if len(keys) == 1:
            return np.tile(keys[0], (len(t), 1))
        start = t0 if k else idle
        knots = np.linspace(start, t1, len(keys))
        seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
        s = minimum_jerk((np.clip(t, start, t1) - knots[seg]) / (knots[seg + 1] - knots[seg]))
        return np.asarray(keys[seg] + s[:, None] * (keys[seg + 1] - keys[seg]))

    def world_path(k: int, t: FloatArray) -> tuple[FloatArray, Rotation]:
        origin, rotation = placements[specs[k].reference]
        positions = origin + rotation.apply(local_path(k, t))
        orientation = Rotation.from_quat(np.tile((rotation * down).as_quat(), (len(t), 1)))
        if specs[k].contact and style.tilt_rad and wander_phase is not None:
            # The tool rocks a little about its own x axis while the teacher wipes.
            inside = np.clip((t - edges[k]) / (edges[k + 1] - edges[k]), 0.0, 1.0)
            angle = style.tilt_rad * np.sin(np.pi * inside) * np.sin(2.1 * t + wander_phase[0])
            orientation = orientation * Rotation.from_rotvec(np.outer(angle, [1.0, 0.0, 0.0]))
        return positions, orientation

    def ee_pose(t: FloatArray) -> tuple[FloatArray, Rotation]:
        k_of_t = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(specs) - 1)
        positions = np.zeros((len(t), 3))
        quaternions = np.zeros((len(t), 4))
        for k in range(len(specs)):
            mine = k_of_t == k
            if mine.any():
                p, r = world_path(k, t[mine])
                positions[mine], quaternions[mine] = p, r.as_quat()
        rotations = Rotation.from_quat(quaternions)
        # Crossfade at reference changes, centred on the boundary.
        for k in range(1, len(specs)):
            if specs[k].reference == specs[k - 1].reference:
                continue
            near = np.abs(t - edges[k]) < style.blend_s / 2
            if not near.any():
                continue
            s = minimum_jerk((t[near] - edges[k]) / style.blend_s + 0.5)
            p_old, r_old = world_path(k - 1, t[near])
            p_new, r_new = world_path(k, t[near])
            positions[near] = p_old + s[:, None] * (p_new - p_old)
            blended = [
                Slerp([0.0, 1.0], Rotation.concatenate([a, b]))(w).as_quat()
                for a, b, w in zip(r_old, r_new, s, strict=True)
            ]
            q = rotations.as_quat()
            q[near] = np.asarray(blended)
            rotations = Rotation.from_quat(q)
        return positions, rotations

    def contact_force(t: FloatArray) -> FloatArray:
        """Force of the surface on the tool (world): normal + friction against the stroke."""
        force = np.zeros((len(t), 3))
        for k, spec in enumerate(specs):
            if not spec.contact:
                continue
            t0, t1 = edges[k], edges[k + 1]
            # The boundary is the middle of the force's rise (contact) and fall (lift).
            rise = minimum_jerk((t - t0) / ramp_in + 0.5)
            fall = 1.0 - minimum_jerk((t - t1) / ramp_out + 0.5)
            ramp = np.where(t < 0.5 * (t0 + t1), rise, fall)
            tau = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
            phase = strokes[k] * (tau - style.time_warp * np.sin(2 * np.pi * tau) / (2 * np.pi))
            pressing = normal_force + style.force_ripple_n * np.sin(4 * np.pi * phase)
            if wander_phase is not None:  # a slow, smooth wander (sum of incommensurate sines)
                pressing = pressing + style.force_wander_n * np.sqrt(2 / 3) * (
                    np.sin(1.3 * t + wander_phase[0])
                    + np.sin(2.9 * t + wander_phase[1])
                    + np.sin(0.7 * t + wander_phase[2])
                )
            normal = ramp * pressing
            direction = np.tanh(5.0 * np.sin(2 * np.pi * phase))  # sign of the stroke velocity
            _, rotation = placements[spec.reference]
            local = np.stack([-friction * normal * direction, np.zeros_like(normal), normal], 1)
            force += rotation.apply(local)
        return force

    ee_positions, ee_rotations = ee_pose(times)
    ee_quaternions = ee_rotations.as_quat()
    samples = {
        END_EFFECTOR: track_body(
            rng, times, ee_positions, ee_quaternions, style.rate_hz, ROBOT_TRACKER
        )
    }
    object_poses = {}
    n = len(times)
    for name in objects:
        origin, rotation = placements[name]
        samples[name] = track_body(
            rng,
            times,
            np.tile(origin, (n, 1)),
            np.tile(rotation.as_quat(), (n, 1)),
            style.object_rate_hz,
            style.object_tracker,
        )
        object_poses[name] = (origin, rotation.as_quat())

    # Wrench in the sensor frame at the sensor's own rate.
    wrench_times = _regular_stamps(rng, end, rng.uniform(*style.wrench_rate_hz))
    _, sensor_rotations = ee_pose(wrench_times)
    force_world = contact_force(wrench_times)
    weight = np.array([0.0, 0.0, -style.tool_mass_kg * GRAVITY])
    force_sensor = sensor_rotations.inv().apply(force_world + weight)
    lever = np.array([0.0, 0.0, 0.12 + height])  # sensor to tool tip, sensor frame
    torque_sensor = np.cross(lever, sensor_rotations.inv().apply(force_world))
    bias = rng.normal(0.0, style.wrench_bias_n, 6) * np.array([1, 1, 1, 0.05, 0.05, 0.05])
    noise = smooth_noise(
        rng, len(wrench_times), 6, float(np.mean(style.wrench_rate_hz)), 30.0, style.wrench_noise_n
    )
    noise[:, 3:] *= 0.05
    wrench = np.concatenate([force_sensor, torque_sensor], axis=1) + bias + noise
    if style.wrench_drift_n:
        direction = rng.normal(size=3)
        drift = np.outer(
            wrench_times / end, style.wrench_drift_n * direction / np.linalg.norm(direction)
        )
        wrench[:, :3] += drift
    wrench = _stale_stretches(rng, wrench_times, wrench, style)

    tactile_times = _regular_stamps(rng, end, style.tactile_rate_hz)
    normal_t = np.maximum(contact_force(tactile_times) @ np.array([0.0, 0.0, 1.0]), 0.0)
    weights = 1.0 + rng.uniform(-0.1, 0.1, 4)
    tactile = normal_t[:, None] / 4.0 * weights + rng.normal(
        0.0, style.tactile_noise_n, (len(tactile_times), 4)
    )
    tactile = np.maximum(tactile, 0.0).astype(np.float32).astype(np.float64)

    segments = []
    for k, spec in enumerate(specs):
        modes = {axis: "position" for axis in AXES}
        if spec.contact:
            modes["z"] = "force"
        start = 0.0 if k == 0 else float(edges[k])
        stop = float(times[-1]) if k == len(specs) - 1 else float(edges[k + 1])
        segments.append(KinestheticSegment(spec.name, start, stop, spec.reference, modes))
    return KinestheticDemonstration(
        index=index,
        times=times,
        ee_positions=ee_positions,
        ee_quaternions=ee_quaternions,
        force_world=contact_force(times),
        samples=samples,
        wrench=StreamSamples(wrench_times, wrench, ()),
        tactile=StreamSamples(tactile_times, tactile, ()),
        segments=segments,
        object_poses=object_poses,
        normal_force_n=float(normal_force),
        friction=float(friction),
    )


def _stale_stretches(
    rng: np.random.Generator, stamps: FloatArray, wrench: FloatArray, style: KinestheticStyle
) -> FloatArray:
    """Stretches where the driver re-publishes the sensor's last value."""
    out = wrench.copy()
    n_stale = rng.poisson(style.stale_per_s * (stamps[-1] - stamps[0]))
    for _ in range(n_stale):
        begin = rng.uniform(stamps[0], stamps[-1])
        inside = np.flatnonzero((stamps >= begin) & (stamps < begin + rng.uniform(*style.stale_s)))
        if len(inside) > 1:
            out[inside[1:]] = out[inside[0]]
    return out


def _regular_stamps(rng: np.random.Generator, end: float, rate_hz: float) -> FloatArray:
    """A sensor's own clock: nominal rate with a small jitter."""
    n = int(end * rate_hz)
    stamps = (np.arange(n) + rng.uniform(0.0, 0.5)) / rate_hz
    stamps += rng.normal(0.0, 0.05 / rate_hz, n)
    return quantized_stamps(np.sort(stamps[(stamps >= 0.0) & (stamps < end)]))
