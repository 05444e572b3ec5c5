"""The simulated world: hands, fingers and rigid groups of parts, the motion primitives a
behaviour is built from (generators, one `yield` per frame), and the per-frame update that
keeps contacts rigid (see the package docstring for the physics kept by construction)."""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass

import numpy as np

from interaction_segmenter.sim.assembly.style import PART_SIZES, AssemblyStyle, SimulatedAction
from interaction_segmenter.sim.motion import (
    UP,
    FloatArray,
    PoseInterpolator,
    invert_pose,
    lift_bump,
    make_pose,
    minimum_jerk,
    rotation_about_z,
    rotation_angle,
    rotvec_matrix,
    smooth_noise,
)


class Finger:
    FREE, CLOSING, ATTACHED, OPENING = range(4)

    def __init__(self, name: str, rest_offset: FloatArray, contact_rotation: FloatArray) -> None:
        self.name = name
        self.rest_offset = rest_offset  # pose relative to the hand when open
        self.contact_rotation = contact_rotation  # orientation relative to the hand in contact
        self.mode = Finger.FREE
        self.pose = np.eye(4)
        self.interpolator: PoseInterpolator | None = None
        self.first_frame = 0
        self.last_frame = 0
        self.part = ""
        self.in_part = np.eye(4)  # pose in the part frame while attached
        self.slip_direction = np.zeros(3)
        self.contact_frame = 0


class Hand:
    def __init__(self, name: str, fingers: list[Finger], rest_pose: FloatArray) -> None:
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


class Group:
    """Rigidly connected parts: pose of the root part plus each member's pose in it."""

    def __init__(self, root_part: str, pose: FloatArray) -> None:
        self.root = pose.copy()
        self.members: dict[str, FloatArray] = {root_part: np.eye(4)}
        self.driver: Hand | None = None
        self.driver_offset: FloatArray | None = None  # root in the driving hand's frame


@dataclass
class Task:
    name: str
    hand: str
    kind: str
    part: str
    run: Callable[[], Generator[None, None, None]]
    locks: frozenset[str]
    after: frozenset[str] = frozenset()


@dataclass
class Handover:
    giver: str
    taker: str
    ready: bool = False  # the giver holds the part at the hand-over pose
    taken: bool = False  # all of the taker's fingers are on it
    released: bool = False  # the giver's fingers are off


@dataclass
class Episode:
    finger: str
    parts: tuple[str, ...]
    first_frame: int
    last_frame: int = -1


class AssemblyWorld:
    """The world state and its primitives; `AssemblyBehaviours` builds the tasks on them."""

    def __init__(self, rng: np.random.Generator, style: AssemblyStyle, n_parts: int) -> None:
        self.rng = rng
        self.style = style
        self.dt = 1.0 / style.rate_hz
        self.max_frames = int(style.max_duration_s * style.rate_hz)
        self.frame = 0
        self.hands: dict[str, Hand] = {}
        self.groups: list[Group] = []
        self.group_of: dict[str, Group] = {}
        self.parts: list[str] = []
        self.episodes: list[Episode] = []
        self.open_episodes: dict[str, Episode] = {}
        self.attachments: list[tuple[int, str, str, tuple[str, ...], tuple[str, ...]]] = []
        self.actions: list[SimulatedAction] = []
        self.done: set[str] = set()
        self.locked: set[str] = set()
        self.finger_record: list[FloatArray] = []
        self.part_record: list[FloatArray] = []
        self.tasks: list[Task] = []  # set by the planner (AssemblySimulation)
        self._make_hands()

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
                fingers.append(Finger(f"{side}_{finger}", rest_offset, contact_rotation))
            hand = Hand(f"{side}_hand", fingers, rest)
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

    def _constraint_on(self, parent: str, child: str, slot: float) -> FloatArray:
        """Pose of `child` in `parent`'s frame: lying on its top face at `slot` along x, turned
        by a multiple of 90 degrees (parts stay flat: the pinch grasp keeps the fingers level,
        a roll in the hand would put a finger under the part)."""
        yaw = float(self.rng.choice([0.0, np.pi / 2, np.pi, -np.pi / 2]))
        rotation = rotation_about_z(yaw)
        lateral = float(self.rng.uniform(-0.005, 0.005))
        z = PART_SIZES[parent][2] / 2 + PART_SIZES[child][2] / 2
        return make_pose(rotation, np.array([slot, lateral, z]))

    def part_pose(self, part: str) -> FloatArray:
        group = self.group_of[part]
        return group.root @ group.members[part]

    @property
    def time(self) -> float:
        return self.frame * self.dt

    def _idle(self, seconds: float) -> Generator[None, None, None]:
        """Hold still (the hands keep their plan; drift and tremor go on)."""
        for _ in range(max(0, round(seconds / self.dt))):
            yield

    def _wait_until(self, condition: Callable[[], bool]) -> Generator[None, None, None]:
        while not condition():
            yield

    def _move(
        self,
        hand: Hand,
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
        self, hand: Hand, part: str, along: float, target_root: FloatArray | None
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

    def _close(self, hand: Hand, part: str, grasp: FloatArray) -> Generator[None, None, None]:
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
            finger.mode = Finger.CLOSING
            finger.part = part
            finger.last_frame = self.frame + max(1, round(seconds / self.dt))
        yield from self._wait_until(lambda: all(f.mode == Finger.ATTACHED for f in hand.fingers))

    def _start_finger_move(self, finger: Finger, start: FloatArray, end: FloatArray) -> None:
        finger.interpolator = PoseInterpolator(start, end)
        finger.first_frame = self.frame

    def _open(self, hand: Hand) -> Generator[None, None, None]:
        """Release: the fingers leave the part one after the other and open."""
        stagger = 0.0
        for finger in hand.fingers:
            stagger += self._uniform(self.style.finger_stagger_s)
            finger.contact_frame = self.frame + round(stagger / self.dt)  # opening starts
        while any(f.mode != Finger.FREE for f in hand.fingers):
            yield

    def _drive(self, hand: Hand, part: str) -> Generator[None, None, None]:
        group = self.group_of[part]
        group.driver, group.driver_offset = hand, None
        yield  # the frame update captures the hand -> group offset

    def _carry(
        self, hand: Hand, part: str, target_root: Callable[[], FloatArray]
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

    def _retreat(self, hand: Hand) -> Generator[None, None, None]:
        yield from self._move(
            hand,
            hand.rest_pose,
            self._reach_seconds(hand.plan, hand.rest_pose, self.style.reach_speed_m_s),
            envelope_end=1.0,
            bump=0.04,
        )

    def _reach(self, hand: Hand, part: str, grasp: FloatArray) -> Generator[None, None, None]:
        goal = self.part_pose(part) @ grasp
        yield from self._move(
            hand,
            goal,
            self._reach_seconds(hand.plan, goal, self.style.reach_speed_m_s),
            envelope_end=0.0,
            bump=0.03,
        )

    def _pick(
        self, hand: Hand, part: str, along: float, target_root: FloatArray | None
    ) -> Generator[None, None, None]:
        grasp = self._grasp_in_part(hand, part, along, target_root)
        yield from self._reach(hand, part, grasp)
        yield from self._close(hand, part, grasp)
        yield from self._idle(self._uniform(self.style.settle_s))
        yield from self._drive(hand, part)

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

    def _free_offset(self, finger: Finger, k: int, weight: float) -> FloatArray:
        """The relaxed finger relative to the hand, moving a little on its own."""
        offset = finger.rest_offset.copy()
        offset[:3, :3] = offset[:3, :3] @ rotvec_matrix(
            weight * self.finger_free_rotation[finger.name][k]
        )
        offset[:3, 3] += weight * self.finger_free_position[finger.name][k]
        return offset

    def _update_finger(self, hand: Hand, finger: Finger, k: int) -> None:
        if finger.mode == Finger.FREE:
            finger.pose = hand.actual @ self._free_offset(finger, k, 1.0)
        elif finger.mode == Finger.CLOSING:
            assert finger.interpolator is not None
            span = max(1, finger.last_frame - finger.first_frame)
            s = float(minimum_jerk((k - finger.first_frame) / span))
            finger.pose = hand.actual @ finger.interpolator.at(s)
            if k >= finger.last_frame:
                group = self.group_of[finger.part]
                finger.mode = Finger.ATTACHED
                finger.in_part = invert_pose(self.part_pose(finger.part)) @ finger.pose
                finger.contact_frame = self.max_frames  # no release scheduled yet
                finger.first_frame = k
                direction = self.rng.normal(0.0, 1.0, 3)
                finger.slip_direction = direction / np.linalg.norm(direction)
                episode = Episode(finger.name, tuple(group.members), k)
                self.episodes.append(episode)
                self.open_episodes[finger.name] = episode
        elif finger.mode == Finger.ATTACHED:
            if k >= finger.contact_frame:
                self.open_episodes.pop(finger.name).last_frame = k - 1
                finger.mode = Finger.OPENING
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
                finger.mode = Finger.FREE
