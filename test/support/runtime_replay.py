"""A held-out demonstration fed to a `ControllerRuntime` as the node feeds it (samples in stamp
order, an update after each fresh wrench, the stamps as the steady clock), with what the runtime
held at each update, for recomputing its outputs independently."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_segmenter.control.runtime import ControllerRuntime, RuntimeStatus
from support.kinesthetic_live import LearnedSetup
from support.kinesthetic_scoring import demo_input


@dataclass
class State:
    """What the runtime held at an update: its velocity and the frames' orientations."""

    velocity: np.ndarray
    ee: np.ndarray
    objects: dict[str, np.ndarray]
    position: np.ndarray  # of the end effector
    origins: dict[str, np.ndarray]


def replay(
    runtime: ControllerRuntime, setup: LearnedSetup
) -> list[tuple[float, RuntimeStatus, State]]:
    """The held-out demonstration's samples in stamp order, an update after each wrench (as the
    node does), the steady clock being the stamps."""
    demo = demo_input(setup.held_out)
    events = [(t, 0, i) for i, t in enumerate(demo.end_effector.stamps)]
    events += [(t, 1, i) for i, t in enumerate(demo.wrench.stamps)]
    names = sorted(demo.objects)
    for k, name in enumerate(names):
        events += [(t, 2 + k, i) for i, t in enumerate(demo.objects[name].stamps)]
    events.sort()
    out = []
    for t, kind, i in events:
        if kind == 0:
            s = demo.end_effector
            runtime.on_end_effector(t, s.positions[i], s.quaternions[i], t)
        elif kind == 1:
            if runtime.on_wrench(t, demo.wrench.values[i]):
                status = runtime.update(t)
                ee = runtime.ee[2].copy() if runtime.ee is not None else np.full(4, np.nan)
                objects = {k: v[2].copy() for k, v in runtime.object_poses.items()}
                origins = {k: v[1].copy() for k, v in runtime.object_poses.items()}
                position = runtime.ee[1].copy() if runtime.ee is not None else np.full(3, np.nan)
                state = State(runtime.velocity.copy(), ee, objects, position, origins)
                out.append((t, status, state))
        else:
            s = demo.objects[names[kind - 2]]
            runtime.on_object(names[kind - 2], t, s.positions[i], s.quaternions[i])
    return out
