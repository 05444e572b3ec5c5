"""A stalled F/T stream (its held values dropped, a gap of many sample periods) is no reading:
the frames inside the gap are unknown (closed form), and a press that one demonstration's
sensor missed is found from the others instead of being read as the interpolated rest force."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from support.pressing import pressing_demo

from interaction_segmenter.control.demo import STALE_PERIODS, VectorStream, stale_mask
from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.settings import ControlSettings


def test_frames_inside_a_long_gap_are_unknown() -> None:
    period = 0.01
    stamps = np.concatenate([np.arange(0.0, 1.0, period), np.arange(2.0, 3.0, period)])
    times = np.arange(0.005, 3.0, 0.02)  # off the stamps: no ties at the edges
    known = stale_mask(stamps, times)
    gap_start, gap_end = stamps[99], stamps[100]
    expected = ~((times > gap_start + period) & (times < gap_end - period))
    assert known.tolist() == expected.tolist()
    assert stale_mask(stamps, times, longest_s=1.5).all()  # the gap (1.01 s) is not longer
    short = np.concatenate(
        [
            np.arange(0.0, 1.0, period),
            1.0 + (STALE_PERIODS - 1) * period + np.arange(0.0, 1.0, period),
        ]
    )
    assert stale_mask(short, times).all()  # a gap shorter than STALE_PERIODS: interpolated


def test_a_press_missed_by_one_stalled_sensor_is_found_from_the_others() -> None:
    rng = np.random.default_rng(31)
    made = [pressing_demo(rng, 1) for _ in range(4)]
    demos, edges = [m[0] for m in made], [m[1] for m in made]
    # demo 0's sensor stalls from before its press to after it: its held values were dropped
    wrench = demos[0].wrench
    assert wrench is not None
    start, end = edges[0][0] - 0.5, edges[0][1] + 0.5
    keep = (wrench.stamps < start) | (wrench.stamps > end)
    demos[0] = replace(demos[0], wrench=VectorStream(wrench.stamps[keep], wrench.values[keep]))
    learned = learn(demos, ControlSettings())
    for i, demo_edges in enumerate(edges):
        segments = learned.demo_segments(i)
        assert [s.modes["z"] for s in segments] == ["position", "force", "position"]
        if i:  # demo 0's own clock is mapped through its alignment: its press is unseen
            found = [s.t_end for s in segments[:-1]]
            assert np.abs(np.array(found) - np.array(demo_edges)).max() <= 0.1
