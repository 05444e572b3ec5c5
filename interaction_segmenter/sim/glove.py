"""Data-glove demonstrations: a hand picks up two objects in turn, carries and puts them down.

Recorded at about 30 Hz: 22 joint angles of a CyberGlove-like data glove
(`sensor_msgs/JointState`, radians), the hand's pose and both objects' poses (motion
capture). The hand reaches an object (fingers preshape), closes on it (the joint angles
flex to the object's grasp posture: a power grasp for the cup, a precision pinch for the
box), carries it (the object moves rigidly with the hand), puts it down, opens and goes back
to rest. Each object is picked 1-2 times; the order and the timing vary per seed.

Styles (`GloveStyle`, named presets in `GLOVE_STYLES`) vary the person and the session: 2 to
4 objects (cup, box, ball: a spherical grasp, bottle: a lateral grasp), a speed factor on every
duration, the glove's per-joint calibration (the glove reads gain * angle + offset, gain uniform
in a range, offset normal), re-grasps (the object is put down, let go, grasped again on the spot
and carried a little further: two held intervals with a short empty gap), idle periods, and a
target length (``target_frames``: picks are added, objects in turn, until the sequence is that
long, e.g. 350-400 or ~1500 frames). The default style reproduces the original two-object sequences
exactly. The scene names the hand as ``glove_body``; ``objects`` are the objects only.

Ground truth, per glove frame (one label per JointState message): "" (empty hand) or the name
of the held object, from the moment the hand has closed on it until it starts opening.
An object moves only while it is held.

Ground-truth JSON (``<name>.truth.json``)::

    {"family": "glove", "rate_hz": 30.0, "hand": "hand", "objects": ["cup", "box", ...],
     "joint_names": ["thumb_rotation", ...],
     "frames": {"times": [0.013, 0.046, ...], "label": ["", "", "cup", ...]},
     "phases": [{"a": "hand", "b": "cup", "intervals": [[t0, t1], ...]}, ...]}

``frames.times`` are the JointState header stamps; ``phases`` is the same truth in the
labels format of `io.labels` (hand-object intervals from the first to the last held frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import (
    BodySamples,
    PairPhases,
    PoseTracks,
    Scene,
    StreamSamples,
)
from interaction_segmenter.sim.keyframes import KeyframeTrajectory
from interaction_segmenter.sim.motion import (
    FloatArray,
    minimum_jerk,
    sign_continuous,
    smooth_noise,
)
from interaction_segmenter.sim.tracker import TrackerStyle, quantized_stamps, track_body

HAND, CUP, BOX, BALL, BOTTLE = "hand", "cup", "box", "ball", "bottle"
OBJECTS = (CUP, BOX, BALL, BOTTLE)
JOINT_STATE_TOPIC = "/glove/joint_states"
JOINT_NAMES = (
    "thumb_rotation",
    "thumb_mcp",
    "thumb_ip",
    "thumb_index_abduction",
    "index_mcp",
    "index_pip",
    "index_dip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "middle_index_abduction",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "ring_middle_abduction",
    "pinky_mcp",
    "pinky_pip",
    "pinky_dip",
    "pinky_ring_abduction",
    "palm_arch",
    "wrist_pitch",
    "wrist_yaw",
)
# Joint angles (rad) of a relaxed open hand and of each object's grasp, in JOINT_NAMES order.
# fmt: off
OPEN_POSTURE = np.array([
    0.3, 0.1, 0.1, 0.3, 0.15, 0.2, 0.1, 0.15, 0.2, 0.1, 0.1,
    0.15, 0.2, 0.1, 0.1, 0.15, 0.2, 0.1, 0.15, 0.05, 0.0, 0.0,
])
GRASP_POSTURE = {
    CUP: np.array([  # power grasp around a cylinder
        0.9, 0.6, 0.5, 0.5, 0.9, 1.1, 0.6, 0.95, 1.15, 0.65, 0.05,
        1.0, 1.2, 0.7, 0.05, 1.05, 1.2, 0.7, 0.05, 0.4, 0.1, 0.05,
    ]),
    BOX: np.array([  # precision pinch between thumb, index and middle
        1.1, 0.4, 0.3, 0.7, 0.7, 0.6, 0.3, 0.65, 0.55, 0.3, 0.15,
        0.4, 0.5, 0.3, 0.1, 0.35, 0.45, 0.25, 0.1, 0.2, -0.1, 0.1,
    ]),
    BALL: np.array([  # spherical grasp: every finger half closed, spread
        0.8, 0.5, 0.4, 0.6, 0.6, 0.75, 0.45, 0.6, 0.8, 0.45, 0.2,
        0.6, 0.8, 0.45, 0.2, 0.6, 0.75, 0.4, 0.2, 0.3, 0.05, -0.05,
    ]),
    BOTTLE: np.array([  # lateral grasp of a thin cylinder: fingers wrapped, thumb over them
        0.6, 0.7, 0.6, 0.2, 1.2, 1.3, 0.8, 1.25, 1.35, 0.8, 0.0,
        1.25, 1.35, 0.8, 0.0, 1.2, 1.3, 0.75, 0.0, 0.5, 0.2, -0.1,
    ]),
}
# fmt: on
OBJECT_HEIGHT = {CUP: 0.05, BOX: 0.03, BALL: 0.04, BOTTLE: 0.12}


@dataclass(frozen=True)
class GloveStyle:
    rate_hz: float = 30.0
    internal_rate_hz: float = 120.0  # the simulation's own clock (truth is decimated)
    picks_per_object: tuple[int, int] = (1, 2)
    reach_s: tuple[float, float] = (0.9, 1.6)
    close_s: tuple[float, float] = (0.35, 0.6)
    carry_s: tuple[float, float] = (1.0, 2.0)
    hold_s: tuple[float, float] = (0.2, 1.2)  # held still before putting down / after
    open_s: tuple[float, float] = (0.3, 0.5)
    idle_s: tuple[float, float] = (0.8, 3.0)
    joint_noise_rad: float = 0.02
    posture_spread_rad: float = 0.05  # grasps differ a little each time
    hand_drift_m: float = 0.003
    min_frames: int = 350
    max_frames: int = 2000
    # Person and session style (the defaults reproduce the original two-object sequences).
    n_objects: int = 2  # 2, 3 or 4 (cup, box, ball, bottle)
    speed: float = 1.0  # divides every duration above
    calibration_gain: tuple[float, float] = (1.0, 1.0)  # per joint, uniform in this range
    calibration_offset_rad: float = 0.0  # per joint, normal spread of the sensor offset
    regrasp_probability: float = 0.0  # per pick: put down, let go, grasp again, carry on
    target_frames: tuple[int, int] | None = None  # picks are added until inside this range
    tracker: TrackerStyle = field(
        default_factory=lambda: TrackerStyle(
            occlusions_per_minute=1.0, single_flip_probability=0.02
        )
    )


# Named styles: train on one person, test on others (issue 9).
GLOVE_STYLES: dict[str, GloveStyle] = {
    "default": GloveStyle(),
    # the training person: short sequences like the paper's (350-400 frames)
    "person_a": GloveStyle(target_frames=(350, 400), idle_s=(0.6, 1.5)),
    # another person: other calibration, faster, re-grasps, longer idle periods
    "person_b": GloveStyle(
        target_frames=(350, 400),
        speed=1.25,
        calibration_gain=(0.92, 1.08),
        calibration_offset_rad=0.04,
        regrasp_probability=0.35,
        idle_s=(0.8, 2.5),
    ),
    "person_b_long": GloveStyle(
        target_frames=(1450, 1550),
        speed=1.25,
        calibration_gain=(0.92, 1.08),
        calibration_offset_rad=0.04,
        regrasp_probability=0.35,
        idle_s=(0.8, 2.5),
    ),
    # brisk, with a third object (ball)
    "person_c_3obj": GloveStyle(
        target_frames=(350, 400),
        n_objects=3,
        speed=1.5,
        calibration_gain=(0.95, 1.05),
        calibration_offset_rad=0.03,
        regrasp_probability=0.2,
        idle_s=(0.5, 1.0),
    ),
    # Held-out styles (never used to choose a default): another glove whose sensors read
    # 0.6-0.8 of the angle with large offsets, a slow person; a brisk person who re-grasps
    # often; four objects (a bottle besides); and the long forms of the first two.
    "glove_other_slow": GloveStyle(
        target_frames=(350, 420),
        speed=0.8,
        calibration_gain=(0.6, 0.8),
        calibration_offset_rad=0.15,
        regrasp_probability=0.2,
        idle_s=(0.8, 2.0),
    ),
    "person_d_fast": GloveStyle(
        target_frames=(350, 420),
        speed=1.6,
        calibration_gain=(0.85, 1.2),
        calibration_offset_rad=0.08,
        regrasp_probability=0.5,
        idle_s=(0.4, 1.2),
    ),
    "person_e_4obj": GloveStyle(
        target_frames=(650, 750),
        n_objects=4,
        speed=1.2,
        calibration_gain=(0.9, 1.1),
        calibration_offset_rad=0.05,
        regrasp_probability=0.3,
        idle_s=(0.5, 1.5),
    ),
    "glove_other_slow_long": GloveStyle(
        target_frames=(1450, 1550),
        speed=0.8,
        calibration_gain=(0.6, 0.8),
        calibration_offset_rad=0.15,
        regrasp_probability=0.2,
        idle_s=(0.8, 2.0),
    ),
    "person_d_fast_long": GloveStyle(
        target_frames=(1450, 1550),
        speed=1.6,
        calibration_gain=(0.85, 1.2),
        calibration_offset_rad=0.08,
        regrasp_probability=0.5,
        idle_s=(0.4, 1.2),
    ),
}


@dataclass
class SimulatedGlove:
    seed: int
    style: GloveStyle
    scene: Scene
    truth: PoseTracks  # hand, cup, box at the nominal rate (ideal)
    samples: dict[str, BodySamples]
    streams: dict[str, StreamSamples]  # JOINT_STATE_TOPIC -> (N, 22) joint angles
    frame_labels: list[str]  # per JointState message: "" or the held object
    phases: list[PairPhases]

    def truth_dict(self) -> dict[str, Any]:
        joint = self.streams[JOINT_STATE_TOPIC]
        return {
            "family": "glove",
            "rate_hz": self.style.rate_hz,
            "hand": HAND,
            "objects": list(glove_objects(self.style)),
            "joint_names": list(JOINT_NAMES),
            "frames": {"times": joint.stamps.tolist(), "label": list(self.frame_labels)},
            "phases": [
                {"a": p.a, "b": p.b, "intervals": [list(i) for i in p.intervals]}
                for p in self.phases
            ],
        }


def glove_objects(style: GloveStyle) -> tuple[str, ...]:
    if style.n_objects not in (2, 3, 4):
        raise ValueError("the glove simulator has 2, 3 or 4 objects")
    return OBJECTS[: style.n_objects]


def glove_scene(style: GloveStyle) -> Scene:
    return Scene(
        rate_hz=style.rate_hz,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=glove_objects(style),
        joint_state_topic=JOINT_STATE_TOPIC,
        glove_body=HAND,
    )


def _scaled(style: GloveStyle) -> GloveStyle:
    """Durations divided by the style's speed."""
    if style.speed == 1.0:
        return style
    k = 1.0 / style.speed
    return replace(
        style,
        reach_s=(style.reach_s[0] * k, style.reach_s[1] * k),
        close_s=(style.close_s[0] * k, style.close_s[1] * k),
        carry_s=(style.carry_s[0] * k, style.carry_s[1] * k),
        hold_s=(style.hold_s[0] * k, style.hold_s[1] * k),
        open_s=(style.open_s[0] * k, style.open_s[1] * k),
        idle_s=(style.idle_s[0] * k, style.idle_s[1] * k),
    )


def _pick_order(rng: np.random.Generator, style: GloveStyle, objects: tuple[str, ...]) -> list[str]:
    if style.target_frames is None:
        picks_of = {
            obj: int(rng.integers(style.picks_per_object[0], style.picks_per_object[1] + 1))
            for obj in objects
        }
        shuffled = [obj for obj in objects for _ in range(picks_of[obj])]
        rng.shuffle(shuffled)
        return shuffled
    # Enough picks for the target length (mean pick duration from the style), objects in turn
    # in a random order, never the same object twice in a row.
    mean = (
        sum(sum(r) / 2 for r in (style.reach_s, style.close_s, style.carry_s, style.open_s))
        + sum(style.reach_s) / 2
        + 1.3 * sum(style.hold_s) / 2
        + sum(style.idle_s) / 2
        + 0.1
    ) * (1.0 + 0.5 * style.regrasp_probability)
    wanted = sum(style.target_frames) / 2 / style.rate_hz - sum(style.idle_s) / 2
    count = max(len(objects), round(wanted / mean))
    order: list[str] = []
    while len(order) < count:
        batch = list(rng.permutation(objects))
        if order and batch[0] == order[-1]:
            batch.reverse()
        order.extend(str(o) for o in batch)
    return order[:count]


@dataclass(frozen=True)
class _Pick:
    obj: str
    closed: float  # hand closed on the object: held from here
    opening: float  # starts opening: held until here


def simulate_glove(seed: int, style: GloveStyle | None = None) -> SimulatedGlove:
    """One glove demonstration, deterministic per (seed, style); 350-2000 glove frames."""
    given = style or GloveStyle()
    style = _scaled(given)
    objects = glove_objects(style)
    rng = np.random.default_rng(seed)
    order = _pick_order(rng, style, objects)
    # Objects lie on the table in front of the hand; spots alternate as they are moved.
    spots = {
        CUP: [np.array([0.35, 0.15]), np.array([0.45, 0.30])],
        BOX: [np.array([0.40, -0.15]), np.array([0.50, -0.02])],
        BALL: [np.array([0.60, 0.10]), np.array([0.62, -0.12])],
        BOTTLE: [np.array([0.30, -0.35]), np.array([0.55, -0.30])],
    }
    object_rest = {
        obj: (
            np.append(spots[obj][0] + rng.normal(0, 0.02, 2), OBJECT_HEIGHT[obj] / 2),
            Rotation.from_euler("z", rng.uniform(-0.6, 0.6)),
        )
        for obj in objects
    }
    initial_pose = dict(object_rest)
    rest_position = np.array([0.15, 0.0, 0.12])
    palm_down = Rotation.from_euler("x", np.pi)
    # hand frame above the object's centre
    grasp_height = {CUP: 0.05, BOX: 0.06, BALL: 0.05, BOTTLE: 0.04}

    # Hand keyframes and grasp events.
    key_times = [0.0]
    key_positions = [rest_position]
    key_rotations = [palm_down]
    picks: list[_Pick] = []
    lifts: list[tuple[float, float, float]] = []  # carry start, end, lift height
    postures: list[tuple[float, float, FloatArray, FloatArray]] = []  # t0, t1, from, to
    where = {obj: 0 for obj in objects}
    t = rng.uniform(*style.idle_s)
    key_times.append(t)
    key_positions.append(rest_position)
    key_rotations.append(palm_down)
    posture = OPEN_POSTURE
    for obj in order:
        position, rotation = object_rest[obj]
        grasp_rotation = rotation * palm_down
        at_object = position + np.array([0.0, 0.0, grasp_height[obj]])
        t += rng.uniform(*style.reach_s)
        key_times.append(t)
        key_positions.append(at_object)
        key_rotations.append(grasp_rotation)
        grasp = GRASP_POSTURE[obj] + rng.normal(0.0, style.posture_spread_rad, len(JOINT_NAMES))
        closing = rng.uniform(*style.close_s)
        postures.append((t - 0.3 * closing, t + 0.7 * closing, posture, grasp))
        closed = t + 0.7 * closing
        t = closed + rng.uniform(*style.hold_s) * 0.3
        key_times.append(t)
        key_positions.append(at_object)
        key_rotations.append(grasp_rotation)
        # Carry to the object's other spot, turning it on the way.
        where[obj] = 1 - where[obj]
        target_xy = spots[obj][where[obj]] + rng.normal(0, 0.02, 2)
        new_rotation = Rotation.from_euler("z", rng.uniform(-0.6, 0.6))
        new_position = np.append(target_xy, OBJECT_HEIGHT[obj] / 2)
        carry_start = t
        t += rng.uniform(*style.carry_s)
        lifts.append((carry_start, t, rng.uniform(0.08, 0.15)))
        key_times.append(t)
        key_positions.append(new_position + np.array([0.0, 0.0, grasp_height[obj]]))
        key_rotations.append(new_rotation * palm_down)
        t += rng.uniform(*style.hold_s)
        key_times.append(t)
        key_positions.append(key_positions[-1])
        key_rotations.append(key_rotations[-1])
        if style.regrasp_probability > 0 and rng.random() < style.regrasp_probability:
            # Re-grasp: let go on the spot, close again and carry it a little further.
            opening = rng.uniform(*style.open_s)
            picks.append(_Pick(obj, float(closed), float(t)))
            postures.append((t, t + opening, grasp, OPEN_POSTURE))
            t += opening + rng.uniform(0.3, 0.8) / style.speed
            key_times.append(t)
            key_positions.append(key_positions[-1])
            key_rotations.append(key_rotations[-1])
            grasp = GRASP_POSTURE[obj] + rng.normal(0.0, style.posture_spread_rad, len(JOINT_NAMES))
            closing = rng.uniform(*style.close_s)
            postures.append((t, t + closing, OPEN_POSTURE, grasp))
            closed = t + closing
            t = closed + 0.1
            key_times.append(t)
            key_positions.append(key_positions[-1])
            key_rotations.append(key_rotations[-1])
            carry_start = t
            step_xy = rng.normal(0, 0.04, 2)
            t += rng.uniform(*style.carry_s) * 0.6
            lifts.append((carry_start, t, rng.uniform(0.03, 0.06)))
            key_times.append(t)
            key_positions.append(key_positions[-1] + np.append(step_xy, 0.0))
            key_rotations.append(key_rotations[-1])
            new_position = new_position + np.append(step_xy, 0.0)
            t += rng.uniform(*style.hold_s) * 0.5
            key_times.append(t)
            key_positions.append(key_positions[-1])
            key_rotations.append(key_rotations[-1])
        opening = rng.uniform(*style.open_s)
        picks.append(_Pick(obj, float(closed), float(t)))
        postures.append((t, t + opening, grasp, OPEN_POSTURE))
        posture = OPEN_POSTURE
        object_rest[obj] = (new_position, new_rotation)
        t += opening + 0.1
        key_times.append(t)
        key_positions.append(key_positions[-1])
        key_rotations.append(key_rotations[-1])
        t += rng.uniform(*style.reach_s)
        key_times.append(t)
        key_positions.append(rest_position + rng.normal(0, 0.01, 3))
        key_rotations.append(palm_down)
        t += rng.uniform(*style.idle_s)
        key_times.append(t)
        key_positions.append(key_positions[-1])
        key_rotations.append(palm_down)
    low, high = style.target_frames or (style.min_frames, style.max_frames)
    duration = float(np.clip(t, low / style.rate_hz + 0.5, high / style.rate_hz - 0.5))
    if duration > t:
        key_times.append(duration)
        key_positions.append(key_positions[-1])
        key_rotations.append(palm_down)
    hand_path = KeyframeTrajectory(
        np.array(key_times), np.stack(key_positions), Rotation.concatenate(key_rotations)
    )

    # Simulate on a fine clock, then decimate to the nominal rate for the ideal tracks.
    fine = np.arange(0.0, duration, 1.0 / style.internal_rate_hz)
    n = len(fine)
    hand_positions = hand_path.positions_at(fine)
    for start, end, height in lifts:  # objects are lifted while carried
        progress = np.clip((fine - start) / (end - start), 0.0, 1.0)
        hand_positions[:, 2] += height * 16.0 * progress**2 * (1.0 - progress) ** 2
    hand_positions += smooth_noise(rng, n, 3, style.internal_rate_hz, 0.4, style.hand_drift_m)
    hand_rotations = hand_path.rotations_at(fine)
    body_positions = {HAND: hand_positions}
    body_quaternions = {HAND: hand_rotations.as_quat()}
    held = {obj: np.zeros(n, dtype=bool) for obj in objects}
    for obj in objects:
        first_position, first_rotation = initial_pose[obj]
        positions = np.tile(first_position, (n, 1))
        rotations = np.tile(first_rotation.as_quat(), (n, 1))
        current_position, current_rotation = first_position, first_rotation
        for pick in (p for p in picks if p.obj == obj):
            start = int(np.searchsorted(fine, pick.closed))
            end = min(int(np.searchsorted(fine, pick.opening)), n - 1)
            if start >= n:
                continue
            positions[start:] = current_position
            rotations[start:] = current_rotation.as_quat()
            # Rigid with the hand from the closing on: offset fixed at the first held frame.
            in_hand_rotation = hand_rotations[start].inv() * current_rotation
            in_hand_position = (
                hand_rotations[start].inv().apply(current_position - hand_positions[start])
            )
            span = slice(start, end + 1)
            carried_rotation = hand_rotations[span] * in_hand_rotation
            positions[span] = hand_positions[span] + hand_rotations[span].apply(in_hand_position)
            rotations[span] = carried_rotation.as_quat()
            held[obj][span] = True
            current_position = positions[end].copy()
            current_rotation = Rotation.from_quat(rotations[end])
            positions[end:] = current_position
            rotations[end:] = current_rotation.as_quat()
        body_positions[obj] = positions
        body_quaternions[obj] = rotations

    step = round(style.internal_rate_hz / style.rate_hz)
    coarse = fine[::step]
    bodies = (HAND, *objects)
    truth = PoseTracks(
        bodies=bodies,
        times=coarse,
        positions=np.stack([body_positions[b][::step] for b in bodies]),
        quaternions=np.stack([sign_continuous(body_quaternions[b][::step]) for b in bodies]),
        valid=np.ones((len(bodies), len(coarse)), dtype=bool),
    )
    samples = {
        body: track_body(
            rng,
            fine,
            body_positions[body],
            sign_continuous(body_quaternions[body]),
            style.rate_hz,
            style.tracker,
        )
        for body in bodies
    }

    # The glove's own clock: about 30 Hz with jitter, no dropouts (wired).
    glove_times = quantized_stamps(
        np.cumsum(np.full(int(duration * style.rate_hz) + 2, 1.0 / style.rate_hz))
        - 1.0 / style.rate_hz
        + rng.uniform(0.0, 0.5 / style.rate_hz)
        + rng.normal(0.0, 0.002, int(duration * style.rate_hz) + 2)
    )
    glove_times = np.sort(glove_times[(glove_times >= 0.0) & (glove_times < fine[-1])])
    joints = np.tile(OPEN_POSTURE, (len(glove_times), 1))
    for t0, t1, start_posture, end_posture in postures:
        s = minimum_jerk((glove_times - t0) / (t1 - t0))[:, None]
        inside = glove_times >= t0
        joints[inside] = (start_posture + s * (end_posture - start_posture))[inside]
    joints += smooth_noise(
        rng, len(glove_times), len(JOINT_NAMES), style.rate_hz, 3.0, style.joint_noise_rad
    )
    if style.calibration_gain != (1.0, 1.0) or style.calibration_offset_rad > 0:
        # The person's calibration: the glove reads gain * angle + offset per joint.
        gain = rng.uniform(*style.calibration_gain, len(JOINT_NAMES))
        offset = rng.normal(0.0, style.calibration_offset_rad, len(JOINT_NAMES))
        joints = joints * gain + offset
    labels = [""] * len(glove_times)
    for pick in picks:
        for i in np.flatnonzero((glove_times >= pick.closed) & (glove_times <= pick.opening)):
            labels[i] = pick.obj
    phases = [
        PairPhases(
            HAND,
            obj,
            [(p.closed, p.opening) for p in picks if p.obj == obj],
        )
        for obj in objects
    ]
    streams = {JOINT_STATE_TOPIC: StreamSamples(glove_times, joints, JOINT_NAMES)}
    return SimulatedGlove(seed, given, glove_scene(style), truth, samples, streams, labels, phases)
