"""Must-show 1: accuracy on held-out simulated demonstrations, with the change-point peer.

Held out: these seeds were not used while the method and its defaults were developed (seeds
1-8 and 101, 202 were). Targets (issue 10): interior boundaries within 0.8 % of the duration on
average, reference frame and per-axis variable correct >= 95 % of the time, force axes softer
than position axes in every force segment; on the wiping task like the real recordings
(3 demonstrations, no objects, F/T at 80-100 Hz with stale stretches): boundaries within 4 %.
The peer (ruptures Binseg, RBF cost, on speed and |force|) runs on the same demonstrations;
the table is printed (pytest -s) and in docs/control.md.
"""

from __future__ import annotations

import pytest
from support.kinesthetic_scoring import TaskScore, demo_input, score_task

from interaction_segmenter.control.learn import learn
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic

HELD_OUT = [
    ("grating", 9001),
    ("stations", 9003),
    ("wiping", 9004),
    ("wiping", 9005),
]


@pytest.fixture(scope="module")
def scores() -> dict[tuple[str, int], TaskScore]:
    out, counts = {}, {}
    for task, seed in HELD_OUT:
        sim = simulate_kinesthetic(seed, kinesthetic_style(task))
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


@pytest.mark.parametrize(("task", "seed"), [k for k in HELD_OUT if k[0] != "wiping"])
def test_twelve_demo_tasks_meet_the_targets(
    scores: dict[tuple[str, int], TaskScore], task: str, seed: int
) -> None:
    s = scores[(task, seed)]
    assert s.method_error <= 0.8
    assert s.extra_boundaries == 0
    assert s.reference_correct >= 0.95 and s.modes_correct >= 0.95
    assert s.force_axes_softer


@pytest.mark.parametrize(("task", "seed"), [k for k in HELD_OUT if k[0] == "wiping"])
def test_wiping_like_the_real_recordings(
    scores: dict[tuple[str, int], TaskScore], task: str, seed: int
) -> None:
    s = scores[(task, seed)]
    assert s.method_error <= 4.0
    assert s.reference_correct >= 0.95 and s.modes_correct >= 0.95
    assert s.force_axes_softer
