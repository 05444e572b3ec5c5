"""Kinesthetic demonstrations of a grating task (a carrot held by the robot, a grater, a bowl).

Each demonstration: the teacher guides the end effector from its home pose to the grater
(segment ``reach_grater``), grates with periodic strokes along the grater's x axis while
regulating the normal force (``grate``), and moves to above the bowl (``reach_bowl``).
The grater and the bowl move between demonstrations; durations are time-warped.

What is consistent across demonstrations (the variable of interest), per axis of the
segment's reference object's frame:

* ``reach_grater``: reference ``grater``; every axis ``position`` (the path ends at the same
  place on the grater every time);
* ``grate``: reference ``grater``; x and y ``position`` (the strokes), z ``force``: the
  normal force is regulated to the same value, while the height of the end effector over the
  grater varies with the carrot's length (different each time, shrinking as it is grated);
  rotations ``position``;
* ``reach_bowl``: reference ``bowl``; every axis ``position``.

Recorded streams: the end-effector pose (robot kinematics: regular, nearly noise-free),
the grater and bowl poses (motion capture, with the tracker's imperfections), the 6-axis
wrench in the end-effector frame (force xyz N, torque xyz Nm; gravity compensated, with
sensor bias and noise) and 4 tactile channels (pressure on the pad's front-left,
front-right, back-left, back-right taxels, N; float32).

Ground-truth JSON (one file per demonstration, ``<name>.truth.json``)::

    {"family": "kinesthetic", "demonstration": 0, "duration": 11.2,
     "normal_force_n": 8.1,
     "objects": {"grater": {"translation": [x, y, z], "rotation": [x, y, z, w]}, ...},
     "segments": [{"name": "reach_grater", "start": 0.0, "end": 2.4,
                   "reference_object": "grater",
                   "variable_of_interest": {"x": "position", "y": "position",
                                            "z": "position", "rx": "position",
                                            "ry": "position", "rz": "position"}}, ...],
     "boundaries": [2.4, 7.9]}

Times are seconds on the header clock; ``boundaries`` are the segmentation points (the ends
of every segment but the last); axes are those of the reference object's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import BodySamples, PoseTracks, Scene, StreamSamples
from interaction_segmenter.sim.keyframes import KeyframeTrajectory
from interaction_segmenter.sim.motion import (
    FloatArray,
    minimum_jerk,
    sign_continuous,
    smooth_noise,
)
from interaction_segmenter.sim.tracker import TrackerStyle, quantized_stamps, track_body

END_EFFECTOR, GRATER, BOWL = "end_effector", "grater", "bowl"
WRENCH_TOPIC = "/ft_sensor/wrench"
TACTILE_TOPIC = "/tactile/pressure"
AXES = ("x", "y", "z", "rx", "ry", "rz")
TOOL_LENGTH_M = 0.10  # force sensor to the carrot's holder
TACTILE_CHANNELS = ("front_left", "front_right", "back_left", "back_right")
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
class KinestheticStyle:
    rate_hz: float = 100.0  # poses
    wrench_rate_hz: float = 200.0
    tactile_rate_hz: float = 50.0
    n_demonstrations: int = 5
    start_idle_s: tuple[float, float] = (0.4, 0.9)
    reach_s: tuple[float, float] = (1.6, 2.4)
    n_strokes: int = 5
    stroke_period_s: tuple[float, float] = (0.85, 1.05)
    stroke_length_m: float = 0.05
    time_warp: float = 0.35  # non-uniform speed within the grating (0: uniform)
    normal_force_n: float = 8.0
    normal_force_spread_n: float = 0.3  # between demonstrations
    force_ripple_n: float = 0.35
    friction_coefficient: float = 0.45
    carrot_length_m: tuple[float, float] = (0.05, 0.11)
    carrot_grated_m: tuple[float, float] = (0.01, 0.02)  # lost during one demonstration
    bowl_reach_s: tuple[float, float] = (1.8, 2.6)
    end_idle_s: tuple[float, float] = (0.4, 0.8)
    object_shift_m: float = 0.10  # objects move this much between demonstrations
    object_yaw_rad: float = 0.5
    wrench_noise_n: float = 0.12
    wrench_bias_n: float = 0.2
    tactile_noise_n: float = 0.03
    object_tracker: TrackerStyle = field(
        default_factory=lambda: TrackerStyle(occlusions_per_minute=1.0)
    )


@dataclass(frozen=True)
class KinestheticSegment:
    name: str
    start: float
    end: float
    reference_object: str
    variable_of_interest: dict[str, str]  # axis (AXES) -> "position" | "force"


@dataclass
class KinestheticDemonstration:
    truth: PoseTracks  # end effector, grater, bowl at the nominal rate (ideal)
    samples: dict[str, BodySamples]
    streams: dict[str, StreamSamples]  # topic -> wrench (N, 6) / tactile (N, 4)
    segments: list[KinestheticSegment]
    object_poses: dict[str, tuple[FloatArray, FloatArray]]  # translation, quaternion xyzw
    normal_force_n: float
    index: int = 0

    @property
    def boundaries(self) -> list[float]:
        return [segment.end for segment in self.segments[:-1]]

    def truth_dict(self) -> dict[str, Any]:
        return {
            "family": "kinesthetic",
            "demonstration": self.index,
            "duration": float(self.truth.times[-1] - self.truth.times[0]),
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
                    "reference_object": s.reference_object,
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
    scene: Scene
    demonstrations: list[KinestheticDemonstration]


def kinesthetic_scene(style: KinestheticStyle) -> Scene:
    return Scene(
        rate_hz=style.rate_hz,
        pose_topic="/kinesthetic/{body}/pose",
        hands={},
        objects=(END_EFFECTOR, GRATER, BOWL),
        wrench_topic=WRENCH_TOPIC,
        tactile_topic=TACTILE_TOPIC,
    )


def simulate_kinesthetic(seed: int, style: KinestheticStyle | None = None) -> SimulatedKinesthetic:
    """N demonstrations of the grating task, deterministic per (seed, style)."""
    style = style or KinestheticStyle()
    rng = np.random.default_rng(seed)
    # The teacher's own habits stay the same over the set; the objects move.
    stroke_period = rng.uniform(*style.stroke_period_s)
    demonstrations = [
        _demonstration(rng, style, index, stroke_period) for index in range(style.n_demonstrations)
    ]
    return SimulatedKinesthetic(seed, style, kinesthetic_scene(style), demonstrations)


def _table_pose(
    rng: np.random.Generator, centre: tuple[float, float], style: KinestheticStyle, height: float
) -> tuple[FloatArray, Rotation]:
    shift = rng.uniform(-1.0, 1.0, 2) * style.object_shift_m / 2
    position = np.array([centre[0] + shift[0], centre[1] + shift[1], height])
    return position, Rotation.from_euler("z", rng.uniform(-1.0, 1.0) * style.object_yaw_rad)


def _demonstration(
    rng: np.random.Generator, style: KinestheticStyle, index: int, stroke_period: float
) -> KinestheticDemonstration:
    grater_position, grater_rotation = _table_pose(rng, (0.55, -0.15), style, 0.03)
    bowl_position, bowl_rotation = _table_pose(rng, (0.50, 0.25), style, 0.05)
    down = Rotation.from_euler("x", np.pi)  # tool axis (EE z) pointing down
    carrot_start = rng.uniform(*style.carrot_length_m)
    carrot_lost = rng.uniform(*style.carrot_grated_m)
    normal_force = style.normal_force_n + rng.normal(0.0, style.normal_force_spread_n)

    # Time line (time-warped per demonstration).
    t_reach = rng.uniform(*style.start_idle_s)
    t_contact = t_reach + rng.uniform(*style.reach_s)
    grate_seconds = style.n_strokes * stroke_period * rng.uniform(0.85, 1.15)
    t_lift = t_contact + grate_seconds
    t_bowl = t_lift + rng.uniform(*style.bowl_reach_s)
    t_end = t_bowl + rng.uniform(*style.end_idle_s)
    times = np.arange(0.0, t_end, 1.0 / style.rate_hz)

    # End effector: the stroke runs along the grater's x, centred on it.
    def on_grater(x: float, height: float) -> FloatArray:
        return np.asarray(grater_position + grater_rotation.apply([x, 0.0, height]))

    half = style.stroke_length_m / 2
    home = np.array([0.35, -0.05, 0.35]) + rng.normal(0.0, 0.01, 3)
    home_rotation = Rotation.from_euler("z", rng.normal(0.0, 0.1)) * down
    grate_rotation = grater_rotation * down
    bowl_rotation_ee = bowl_rotation * down
    above_bowl = bowl_position + np.array([0.0, 0.0, 0.10 + TOOL_LENGTH_M + carrot_start])
    lift = on_grater(-half, TOOL_LENGTH_M + carrot_start - carrot_lost + 0.06)
    reach_in = KeyframeTrajectory(
        np.array([0.0, t_reach, t_contact]),
        np.stack([home, home, on_grater(-half, TOOL_LENGTH_M + carrot_start)]),
        Rotation.concatenate([home_rotation, home_rotation, grate_rotation]),
    )
    reach_out = KeyframeTrajectory(
        np.array([t_lift, t_lift + 0.35 * (t_bowl - t_lift), t_bowl, t_end + 1.0]),
        np.stack(
            [
                on_grater(-half, TOOL_LENGTH_M + carrot_start - carrot_lost),
                lift,
                above_bowl,
                above_bowl,
            ]
        ),
        Rotation.concatenate([grate_rotation, grate_rotation, bowl_rotation_ee, bowl_rotation_ee]),
    )

    def phase(t: FloatArray) -> FloatArray:
        """Stroke phase 0..n_strokes over the grating, with a smooth non-uniform speed."""
        tau = np.clip((t - t_contact) / (t_lift - t_contact), 0.0, 1.0)
        warped = tau - style.time_warp * np.sin(2 * np.pi * tau) / (2 * np.pi)
        return np.asarray(style.n_strokes * warped)

    def ee_pose(t: FloatArray) -> tuple[FloatArray, Rotation]:
        positions = reach_in.positions_at(t)
        rotations = reach_in.rotations_at(t)
        grating = (t >= t_contact) & (t < t_lift)
        outward = t >= t_lift
        if grating.any():
            stroke_x = -half * np.cos(2 * np.pi * phase(t[grating]))
            tau = (t[grating] - t_contact) / (t_lift - t_contact)
            height = TOOL_LENGTH_M + carrot_start - carrot_lost * tau
            local = np.stack([stroke_x, np.zeros_like(stroke_x), height], 1)
            positions[grating] = grater_position + grater_rotation.apply(local)
        if outward.any():
            positions[outward] = reach_out.positions_at(t[outward])
        quaternions = rotations.as_quat()
        quaternions[grating] = grate_rotation.as_quat()
        if outward.any():
            quaternions[outward] = reach_out.rotations_at(t[outward]).as_quat()
        return positions, Rotation.from_quat(quaternions)

    def contact_forces(t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Normal force and tangential (along grater x) friction on the carrot."""
        ramp_in = minimum_jerk((t - t_contact) / 0.25)
        ramp_out = 1.0 - minimum_jerk((t - t_lift) / 0.15)
        stroke_phase = phase(t)
        ripple = style.force_ripple_n * np.sin(4 * np.pi * stroke_phase)
        normal = np.where(t < t_lift, ramp_in, ramp_out) * (normal_force + ripple)
        normal = np.where(t < t_contact, 0.0, np.maximum(normal, 0.0))
        # Stroke velocity sign from the phase derivative (sin of the stroke angle).
        direction = np.tanh(5.0 * np.sin(2 * np.pi * stroke_phase))
        friction = -style.friction_coefficient * normal * direction
        return np.asarray(normal), np.asarray(friction)

    # Ideal poses on the frame clock.
    ee_positions, ee_rotations = ee_pose(times)
    n = len(times)
    positions = np.stack(
        [ee_positions, np.tile(grater_position, (n, 1)), np.tile(bowl_position, (n, 1))]
    )
    quaternions = np.stack(
        [
            sign_continuous(ee_rotations.as_quat()),
            np.tile(grater_rotation.as_quat(), (n, 1)),
            np.tile(bowl_rotation.as_quat(), (n, 1)),
        ]
    )
    truth = PoseTracks(
        bodies=(END_EFFECTOR, GRATER, BOWL),
        times=times,
        positions=positions,
        quaternions=quaternions,
        valid=np.ones((3, n), dtype=bool),
    )
    samples = {
        END_EFFECTOR: track_body(
            rng, times, positions[0], quaternions[0], style.rate_hz, ROBOT_TRACKER
        ),
        GRATER: track_body(
            rng, times, positions[1], quaternions[1], style.rate_hz, style.object_tracker
        ),
        BOWL: track_body(
            rng, times, positions[2], quaternions[2], style.rate_hz, style.object_tracker
        ),
    }

    # Wrench in the end-effector frame, at the sensor's own rate.
    wrench_times = _regular_stamps(rng, t_end, style.wrench_rate_hz)
    normal, friction = contact_forces(wrench_times)
    _, wrench_rotations = ee_pose(wrench_times)
    force_on_tool = grater_rotation.apply(np.stack([friction, np.zeros_like(normal), normal], 1))
    force_ee = wrench_rotations.inv().apply(force_on_tool)
    tau = np.clip((wrench_times - t_contact) / (t_lift - t_contact), 0.0, 1.0)
    lever = np.stack(
        [np.zeros_like(tau), np.zeros_like(tau), TOOL_LENGTH_M + carrot_start - carrot_lost * tau],
        1,
    )
    torque_ee = np.cross(lever, force_ee)
    m = len(wrench_times)
    bias = rng.normal(0.0, style.wrench_bias_n, 6) * np.array([1, 1, 1, 0.05, 0.05, 0.05])
    noise = smooth_noise(rng, m, 6, style.wrench_rate_hz, 30.0, style.wrench_noise_n)
    noise[:, 3:] *= 0.05
    wrench = np.concatenate([force_ee, torque_ee], axis=1) + bias + noise

    # Tactile pad: the normal force spread over four taxels, shifted front/back by friction.
    tactile_times = _regular_stamps(rng, t_end, style.tactile_rate_hz)
    normal_t, friction_t = contact_forces(tactile_times)
    shift = np.divide(friction_t, normal_t, out=np.zeros_like(normal_t), where=normal_t > 1e-6)
    asymmetry = rng.uniform(-0.1, 0.1)
    weights = np.stack(
        [
            1.0 + 0.6 * shift + asymmetry,
            1.0 + 0.6 * shift - asymmetry,
            1.0 - 0.6 * shift + asymmetry,
            1.0 - 0.6 * shift - asymmetry,
        ],
        1,
    )
    tactile = normal_t[:, None] / 4.0 * weights
    tactile += rng.normal(0.0, style.tactile_noise_n, tactile.shape)
    # float32 like the message, so the values survive the bag exactly.
    tactile = np.maximum(tactile, 0.0).astype(np.float32).astype(np.float64)

    streams = {
        WRENCH_TOPIC: StreamSamples(wrench_times, wrench, ()),
        TACTILE_TOPIC: StreamSamples(tactile_times, tactile, ()),
    }
    all_position = dict.fromkeys(AXES, "position")
    segments = [
        KinestheticSegment("reach_grater", 0.0, float(t_contact), GRATER, dict(all_position)),
        KinestheticSegment(
            "grate", float(t_contact), float(t_lift), GRATER, {**all_position, "z": "force"}
        ),
        KinestheticSegment("reach_bowl", float(t_lift), float(times[-1]), BOWL, dict(all_position)),
    ]
    object_poses = {
        GRATER: (grater_position, grater_rotation.as_quat()),
        BOWL: (bowl_position, bowl_rotation.as_quat()),
    }
    return KinestheticDemonstration(
        truth, samples, streams, segments, object_poses, float(normal_force), index
    )


def _regular_stamps(rng: np.random.Generator, end: float, rate_hz: float) -> FloatArray:
    """A sensor's own clock: nominal rate with a small jitter."""
    n = int(end * rate_hz)
    stamps = (np.arange(n) + rng.uniform(0.0, 0.5)) / rate_hz
    stamps += rng.normal(0.0, 0.05 / rate_hz, n)
    return quantized_stamps(np.sort(stamps[(stamps >= 0.0) & (stamps < end)]))
