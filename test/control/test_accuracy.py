"""Must-show 1: accuracy on held-out simulated demonstrations, with the change-point peer.

Held out: these seeds were not used while the method and its defaults were developed (seeds
1-8 and 101, 202 were; for the hard tasks of `sim.kinesthetic_hard` and the prior-free criterion,
seeds 1-3). Targets (issue 21): interior boundaries within 0.5 % of the duration on average and
below the peer's, no extra boundary, reference frame and per-axis variable correct >= 97 % of
the time, force axes softer than position axes in every force segment.
The peer (ruptures Binseg, RBF cost, on speed and |force|) runs on the same demonstrations;
the table is printed (pytest -s) and in docs/control.md.
"""

from __future__ import annotations

import pytest
from support.kinesthetic_scoring import TaskScore, demo_input, score_task

from interaction_segmenter.control.learn import learn
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic
from interaction_segmenter.sim.kinesthetic_hard import HARD_TASKS, hard_style

HELD_OUT = [
    ("grating", 9001),
    ("stations", 9003),
    ("wiping", 9004),
    ("wiping", 9005),
    ("grating_hard", 9101),
    ("stations_hard", 9102),
    ("wiping_hard", 9103),
    ("wiping_hard", 9104),
    ("wiping_hard", 9105),
    ("wiping_hard", 9106),
]


@pytest.fixture(scope="module")
def scores() -> dict[tuple[str, int], TaskScore]:
    out, counts = {}, {}
    for task, seed in HELD_OUT:
        style = hard_style(task) if task in HARD_TASKS else kinesthetic_style(task)
        sim = simulate_kinesthetic(seed, style)
        learned = learn([demo_input(d) for d in sim.demonstrations])
        out[(task, seed)] = score_task(learned, sim)
        counts[(task, seed)] = len(sim.demonstrations)
    print("\ntask      seed demos  boundary error (% of duration)  reference  modes  force softer")
    print("                      method   Binseg peer")
    for (task, seed), s in out.items():
        n = counts[(task, seed)]
        print(
            f"{task:9} {seed:5} {n:5}   {s.method_error:6.2f}   {s.peer_error:6.2f}"
            f"            {s.reference_correct:7.3f}  {s.modes_correct:6.3f}  {s.force_axes_softer}"
        )
    return out


@pytest.mark.parametrize(("task", "seed"), HELD_OUT)
def test_every_task_meets_the_targets(
    scores: dict[tuple[str, int], TaskScore], task: str, seed: int
) -> None:
    s = scores[(task, seed)]
    assert s.method_error <= 0.5 and s.method_error < s.peer_error
    assert s.extra_boundaries == 0
    assert s.reference_correct >= 0.97 and s.modes_correct >= 0.97
    assert s.force_axes_softer
