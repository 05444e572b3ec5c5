"""Assembly demonstrations: two hands with three finger markers each assemble 3-6 parts.

The simulation is a frame loop at the nominal rate. Each hand runs a behaviour (a Python
generator that advances one frame per step) built from primitives: minimum-jerk moves,
closing fingers on a part, carrying, placing, releasing. Physics is kept by construction:

* a part moves only while a hand drives it, and a hand drives a part only after all its
  fingers are in contact: parts never move outside a labelled phase;
* a finger in contact is rigid with the part (plus a bounded jitter and a slow slip);
* a placement ends exactly at the constraint transform (the hand's tremor fades out during
  the final approach, as a careful human's does), and the parts are then merged into one
  rigid group: constraints hold exactly from attachment on;
* a resting hand drifts (slow smooth noise) and trembles; its fingers move a little
  relative to it.

A demonstration: the base is moved to the middle, parts are attached to it (some first
into a sub-assembly that is then moved as one), one part is handed over between the hands
(or to a helper's hand across the table, `third_hand`), the hands work at the same time
where their tasks allow, loose parts and the assembly get brief displacement touches
(1-2 s), idle pauses separate the tasks, and at the end the finished assembly is lifted,
turned for a look and put back down.

Ground truth follows io/labels.py: a hand (or finger) is in a phase with every part of the
(sub-)assembly it holds, as that assembly was when the contact began; two attached parts
are in a phase from their attachment to the end. Finger-object phases are in the same
`phases` list with `a` = the finger name; hand phases are the finger vote (2 of 3).
Object pairs are ordered by assembly order (`a` came first), and every object pair in a
phase has a constraint: the pose of `b` in `a`'s frame, `time_established` = attachment.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from interaction_segmenter.common.types import (
    BodySamples,
    ConstraintEstimate,
    PairPhases,
    PoseTracks,
    Results,
    Scene,
)
from interaction_segmenter.sim.motion import (
    UP,
    FloatArray,
    PoseInterpolator,
    intervals_from_mask,
    invert_pose,
    lift_bump,
    make_pose,
    matrices_to_arrays,
    minimum_jerk,
    rotation_about_z,
    rotation_angle,
    rotvec_matrix,
    smooth_noise,
)
from interaction_segmenter.sim.tracker import TrackerStyle, common_tracker_offset, track_body

# Part name -> box size (length along x, width along y (the grasp axis), height along z), m.
PART_SIZES: dict[str, tuple[float, float, float]] = {
    "base_plate": (0.24, 0.07, 0.02),
    "long_side_1": (0.20, 0.05, 0.012),
    "short_side_1": (0.12, 0.05, 0.012),
    "handle": (0.10, 0.025, 0.025),
    "bracket": (0.08, 0.035, 0.02),
    "long_side_2": (0.20, 0.05, 0.012),
    "cap": (0.07, 0.05, 0.015),
}
BASE_PART = "base_plate"
SLOTS_ON_BASE = (-0.095, -0.048, 0.0, 0.048, 0.095)
POSE_TOPIC = "/mocap/{body}/pose"


@dataclass(frozen=True)
class AssemblyStyle:
    """How the demonstrator behaves. Ranges are (low, high), drawn uniformly per use."""

    rate_hz: float = 120.0
    n_parts: tuple[int, int] = (3, 5)  # inclusive range, 3..6
    reach_speed_m_s: float = 0.40
    transport_speed_m_s: float = 0.30
    duration_jitter: float = 0.15  # relative spread of every movement duration
    lift_height_m: tuple[float, float] = (0.06, 0.12)
    finger_close_s: tuple[float, float] = (0.15, 0.30)
    finger_stagger_s: tuple[float, float] = (0.0, 0.07)
    settle_s: tuple[float, float] = (0.08, 0.25)  # fingers closed -> part starts moving
    hold_before_release_s: tuple[float, float] = (0.15, 0.40)
    descend_s: tuple[float, float] = (0.40, 0.65)
    idle_gap_s: tuple[float, float] = (0.4, 1.8)
    long_idle_probability: float = 0.25
    long_idle_s: tuple[float, float] = (2.5, 5.0)
    grasp_offset_m: float = 0.02  # along the part's long axis, uniform in +-offset
    hand_drift_m: float = 0.003  # slow drift of a hand (std)
    hand_drift_rad: float = 0.02
    hand_tremor_m: float = 0.0003
    finger_free_motion_m: float = 0.002  # fingers relative to a free hand (std)
    finger_jitter_m: float = 0.0003  # finger against the held part (std)
    finger_jitter_rad: float = 0.004
    slip_max_m: float = 0.0012  # total slip of a finger over one grasp
    slip_rate_m_s: float = 0.0008
    touches: tuple[int, int] = (1, 2)  # brief displacement touches per demonstration
    # Planned hand-phase length of a touch; the real one is up to 0.08 s shorter or 0.06 s
    # longer (finger stagger), so keep it within (1.08, 1.94) for touches of 1-2 s.
    touch_s: tuple[float, float] = (1.1, 1.9)
    touch_distance_m: tuple[float, float] = (0.03, 0.07)
    sub_assembly_probability: float = 0.8  # with 4+ parts
    handover_probability: float = 0.8
    # At the end the finished assembly is lifted, turned to look at it and put back: every
    # attached pair then moves together at least once (else a pair attached to a base that
    # never moves again shows no joint motion at all).
    inspection_probability: float = 1.0
    inspection_lift_m: tuple[float, float] = (0.10, 0.16)
    inspection_hold_s: tuple[float, float] = (0.6, 1.4)
    third_hand: bool = False  # a helper across the table takes the hand-over (cooperative)
    # After a release the hand may stay next to (or on) the part, still, for a while, and
    # may then grasp the same part again and slide it (a re-grasp after a pause).
    rest_after_release_probability: float = 0.0
    rest_after_release_s: tuple[float, float] = (3.0, 30.0)
    rest_offset_m: tuple[float, float] = (0.01, 0.05)  # how far the hand stays from the part
    regrasp_probability: float = 0.0  # after such a rest
    max_duration_s: float = 400.0
    tracker: TrackerStyle = field(default_factory=TrackerStyle)


STYLES: dict[str, AssemblyStyle] = {
    "default": AssemblyStyle(),
    # A quick, steady demonstrator on a clean tracker.
    "brisk": AssemblyStyle(
        reach_speed_m_s=0.55,
        transport_speed_m_s=0.42,
        lift_height_m=(0.05, 0.09),
        settle_s=(0.05, 0.15),
        hold_before_release_s=(0.1, 0.25),
        idle_gap_s=(0.3, 1.2),
        long_idle_probability=0.15,
        grasp_offset_m=0.01,
        hand_drift_m=0.002,
        finger_jitter_m=0.0002,
        touch_s=(1.1, 1.5),
        tracker=TrackerStyle(
            drop_probability=0.02, occlusions_per_minute=1.0, position_noise_m=0.0003
        ),
    ),
    # A slow, hesitant demonstrator on a noisier tracker with more occlusions.
    "hesitant": AssemblyStyle(
        reach_speed_m_s=0.28,
        transport_speed_m_s=0.22,
        duration_jitter=0.25,
        lift_height_m=(0.08, 0.15),
        settle_s=(0.15, 0.35),
        hold_before_release_s=(0.25, 0.6),
        idle_gap_s=(0.8, 2.5),
        long_idle_probability=0.35,
        grasp_offset_m=0.03,
        hand_drift_m=0.004,
        hand_tremor_m=0.0005,
        finger_jitter_m=0.0004,
        touch_s=(1.4, 1.92),
        tracker=TrackerStyle(
            rate_fraction=(0.8, 0.95),
            drop_probability=0.07,
            occlusions_per_minute=3.0,
            position_noise_m=0.0006,
            rotation_noise_rad=0.004,
        ),
    ),
    # A real tracker's and a real demonstrator's habits (issue 11): a magnetic tracker (bodies
    # at ~75 % of the nominal clock with irregular gaps, strongly low-passed noise, slow drift,
    # one re-initialisation jump), a partner's hand taking the hand-over, hands resting still
    # next to parts after releasing them (seconds to tens of seconds), re-grasps of the same
    # part after such a pause, parts slid further along the table.
    "realistic": AssemblyStyle(
        reach_speed_m_s=0.35,
        transport_speed_m_s=0.26,
        duration_jitter=0.2,
        idle_gap_s=(0.6, 2.0),
        touches=(1, 2),
        touch_distance_m=(0.04, 0.12),
        third_hand=True,
        rest_after_release_probability=0.5,
        regrasp_probability=0.4,
        max_duration_s=700.0,
        tracker=TrackerStyle(
            rate_fraction=(0.88, 0.94),
            stamp_jitter_s=0.0015,
            drop_probability=0.04,
            burst_max_samples=6,
            occlusions_per_minute=1.5,
            position_noise_m=0.0005,
            rotation_noise_rad=0.004,
            noise_cutoff_hz=2.5,
            drift_m=0.0005,
            common_drift_m=0.003,
            reinit_jumps=1,
        ),
    ),
}


@dataclass(frozen=True)
class SimulatedAction:
    """One task a hand performed, for plots and sanity checks."""

    hand: str
    kind: str  # relocate | attach | push | give | take | inspect | rest (still, after
    # a release) | regrasp (of the part rested beside)
    part: str
    start: float
    end: float


@dataclass
class SimulatedAssembly:
    """An assembly demonstration with its ground truth."""

    seed: int
    style: AssemblyStyle
    scene: Scene
    truth: PoseTracks  # ideal poses of every scene body at the nominal rate
    samples: dict[str, BodySamples]  # what the tracker delivered, per body
    labels: Results  # hand, finger and object-pair phases, constraints, assembly order
    actions: list[SimulatedAction]

    @property
    def duration(self) -> float:
        return float(self.truth.times[-1] - self.truth.times[0])


def simulate_assembly(
    seed: int, style: AssemblyStyle | None = None, n_parts: int | None = None
) -> SimulatedAssembly:
    """Simulate one assembly demonstration, deterministic per (seed, style, n_parts)."""
    style = style or AssemblyStyle()
    rng = np.random.default_rng(seed)
    if n_parts is None:
        n_parts = int(rng.integers(style.n_parts[0], style.n_parts[1] + 1))
    if not 3 <= n_parts <= 6:
        raise ValueError(f"n_parts must be 3..6, got {n_parts}")
    simulation = _AssemblySimulation(rng, style, n_parts)
    simulation.run()
    return simulation.result(seed)


# --------------------------------------------------------------------------- world state


class _Finger:
    FREE, CLOSING, ATTACHED, OPENING = range(4)

    def __init__(self, name: str, rest_offset: FloatArray, contact_rotation: FloatArray) -> None:
        self.name = name
        self.rest_offset = rest_offset  # pose relative to the hand when open
        self.contact_rotation = contact_rotation  # orientation relative to the hand in contact
        self.mode = _Finger.FREE
        self.pose = np.eye(4)
        self.interpolator: PoseInterpolator | None = None
        self.first_frame = 0
        self.last_frame = 0
        self.part = ""
        self.in_part = np.eye(4)  # pose in the part frame while attached
        self.slip_direction = np.zeros(3)
        self.contact_frame = 0


class _Hand:
    def __init__(self, name: str, fingers: list[_Finger], rest_pose: FloatArray) -> None:
        self.name = name
        self.fingers = fingers
        self.rest_pose = rest_pose
        self.plan = rest_pose.copy()  # intended pose, without drift and tremor
        self.envelope = 1.0  # how much drift and tremor is applied (0 during fine work)
        self.actual = rest_pose.copy()
        self.drift_position = np.zeros((0, 3))
        self.drift_rotation = np.zeros((0, 3))
        self.behaviour: Iterator[None] | None = None
        self.finished = False


class _Group:
    """Rigidly connected parts: pose of the root part plus each member's pose in it."""

    def __init__(self, root_part: str, pose: FloatArray) -> None:
        self.root = pose.copy()
        self.members: dict[str, FloatArray] = {root_part: np.eye(4)}
        self.driver: _Hand | None = None
        self.driver_offset: FloatArray | None = None  # root in the driving hand's frame


@dataclass
class _Task:
    name: str
    hand: str
    kind: str
    part: str
    run: Callable[[], Generator[None, None, None]]
    locks: frozenset[str]
    after: frozenset[str] = frozenset()


@dataclass
class _Handover:
    giver: str
    taker: str
    ready: bool = False  # the giver holds the part at the hand-over pose
    taken: bool = False  # all of the taker's fingers are on it
    released: bool = False  # the giver's fingers are off


@dataclass
class _Episode:
    finger: str
    parts: tuple[str, ...]
    first_frame: int
    last_frame: int = -1


# --------------------------------------------------------------------------- simulation


class _AssemblySimulation:
    def __init__(self, rng: np.random.Generator, style: AssemblyStyle, n_parts: int) -> None:
        self.rng = rng
        self.style = style
        self.dt = 1.0 / style.rate_hz
        self.max_frames = int(style.max_duration_s * style.rate_hz)
        self.frame = 0
        self.hands: dict[str, _Hand] = {}
        self.groups: list[_Group] = []
        self.group_of: dict[str, _Group] = {}
        self.parts: list[str] = []
        self.episodes: list[_Episode] = []
        self.open_episodes: dict[str, _Episode] = {}
        self.attachments: list[tuple[int, str, str, tuple[str, ...], tuple[str, ...]]] = []
        self.actions: list[SimulatedAction] = []
        self.done: set[str] = set()
        self.locked: set[str] = set()
        self.finger_record: list[FloatArray] = []
        self.part_record: list[FloatArray] = []
        self._make_hands()
        self.tasks = self._plan(n_parts)

    # ---- set-up

    def _make_hands(self) -> None:
        rng, style = self.rng, self.style
        n = self.max_frames
        # Right and left hands of the demonstrator; optionally a helper's hand across the
        # table (a second person, for cooperative demonstrations).
        sides = [
            ("right", np.array([0.32, -0.30, 0.09]), -0.3),
            ("left", np.array([-0.32, -0.30, 0.09]), 0.3),
        ]
        if style.third_hand:
            sides.append(("helper", np.array([0.05, 0.58, 0.09]), np.pi))
        for side, rest_position, rest_yaw in sides:
            rest = make_pose(
                rotvec_matrix(np.array([np.pi, 0.0, 0.0])) @ rotation_about_z(rest_yaw),
                rest_position + rng.normal(0.0, 0.01, 3),
            )
            fingers = []
            # Finger markers sit on the nails: thumb on one side of the grasp, index and
            # middle on the other; hand frame: x across the grasp, z toward the palm.
            for finger, rest_xyz, tilt in (
                ("thumb", (-0.050, 0.000, -0.020), 0.45),
                ("index", (0.050, 0.015, -0.025), -0.30),
                ("middle", (0.048, -0.016, -0.020), -0.35),
            ):
                rotation = rotvec_matrix(np.array([0.0, tilt + rng.normal(0.0, 0.05), 0.0]))
                rest_offset = make_pose(rotation, np.array(rest_xyz) + rng.normal(0, 0.002, 3))
                contact_rotation = rotation @ rotvec_matrix(
                    np.array([0.0, 0.25 * np.sign(tilt), 0])
                )
                fingers.append(_Finger(f"{side}_{finger}", rest_offset, contact_rotation))
            hand = _Hand(f"{side}_hand", fingers, rest)
            hand.drift_position = smooth_noise(
                rng, n, 3, style.rate_hz, 0.3, style.hand_drift_m
            ) + smooth_noise(rng, n, 3, style.rate_hz, 8.0, style.hand_tremor_m)
            hand.drift_rotation = smooth_noise(rng, n, 3, style.rate_hz, 0.3, style.hand_drift_rad)
            self.hands[hand.name] = hand
        self.finger_free_position = {
            f.name: smooth_noise(rng, n, 3, style.rate_hz, 1.0, style.finger_free_motion_m)
            for hand in self.hands.values()
            for f in hand.fingers
        }
        self.finger_free_rotation = {
            f.name: smooth_noise(rng, n, 3, style.rate_hz, 1.0, 0.03)
            for hand in self.hands.values()
            for f in hand.fingers
        }
        self.finger_jitter_position = {
            f.name: smooth_noise(rng, n, 3, style.rate_hz, 4.0, style.finger_jitter_m)
            for hand in self.hands.values()
            for f in hand.fingers
        }
        self.finger_jitter_rotation = {
            f.name: smooth_noise(rng, n, 3, style.rate_hz, 4.0, style.finger_jitter_rad)
            for hand in self.hands.values()
            for f in hand.fingers
        }

    def _uniform(self, bounds: tuple[float, float]) -> float:
        return float(self.rng.uniform(*bounds))

    def _jittered(self, seconds: float) -> float:
        return seconds * float(1.0 + self.rng.uniform(-1.0, 1.0) * self.style.duration_jitter)

    def _plan(self, n_parts: int) -> list[_Task]:
        """Decide who does what, lay the parts out accordingly, and build the task queues."""
        rng, style = self.rng, self.style
        others = [str(p) for p in rng.permutation([p for p in PART_SIZES if p != BASE_PART])]
        others = others[: n_parts - 1]
        main_side = "right" if rng.random() < 0.5 else "left"
        other_side = "left" if main_side == "right" else "right"
        loose = list(others)
        sub: list[str] = []
        if n_parts >= 4 and rng.random() < style.sub_assembly_probability:
            sub = loose[:2]
            loose = [p for p in loose if p not in sub]
        handed_over = loose.pop() if loose and rng.random() < style.handover_probability else ""
        side_of = {BASE_PART: main_side, **dict.fromkeys(sub, other_side)}
        if handed_over:
            side_of[handed_over] = other_side
        for index, part in enumerate(loose):
            side_of[part] = main_side if index % 2 == 0 else other_side
        self.parts = [BASE_PART, *others]
        self._lay_out(side_of)

        # Constraints: slots on the base for every part attached directly to it.
        slots = [float(s) for s in rng.permutation(SLOTS_ON_BASE)]
        direct_children = [*loose, *([handed_over] if handed_over else []), *sub[:1]]
        constraint_of: dict[str, tuple[str, FloatArray]] = {}
        for part, slot in zip(direct_children, slots, strict=False):
            constraint_of[part] = (BASE_PART, self._constraint_on(BASE_PART, part, slot))
        if sub:
            length = PART_SIZES[sub[0]][0]
            constraint_of[sub[1]] = (sub[0], self._constraint_on(sub[0], sub[1], 0.25 * length))

        main, other = f"{main_side}_hand", f"{other_side}_hand"
        queues: dict[str, list[_Task]] = {hand: [] for hand in self.hands}
        relocate = _Task(
            "relocate",
            main,
            "relocate",
            BASE_PART,
            lambda: self._relocate(main, BASE_PART),
            frozenset({"main"}),
        )
        n_touches = int(rng.integers(style.touches[0], style.touches[1] + 1))
        touch_loose = n_touches >= 1 and bool(loose or sub) and rng.random() < 0.6
        touch_main = n_touches - int(touch_loose)
        # A loose part on the other side is nudged out of the way first (both hands busy).
        if touch_loose:
            target = (sub[0] if sub else loose[0]) if rng.random() < 0.5 or not loose else loose[0]
            hand = f"{side_of[target]}_hand"
            queues[hand].append(self._push_task(f"push_{target}", hand, target, frozenset()))
        queues[main].append(relocate)
        if sub:
            queues[other].append(
                _Task(
                    "build_sub",
                    other,
                    "attach",
                    sub[1],
                    self._attach_runner(other, sub[1], constraint_of[sub[1]]),
                    frozenset(sub),
                )
            )
        first_attach = ""
        for part in loose:
            hand = f"{side_of[part]}_hand"
            name = f"attach_{part}"
            first_attach = first_attach or name
            queues[hand].append(
                _Task(
                    name,
                    hand,
                    "attach",
                    part,
                    self._attach_runner(hand, part, constraint_of[part]),
                    frozenset({"main", part}),
                    frozenset({"relocate"}),
                )
            )
        if handed_over:
            taker = "helper_hand" if style.third_hand else main
            handover = _Handover(other, taker)
            parent, constraint = constraint_of[handed_over]
            # The giver starts once the taker is nearly free (its last task before taking).
            taker_busy = frozenset({queues[taker][-1].name}) if queues[taker] else frozenset()
            taker_busy |= {"relocate"}
            queues[other].append(
                _Task(
                    "give",
                    other,
                    "give",
                    handed_over,
                    lambda: self._give(other, handed_over, handover),
                    frozenset({handed_over}),
                    taker_busy,
                )
            )
            queues[taker].append(
                _Task(
                    "take",
                    taker,
                    "take",
                    handed_over,
                    lambda: self._take(taker, handed_over, parent, constraint, handover),
                    # The main assembly is locked only once the giver is ready (see _take):
                    # locking it while waiting for the giver could deadlock the giver's queue.
                    frozenset(),
                    frozenset({"relocate"}),
                )
            )
            first_attach = first_attach or "take"
        if sub:
            queues[other].append(
                _Task(
                    "attach_sub",
                    other,
                    "attach",
                    sub[0],
                    self._attach_runner(other, sub[0], constraint_of[sub[0]]),
                    frozenset({"main", *sub}),
                    frozenset({"relocate", "build_sub"}),
                )
            )
            first_attach = first_attach or "attach_sub"
        for index in range(touch_main):
            hand = other if index % 2 == 0 else main
            queues[hand].append(
                self._push_task(
                    f"push_main_{index}", hand, BASE_PART, frozenset({first_attach or "relocate"})
                )
            )
        if rng.random() < style.inspection_probability:
            everything = frozenset(t.name for queue in queues.values() for t in queue)
            queues[main].append(
                _Task(
                    "inspect",
                    main,
                    "inspect",
                    BASE_PART,
                    lambda: self._inspect(main, BASE_PART),
                    frozenset({"main"}),
                    everything,
                )
            )
        return [task for queue in queues.values() for task in queue]

    def _push_task(self, name: str, hand: str, part: str, after: frozenset[str]) -> _Task:
        return _Task(
            name,
            hand,
            "push",
            part,
            lambda: self._push(hand, part),
            frozenset({"main"} if part == BASE_PART else {part}),
            after,
        )

    def _attach_runner(
        self, hand: str, part: str, parent_and_constraint: tuple[str, FloatArray]
    ) -> Callable[[], Generator[None, None, None]]:
        parent, constraint = parent_and_constraint
        return lambda: self._pick_and_attach(hand, part, parent, constraint)

    def _lay_out(self, side_of: dict[str, str]) -> None:
        """Parts lie flat on the table (z = 0 is its surface), each on its hand's side."""
        placed: list[FloatArray] = []
        for part in self.parts:
            sign = 1.0 if side_of.get(part, "right") == "right" else -1.0
            for _ in range(1000):
                xy = np.array([sign * self.rng.uniform(0.14, 0.40), self.rng.uniform(0.0, 0.28)])
                if all(np.linalg.norm(xy - other) > 0.13 for other in placed):
                    break
            placed.append(xy)
            height = PART_SIZES[part][2]
            yaw = self.rng.uniform(-0.9, 0.9)
            pose = make_pose(rotation_about_z(yaw), np.array([xy[0], xy[1], height / 2]))
            group = _Group(part, pose)
            self.groups.append(group)
            self.group_of[part] = group

    def _constraint_on(self, parent: str, child: str, slot: float) -> FloatArray:
        """Pose of `child` in `parent`'s frame: lying on its top face at `slot` along x, turned
        by a multiple of 90 degrees (parts stay flat: the pinch grasp keeps the fingers level,
        a roll in the hand would put a finger under the part)."""
        yaw = float(self.rng.choice([0.0, np.pi / 2, np.pi, -np.pi / 2]))
        rotation = rotation_about_z(yaw)
        lateral = float(self.rng.uniform(-0.005, 0.005))
        z = PART_SIZES[parent][2] / 2 + PART_SIZES[child][2] / 2
        return make_pose(rotation, np.array([slot, lateral, z]))

    # ---- queries

    def part_pose(self, part: str) -> FloatArray:
        group = self.group_of[part]
        return group.root @ group.members[part]

    @property
    def time(self) -> float:
        return self.frame * self.dt

    # ---- primitives (generators: one `yield` per frame)

    def _idle(self, seconds: float) -> Generator[None, None, None]:
        """Hold still (the hands keep their plan; drift and tremor go on)."""
        for _ in range(max(0, round(seconds / self.dt))):
            yield

    def _wait_until(self, condition: Callable[[], bool]) -> Generator[None, None, None]:
        while not condition():
            yield

    def _move(
        self,
        hand: _Hand,
        goal: FloatArray | Callable[[], FloatArray],
        seconds: float,
        envelope_end: float,
        bump: float = 0.0,
    ) -> Generator[None, None, None]:
        """Minimum-jerk move of the hand's plan pose (a lift bump raises the middle)."""
        target = goal() if callable(goal) else goal
        interpolator = PoseInterpolator(hand.plan, target)
        envelope_start = hand.envelope
        n = max(1, round(seconds / self.dt))
        for step in range(1, n + 1):
            s = float(minimum_jerk(step / n))
            pose = interpolator.at(s)
            pose[:3, 3] += bump * lift_bump(s) * UP
            hand.plan = pose
            hand.envelope = envelope_start + (envelope_end - envelope_start) * s
            yield

    def _reach_seconds(self, start: FloatArray, goal: FloatArray, speed: float) -> float:
        distance = float(np.linalg.norm(goal[:3, 3] - start[:3, 3]))
        angle = rotation_angle(start[:3, :3].T @ goal[:3, :3])
        return self._jittered(float(np.clip(distance / speed + 0.25 * angle, 0.6, 2.6)))

    def _grasp_in_part(
        self, hand: _Hand, part: str, along: float, target_root: FloatArray | None
    ) -> FloatArray:
        """Hand pose in the part frame for a pinch across the part's width.

        Of the two mirror-image pinches, take the one needing the least wrist rotation for
        the reach and the following transport.
        """
        base = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
        best, best_cost = np.eye(4), np.inf
        part_pose = self.part_pose(part)
        group = self.group_of[part]
        for flip in (0.0, np.pi):
            grasp = make_pose(base @ rotation_about_z(flip), np.array([along, 0.0, 0.0]))
            at_grasp = part_pose @ grasp
            cost = rotation_angle(hand.plan[:3, :3].T @ at_grasp[:3, :3])
            if target_root is not None:
                at_target = target_root @ group.members[part] @ grasp
                cost += rotation_angle(at_grasp[:3, :3].T @ at_target[:3, :3])
            if cost < best_cost:
                best, best_cost = grasp, cost
        return best

    def _close(self, hand: _Hand, part: str, grasp: FloatArray) -> Generator[None, None, None]:
        """Close the fingers on the part, one after the other (contact = rigid with it)."""
        width = PART_SIZES[part][1]
        contact_world = self.part_pose(part) @ grasp
        to_hand = invert_pose(hand.actual)
        stagger = 0.0
        for index, finger in enumerate(hand.fingers):
            side = -1.0 if index == 0 else 1.0
            offset_y = (0.0, 0.014, -0.014)[index]
            contact = make_pose(
                finger.contact_rotation,
                np.array([side * (width / 2 + 0.008), offset_y, -0.004 * index]),
            )
            seconds = self._uniform(self.style.finger_close_s) + stagger
            stagger += self._uniform(self.style.finger_stagger_s)
            self._start_finger_move(
                finger, to_hand @ finger.pose, to_hand @ contact_world @ contact
            )
            finger.mode = _Finger.CLOSING
            finger.part = part
            finger.last_frame = self.frame + max(1, round(seconds / self.dt))
        yield from self._wait_until(lambda: all(f.mode == _Finger.ATTACHED for f in hand.fingers))

    def _start_finger_move(self, finger: _Finger, start: FloatArray, end: FloatArray) -> None:
        finger.interpolator = PoseInterpolator(start, end)
        finger.first_frame = self.frame

    def _open(self, hand: _Hand) -> Generator[None, None, None]:
        """Release: the fingers leave the part one after the other and open."""
        stagger = 0.0
        for finger in hand.fingers:
            stagger += self._uniform(self.style.finger_stagger_s)
            finger.contact_frame = self.frame + round(stagger / self.dt)  # opening starts
        while any(f.mode != _Finger.FREE for f in hand.fingers):
            yield

    def _drive(self, hand: _Hand, part: str) -> Generator[None, None, None]:
        group = self.group_of[part]
        group.driver, group.driver_offset = hand, None
        yield  # the frame update captures the hand -> group offset

    def _carry(
        self, hand: _Hand, part: str, target_root: Callable[[], FloatArray]
    ) -> Generator[None, None, None]:
        """Transport the driven group so its root ends at `target_root()`: lift, carry
        (rotating on the way) to just above, then a careful descent."""
        group = self.group_of[part]
        assert group.driver_offset is not None
        place = target_root() @ invert_pose(group.driver_offset)
        above = place.copy()
        above[:3, 3] += 0.025 * UP
        yield from self._move(
            hand,
            above,
            self._reach_seconds(hand.plan, above, self.style.transport_speed_m_s),
            envelope_end=1.0,
            bump=self._uniform(self.style.lift_height_m),
        )
        yield from self._move(hand, place, self._uniform(self.style.descend_s), 0.0)

    def _retreat(self, hand: _Hand) -> Generator[None, None, None]:
        yield from self._move(
            hand,
            hand.rest_pose,
            self._reach_seconds(hand.plan, hand.rest_pose, self.style.reach_speed_m_s),
            envelope_end=1.0,
            bump=0.04,
        )

    def _reach(self, hand: _Hand, part: str, grasp: FloatArray) -> Generator[None, None, None]:
        goal = self.part_pose(part) @ grasp
        yield from self._move(
            hand,
            goal,
            self._reach_seconds(hand.plan, goal, self.style.reach_speed_m_s),
            envelope_end=0.0,
            bump=0.03,
        )

    def _pick(
        self, hand: _Hand, part: str, along: float, target_root: FloatArray | None
    ) -> Generator[None, None, None]:
        grasp = self._grasp_in_part(hand, part, along, target_root)
        yield from self._reach(hand, part, grasp)
        yield from self._close(hand, part, grasp)
        yield from self._idle(self._uniform(self.style.settle_s))
        yield from self._drive(hand, part)

    def _release_and_retreat(self, hand: _Hand, part: str) -> Generator[None, None, None]:
        yield from self._idle(self._uniform(self.style.hold_before_release_s))
        yield from self._open(hand)
        style = self.style
        # (No random draw unless the style rests: the other styles' demonstrations stay the
        # same per seed.)
        if style.rest_after_release_probability > 0.0 and (
            self.rng.random() < style.rest_after_release_probability
        ):
            yield from self._rest_next_to(hand, part)
            if self.rng.random() < style.regrasp_probability:
                start = self.time
                yield from self._push(hand.name, part)  # re-grasp, slide, release, retreat
                self.actions.append(SimulatedAction(hand.name, "regrasp", part, start, self.time))
                return
        yield from self._retreat(hand)

    def _rest_next_to(self, hand: _Hand, part: str) -> Generator[None, None, None]:
        """Stay beside (or on) the part just released, still: both bodies motionless (an
        action 'rest' records the still stretch)."""
        beside = hand.plan.copy()
        direction = np.append(self.rng.normal(0.0, 1.0, 2), 0.5)
        beside[:3, 3] += (
            direction / np.linalg.norm(direction) * self._uniform(self.style.rest_offset_m)
        )
        yield from self._move(hand, beside, self._jittered(0.8), envelope_end=0.0)
        start = self.time
        yield from self._idle(self._uniform(self.style.rest_after_release_s))
        self.actions.append(SimulatedAction(hand.name, "rest", part, start, self.time))

    def _along(self, part: str) -> float:
        return float(self.rng.uniform(-1.0, 1.0) * self.style.grasp_offset_m)

    def _root_target_for(self, part: str, parent: str, constraint: FloatArray) -> FloatArray:
        """Where the group root must be for `part` to sit at `constraint` on `parent`."""
        group = self.group_of[part]
        result: FloatArray = self.part_pose(parent) @ constraint @ invert_pose(group.members[part])
        return result

    def _pick_and_attach(
        self, hand_name: str, part: str, parent: str, constraint: FloatArray
    ) -> Generator[None, None, None]:
        hand = self.hands[hand_name]
        group = self.group_of[part]
        # Grasp a sub-assembly by its base, at the end away from what is mounted on it.
        along = -0.25 * PART_SIZES[part][0] if len(group.members) > 1 else self._along(part)
        yield from self._pick(hand, part, along, self._root_target_for(part, parent, constraint))
        yield from self._carry(hand, part, lambda: self._root_target_for(part, parent, constraint))
        self._attach(part, parent, constraint)
        yield from self._release_and_retreat(hand, part)

    def _relocate(self, hand_name: str, part: str) -> Generator[None, None, None]:
        hand = self.hands[hand_name]
        height = PART_SIZES[part][2]
        spot = np.array([self.rng.uniform(-0.03, 0.03), self.rng.uniform(-0.02, 0.03), height / 2])
        target = make_pose(rotation_about_z(self.rng.uniform(-0.25, 0.25)), spot)
        yield from self._pick(hand, part, self._along(part), target)
        yield from self._carry(hand, part, lambda: target)
        self._set_down(part)
        yield from self._release_and_retreat(hand, part)

    def _inspect(self, hand_name: str, part: str) -> Generator[None, None, None]:
        """Lift the whole assembly by its base, turn and tilt it to look at it, set it down
        again flat, a little moved."""
        hand = self.hands[hand_name]
        root = self.group_of[part].root
        yaw = float(self.rng.uniform(-0.4, 0.4))
        shift = np.append(self.rng.uniform(-0.04, 0.04, 2), 0.0)
        # Flat on the table again (the root part is the base, lying on the table).
        target = make_pose(rotation_about_z(yaw) @ root[:3, :3], root[:3, 3] + shift)
        yield from self._pick(hand, part, self._along(part), target)
        look = hand.plan.copy()
        look[:3, 3] += self._uniform(self.style.inspection_lift_m) * UP
        tilt = rotvec_matrix(
            np.append(self.rng.uniform(-0.35, 0.35, 2), self.rng.uniform(-0.6, 0.6))
        )
        look[:3, :3] = tilt @ look[:3, :3]
        yield from self._move(
            hand,
            look,
            self._reach_seconds(hand.plan, look, self.style.transport_speed_m_s),
            envelope_end=1.0,
        )
        yield from self._idle(self._uniform(self.style.inspection_hold_s))
        yield from self._carry(hand, part, lambda: target)
        self._set_down(part)
        yield from self._release_and_retreat(hand, part)

    def _push(self, hand_name: str, part: str) -> Generator[None, None, None]:
        """A brief displacement touch: pinch, slide the part (or assembly) a few cm, let go."""
        hand = self.hands[hand_name]
        grasp = self._grasp_in_part(hand, part, self._along(part), None)
        yield from self._reach(hand, part, grasp)
        yield from self._close(hand, part, grasp)
        yield from self._drive(hand, part)
        # The hand's phase (two of three fingers on the part) lasts touch_s: the slide
        # fills what closing did not use, minus the time until the second finger lets go.
        second_contact = sorted(f.first_frame for f in hand.fingers)[1]
        elapsed = (self.frame - second_contact) * self.dt
        slide_seconds = self._uniform(self.style.touch_s) - elapsed - 0.08
        direction = self.rng.normal(0.0, 1.0, 2)
        direction /= np.linalg.norm(direction)
        shift = np.append(direction * self._uniform(self.style.touch_distance_m), 0.0)
        # The part slides on the table: horizontal shift and a rotation about the vertical
        # through the part's centre, so it stays flat and at its height.
        yaw = rotation_about_z(float(self.rng.uniform(-0.2, 0.2)))
        centre = self.part_pose(part)[:3, 3]
        turn = make_pose(yaw, centre + shift - yaw @ centre)
        yield from self._move(hand, turn @ hand.plan, max(0.3, slide_seconds), envelope_end=0.0)
        self._set_down(part)
        yield from self._open(hand)
        yield from self._retreat(hand)

    def _give(self, hand_name: str, part: str, handover: _Handover) -> Generator[None, None, None]:
        hand = self.hands[hand_name]
        if handover.taker == "helper_hand" and self.style.rest_after_release_probability > 0:
            # The partner takes the part only when nobody works on the assembly (see _take);
            # with long rests that can take tens of seconds: wait with the part on the table
            # rather than in the air.
            yield from self._wait_until(lambda: "main" not in self.locked)
        yield from self._pick(hand, part, -0.28 * PART_SIZES[part][0], None)
        meeting = hand.plan.copy()
        if handover.taker == "helper_hand":  # across the table: meet half-way, higher up
            centre = (hand.rest_pose[:3, 3] + self.hands[handover.taker].rest_pose[:3, 3]) / 2
            centre[2] = 0.22
        else:  # between the demonstrator's own hands
            centre = np.array([0.0, -0.12, 0.20])
        meeting[:3, 3] = centre + self.rng.normal(0.0, 0.02, 3)
        meeting[:3, :3] = rotation_about_z(float(self.rng.uniform(-0.5, 0.5))) @ hand.plan[:3, :3]
        yield from self._move(
            hand,
            meeting,
            self._reach_seconds(hand.plan, meeting, self.style.transport_speed_m_s),
            envelope_end=1.0,
            bump=self._uniform(self.style.lift_height_m) / 2,
        )
        handover.ready = True
        yield from self._wait_until(lambda: handover.taken)
        yield from self._idle(self._uniform(self.style.hold_before_release_s))
        taker = self.hands[handover.taker]
        group = self.group_of[part]
        group.driver, group.driver_offset = taker, None
        yield from self._open(hand)
        handover.released = True
        yield from self._retreat(hand)

    def _take(
        self,
        hand_name: str,
        part: str,
        parent: str,
        constraint: FloatArray,
        handover: _Handover,
    ) -> Generator[None, None, None]:
        hand = self.hands[hand_name]
        yield from self._wait_until(lambda: handover.ready)
        # Take the part only when it can go onto the assembly: nobody else is working on it
        # (with two hands nobody else can be; a third hand may be).
        yield from self._wait_until(lambda: "main" not in self.locked)
        self.locked.add("main")
        grasp = self._grasp_in_part(
            hand, part, 0.28 * PART_SIZES[part][0], self._root_target_for(part, parent, constraint)
        )
        yield from self._reach(hand, part, grasp)
        yield from self._close(hand, part, grasp)
        handover.taken = True
        yield from self._wait_until(lambda: handover.released)
        yield from self._carry(hand, part, lambda: self._root_target_for(part, parent, constraint))
        self._attach(part, parent, constraint)
        yield from self._release_and_retreat(hand, part)
        self.locked.discard("main")

    # ---- world events

    def _set_down(self, part: str) -> None:
        group = self.group_of[part]
        group.driver, group.driver_offset = None, None

    def _attach(self, child: str, parent: str, constraint: FloatArray) -> None:
        """Merge the child's group into the parent's; the child snaps to the constraint
        (it is already there to float precision: the placement ends exactly on it)."""
        moved, target = self.group_of[child], self.group_of[parent]
        child_in_target = target.members[parent] @ constraint
        moved_to_target = child_in_target @ invert_pose(moved.members[child])
        before = tuple(target.members)
        for member, offset in moved.members.items():
            target.members[member] = moved_to_target @ offset
            self.group_of[member] = target
        self.groups.remove(moved)
        self.attachments.append((self.frame, parent, child, before, tuple(moved.members)))

    # ---- the frame loop

    def _may_start(self, task: _Task) -> bool:
        return task.after <= self.done and not (task.locks & self.locked)

    def _hand_behaviour(self, hand: _Hand, tasks: list[_Task]) -> Generator[None, None, None]:
        for task in tasks:
            yield from self._wait_until(partial(self._may_start, task))
            self.locked |= task.locks
            idle = self._uniform(self.style.idle_gap_s)
            if self.rng.random() < self.style.long_idle_probability:
                idle = self._uniform(self.style.long_idle_s)
            yield from self._idle(idle)
            start = self.time
            yield from task.run()
            self.locked -= task.locks
            self.done.add(task.name)
            self.actions.append(SimulatedAction(hand.name, task.kind, task.part, start, self.time))
        yield from self._idle(self._uniform(self.style.idle_gap_s))
        hand.finished = True
        while True:
            yield

    def run(self) -> None:
        for hand in self.hands.values():
            hand.behaviour = self._hand_behaviour(
                hand, [t for t in self.tasks if t.hand == hand.name]
            )
        while not all(h.finished for h in self.hands.values()):
            if self.frame >= self.max_frames:
                raise RuntimeError(
                    f"assembly simulation did not finish within {self.style.max_duration_s} s"
                )
            for hand in self.hands.values():
                assert hand.behaviour is not None
                next(hand.behaviour)
            self._update_world()
            self.frame += 1

    def _update_world(self) -> None:
        k = self.frame
        for hand in self.hands.values():
            e = hand.envelope
            hand.actual = make_pose(
                rotvec_matrix(e * hand.drift_rotation[k]) @ hand.plan[:3, :3],
                hand.plan[:3, 3] + e * hand.drift_position[k],
            )
        for group in self.groups:
            if group.driver is None:
                continue
            if group.driver_offset is None:
                group.driver_offset = invert_pose(group.driver.actual) @ group.root
            else:
                group.root = group.driver.actual @ group.driver_offset
        for hand in self.hands.values():
            for finger in hand.fingers:
                self._update_finger(hand, finger, k)
        self.finger_record.append(
            np.stack([f.pose for hand in self.hands.values() for f in hand.fingers])
        )
        self.part_record.append(np.stack([self.part_pose(p) for p in self.parts]))

    def _free_offset(self, finger: _Finger, k: int, weight: float) -> FloatArray:
        """The relaxed finger relative to the hand, moving a little on its own."""
        offset = finger.rest_offset.copy()
        offset[:3, :3] = offset[:3, :3] @ rotvec_matrix(
            weight * self.finger_free_rotation[finger.name][k]
        )
        offset[:3, 3] += weight * self.finger_free_position[finger.name][k]
        return offset

    def _update_finger(self, hand: _Hand, finger: _Finger, k: int) -> None:
        if finger.mode == _Finger.FREE:
            finger.pose = hand.actual @ self._free_offset(finger, k, 1.0)
        elif finger.mode == _Finger.CLOSING:
            assert finger.interpolator is not None
            span = max(1, finger.last_frame - finger.first_frame)
            s = float(minimum_jerk((k - finger.first_frame) / span))
            finger.pose = hand.actual @ finger.interpolator.at(s)
            if k >= finger.last_frame:
                group = self.group_of[finger.part]
                finger.mode = _Finger.ATTACHED
                finger.in_part = invert_pose(self.part_pose(finger.part)) @ finger.pose
                finger.contact_frame = self.max_frames  # no release scheduled yet
                finger.first_frame = k
                direction = self.rng.normal(0.0, 1.0, 3)
                finger.slip_direction = direction / np.linalg.norm(direction)
                episode = _Episode(finger.name, tuple(group.members), k)
                self.episodes.append(episode)
                self.open_episodes[finger.name] = episode
        elif finger.mode == _Finger.ATTACHED:
            if k >= finger.contact_frame:
                self.open_episodes.pop(finger.name).last_frame = k - 1
                finger.mode = _Finger.OPENING
                start = invert_pose(hand.actual) @ finger.pose
                self._start_finger_move(finger, start, finger.rest_offset)
                finger.last_frame = k + max(1, round(self._uniform((0.25, 0.4)) / self.dt))
                self._update_finger(hand, finger, k)
                return
            elapsed = (k - finger.first_frame) * self.dt
            style = self.style
            slip = style.slip_max_m * np.tanh(elapsed * style.slip_rate_m_s / style.slip_max_m)
            jitter = make_pose(
                rotvec_matrix(
                    self.finger_jitter_rotation[finger.name][k]
                    - self.finger_jitter_rotation[finger.name][finger.first_frame]
                ),
                self.finger_jitter_position[finger.name][k]
                - self.finger_jitter_position[finger.name][finger.first_frame]
                + slip * finger.slip_direction,
            )
            finger.pose = self.part_pose(finger.part) @ finger.in_part @ jitter
        else:  # OPENING: from the released pose back to the relaxed hand
            assert finger.interpolator is not None
            span = max(1, finger.last_frame - finger.first_frame)
            s = float(minimum_jerk((k - finger.first_frame + 1) / span))
            offset = finger.interpolator.at(s)
            offset[:3, :3] = offset[:3, :3] @ rotvec_matrix(
                s * self.finger_free_rotation[finger.name][k]
            )
            offset[:3, 3] += s * self.finger_free_position[finger.name][k]
            finger.pose = hand.actual @ offset
            if k - finger.first_frame + 1 >= span:
                finger.mode = _Finger.FREE

    # ---- results

    def result(self, seed: int) -> SimulatedAssembly:
        n_frames = self.frame
        times = np.arange(n_frames, dtype=np.float64) * self.dt
        finger_names = [f.name for hand in self.hands.values() for f in hand.fingers]
        hands = {hand.name: tuple(f.name for f in hand.fingers) for hand in self.hands.values()}
        scene = Scene(
            rate_hz=self.style.rate_hz,
            pose_topic=POSE_TOPIC,
            hands=hands,
            objects=tuple(self.parts),
        )
        poses = np.concatenate(
            [np.stack(self.finger_record, axis=1), np.stack(self.part_record, axis=1)], axis=0
        )
        positions, quaternions = matrices_to_arrays(poses)
        bodies = (*finger_names, *self.parts)
        truth = PoseTracks(
            bodies=bodies,
            times=times,
            positions=positions,
            quaternions=quaternions,
            valid=np.ones((len(bodies), n_frames), dtype=bool),
        )
        common = common_tracker_offset(self.rng, times, self.style.rate_hz, self.style.tracker)
        samples = {
            body: track_body(
                self.rng,
                times,
                positions[index],
                quaternions[index],
                self.style.rate_hz,
                self.style.tracker,
                common,
            )
            for index, body in enumerate(bodies)
        }
        labels = self._labels(scene, times)
        return SimulatedAssembly(seed, self.style, scene, truth, samples, labels, self.actions)

    def _labels(self, scene: Scene, times: FloatArray) -> Results:
        n_frames = len(times)
        contact: dict[tuple[str, str], np.ndarray] = {}
        for episode in self.episodes:
            last = episode.last_frame if episode.last_frame >= 0 else n_frames - 1
            for part in episode.parts:
                mask = contact.setdefault((episode.finger, part), np.zeros(n_frames, dtype=bool))
                mask[episode.first_frame : last + 1] = True
        phases: list[PairPhases] = []
        for hand, fingers in scene.hands.items():
            for part in self.parts:
                masks = [contact.get((f, part), np.zeros(n_frames, dtype=bool)) for f in fingers]
                vote = np.sum(masks, axis=0) >= 2
                if vote.any():
                    phases.append(PairPhases(hand, part, intervals_from_mask(times, vote)))
        for (finger, part), mask in sorted(contact.items()):
            phases.append(PairPhases(finger, part, intervals_from_mask(times, mask)))

        # Assembly order: first attachment time; at a tie the part attached to comes first.
        order: list[str] = []
        for _, parent, child, before, moved in self.attachments:
            for part in (parent, *before, child, *moved):
                if part not in order:
                    order.append(part)
        rank = {part: index for index, part in enumerate(order)}
        since: dict[tuple[str, str], int] = {}
        for frame, _, _, before, moved in self.attachments:
            for first in before:
                for second in moved:
                    a, b = sorted((first, second), key=rank.__getitem__)
                    since.setdefault((a, b), frame)
        constraints: list[ConstraintEstimate] = []
        for (a, b), frame in sorted(since.items(), key=lambda item: (item[1], item[0])):
            phases.append(PairPhases(a, b, [(float(times[frame]), float(times[-1]))]))
            group = self.group_of[a]
            relative = invert_pose(group.members[a]) @ group.members[b]
            _, quaternion = matrices_to_arrays(relative[None])
            constraints.append(
                ConstraintEstimate(
                    parent=a,
                    child=b,
                    translation=relative[:3, 3].copy(),
                    rotation=quaternion[0],
                    sample_count=n_frames - frame,
                    time_established=float(times[frame]),
                )
            )
        return Results(phases=phases, constraints=constraints, assembly_order=order)
