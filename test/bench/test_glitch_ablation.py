"""Issue 25 row 2 offline, and the ablation of the two layers against it: an end-effector pose
glitch of 30 ms in the force segment, at 8 times, 5 and 10 cm, along x (sliding) and z
(pressing), through `ControllerRuntime` on a held-out demonstration of a seed not used while
the layers were written (57). Hijacked: the segment switches differ from the clean run's by
more than 0.3 s (or there are not as many).

Layers: the pose gate (`pose_gate`, on by default) and the tracker's truncated cost
(`tracker_cost_cap`, 4 per feature, on by default). Both include the bounded progress step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.kinesthetic_live import LearnedSetup, learned_setup
from support.kinesthetic_scoring import demo_input

from interaction_segmenter.control.guard import Limits
from interaction_segmenter.control.runtime import (
    ControllerRuntime,
    RuntimeOptions,
    segment_new_demo,
)

pytestmark = pytest.mark.slow

LIMITS = Limits((50.0, 5.0), (1500.0, 60.0), (2000.0, 100.0), (300.0, 20.0))
CAP = 4.0


def switches(setup: LearnedSetup, glitch: tuple[float, np.ndarray] | None, **options) -> np.ndarray:
    demo = demo_input(setup.held_out)
    runtime = ControllerRuntime(setup.model, LIMITS, options=RuntimeOptions(**options))
    events = [(t, 0, i) for i, t in enumerate(demo.end_effector.stamps)]
    events += [(t, 1, i) for i, t in enumerate(demo.wrench.stamps)]
    for name, stream in demo.objects.items():
        events += [(t, 2, (name, i)) for i, t in enumerate(stream.stamps)]
    events.sort(key=lambda e: e[0])
    times, segments = [], []
    for t, kind, i in events:
        if kind == 0:
            p = demo.end_effector.positions[i]
            if glitch is not None and glitch[0] <= t < glitch[0] + 0.03:
                p = p + glitch[1]
            runtime.on_end_effector(t, p, demo.end_effector.quaternions[i], t)
        elif kind == 2:
            name, j = i
            stream = demo.objects[name]
            runtime.on_object(name, t, stream.positions[j], stream.quaternions[j])
        elif runtime.on_wrench(t, demo.wrench.values[i]):
            times.append(t)
            segments.append(runtime.update(t).setpoint.segment_index)
    steps = np.diff(np.asarray(segments))
    return np.asarray(times)[1:][steps != 0]


def test_pose_glitches_hijack_progress_only_without_the_layers(tmp_path: Path) -> None:
    setup = learned_setup(tmp_path, seed=57)
    offline = [s.t_end for s in segment_new_demo(setup.model, demo_input(setup.held_out))]
    starts = np.linspace(offline[0] + 0.3, offline[1] - 0.5, 8)
    layers = {
        "neither": {"pose_gate": False, "cost_cap": None},
        "gate": {"pose_gate": True, "cost_cap": None},
        "cost cap": {"pose_gate": False, "cost_cap": CAP},
        "both (default)": {"pose_gate": True, "cost_cap": CAP},
    }
    clean = {name: switches(setup, None, **o) for name, o in layers.items()}
    # The cost cap does not move the clean switches noticeably.
    assert np.abs(clean["cost cap"] - clean["neither"]).max() <= 0.1
    table: dict[tuple[str, float], int] = {}
    for name, options in layers.items():
        for size in (0.05, 0.10):
            hijacked = 0
            for start in starts:
                for axis in (0, 2):
                    offset = np.zeros(3)
                    offset[axis] = size
                    got = switches(setup, (start, offset), **options)
                    ok = len(got) == len(clean[name]) and np.abs(got - clean[name]).max() <= 0.3
                    hijacked += not ok
            table[name, size] = hijacked
    print("\nhijacked of 16 (8 times x 2 axes):")
    for name in layers:
        print(f"  {name:15s} 5 cm {table[name, 0.05]:2d}   10 cm {table[name, 0.10]:2d}")
    assert table["neither", 0.10] >= 8  # the failure is real without the layers
    for name in ("gate", "cost cap", "both (default)"):
        assert table[name, 0.05] == 0 and table[name, 0.10] == 0
