"""The planner: who does what (sub-assembly, hand-over, touches, inspection), where the parts
lie, the constraints of each attachment, and the task queues with their order and locks."""

from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np

from interaction_segmenter.sim.assembly.behaviours import AssemblyBehaviours
from interaction_segmenter.sim.assembly.style import (
    BASE_PART,
    PART_SIZES,
    SLOTS_ON_BASE,
    AssemblyStyle,
    SimulatedAssembly,
)
from interaction_segmenter.sim.assembly.truth import simulated_assembly
from interaction_segmenter.sim.assembly.world import Group, Handover, Task
from interaction_segmenter.sim.motion import (
    FloatArray,
    make_pose,
    rotation_about_z,
)


class AssemblySimulation(AssemblyBehaviours):
    """One demonstration: planned at construction, simulated by `run`, read by `result`."""

    def __init__(self, rng: np.random.Generator, style: AssemblyStyle, n_parts: int) -> None:
        super().__init__(rng, style, n_parts)
        self.tasks = self._plan(n_parts)

    def result(self, seed: int) -> SimulatedAssembly:
        return simulated_assembly(self, seed)

    def _plan(self, n_parts: int) -> list[Task]:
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
        queues: dict[str, list[Task]] = {hand: [] for hand in self.hands}
        relocate = Task(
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
                Task(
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
                Task(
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
            handover = Handover(other, taker)
            parent, constraint = constraint_of[handed_over]
            # The giver starts once the taker is nearly free (its last task before taking).
            taker_busy = frozenset({queues[taker][-1].name}) if queues[taker] else frozenset()
            taker_busy |= {"relocate"}
            queues[other].append(
                Task(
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
                Task(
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
                Task(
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
                Task(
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

    def _push_task(self, name: str, hand: str, part: str, after: frozenset[str]) -> Task:
        return Task(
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
            group = Group(part, pose)
            self.groups.append(group)
            self.group_of[part] = group
