"""Must-show 2: switching on an extension variable (torque, velocity, tactile) adds no
segmentation point on any simulator task (held-out seeds, not used for tuning): the same number
of boundaries as without it, none extra against the truth, still within 0.5 % of the duration,
per-axis variables still >= 97 % right."""

from __future__ import annotations

import pytest
from support.kinesthetic_scoring import demo_input, score_task

from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.settings import EXTENSIONS, ControlSettings
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic
from interaction_segmenter.sim.kinesthetic_hard import HARD_TASKS, hard_style

TASKS = [("grating", 9201), ("stations", 9202), ("wiping", 9203)] + [
    (task, 9204 + i) for i, task in enumerate(HARD_TASKS)
]


@pytest.mark.parametrize(("task", "seed"), TASKS)
def test_no_extension_adds_a_boundary(task: str, seed: int) -> None:
    style = hard_style(task) if task in HARD_TASKS else kinesthetic_style(task)
    sim = simulate_kinesthetic(seed, style)
    demos = [demo_input(d) for d in sim.demonstrations]
    plain = learn(demos).segmentation.boundaries
    for extension in EXTENSIONS:
        learned = learn(demos, ControlSettings(extensions=(extension,)))
        score = score_task(learned, sim)
        assert len(learned.segmentation.boundaries) == len(plain), extension
        assert score.extra_boundaries == 0 and score.method_error <= 0.5, extension
        assert score.modes_correct >= 0.97, extension
