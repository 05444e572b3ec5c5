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

Modules: `style` (parts, presets, the result types), `world` (state, primitives, the frame
update), `behaviours` (the tasks and the frame loop), `planner` (who does what, the task
queues), `truth` (ideal poses, tracker samples, labels).
"""

from __future__ import annotations

import numpy as np

from interaction_segmenter.sim.assembly.planner import AssemblySimulation
from interaction_segmenter.sim.assembly.style import (
    BASE_PART,
    PART_SIZES,
    POSE_TOPIC,
    SLOTS_ON_BASE,
    STYLES,
    AssemblyStyle,
    SimulatedAction,
    SimulatedAssembly,
)

__all__ = [
    "BASE_PART",
    "PART_SIZES",
    "POSE_TOPIC",
    "SLOTS_ON_BASE",
    "STYLES",
    "AssemblyStyle",
    "SimulatedAction",
    "SimulatedAssembly",
    "simulate_assembly",
]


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
    simulation = AssemblySimulation(rng, style, n_parts)
    simulation.run()
    return simulation.result(seed)
