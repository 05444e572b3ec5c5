"""What the hands do: the tasks (relocate, attach, push, give, take, inspect) as generators
over the world's primitives, and the frame loop that runs every hand's task queue."""

from __future__ import annotations

from collections.abc import Generator
from functools import partial

import numpy as np

from interaction_segmenter.sim.assembly.style import PART_SIZES, SimulatedAction
from interaction_segmenter.sim.assembly.world import AssemblyWorld, Hand, Handover, Task
from interaction_segmenter.sim.motion import (
    UP,
    FloatArray,
    invert_pose,
    make_pose,
    rotation_about_z,
    rotvec_matrix,
)


class AssemblyBehaviours(AssemblyWorld):
    """The tasks a hand performs, and `run`: every hand's queue, frame by frame."""

    def _release_and_retreat(self, hand: Hand, part: str) -> Generator[None, None, None]:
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

    def _rest_next_to(self, hand: Hand, part: str) -> Generator[None, None, None]:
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

    def _give(self, hand_name: str, part: str, handover: Handover) -> Generator[None, None, None]:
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
        handover: Handover,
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

    def _may_start(self, task: Task) -> bool:
        return task.after <= self.done and not (task.locks & self.locked)

    def _hand_behaviour(self, hand: Hand, tasks: list[Task]) -> Generator[None, None, None]:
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
