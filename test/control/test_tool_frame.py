"""The held tool's own frame as a frame for force: a force along the tool that points another
way in the world in every other demonstration (the tool held the other way round) is found in
the tool frame, at the truth's press edges; where a reference frame has a force that repeats,
it keeps the contact. Light presses among firm ones are contacts; a repetition's force segment
takes its own contact's edges."""

from __future__ import annotations

import numpy as np
from support.pressing import pressing_demo

from interaction_segmenter.control.demo import resample_demo
from interaction_segmenter.control.learn import learn, rest_noise, snap_force_edges
from interaction_segmenter.control.repetition import contacts
from interaction_segmenter.control.segmentation import Segment
from interaction_segmenter.control.settings import ControlSettings


def edge_errors(learned, edges: list[list[float]]) -> list[float]:  # type: ignore[no-untyped-def]
    errors = []
    for i, demo_edges in enumerate(edges):
        estimated = np.array([s.t_end for s in learned.demo_segments(i)[:-1]])
        errors += [
            float(np.abs(estimated - e).min()) if len(estimated) else 99.0 for e in demo_edges
        ]
    return errors


def turned_demos(counts: tuple[int, ...], seed: int):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    made = [pressing_demo(rng, n, turned=bool(k % 2), along=0) for k, n in enumerate(counts)]
    return [m[0] for m in made], [m[1] for m in made]


def assert_presses_in_the_tool_frame(learned, edges: list[list[float]], tolerance: float) -> None:  # type: ignore[no-untyped-def]
    assert max(edge_errors(learned, edges)) <= tolerance
    for i, demo_edges in enumerate(edges):
        segments = learned.demo_segments(i)
        assert len(segments) == len(demo_edges) + 1
        forced = [s for s in segments if "force" in s.modes.values()]
        assert len(forced) == len(demo_edges) // 2
        for s in forced:
            assert s.reference == "end_effector"
            assert [a for a in ("x", "y", "z") if s.modes[a] == "force"] == ["x"]
            # softer along the force than along y (held still) and than x in free motion (z
            # is soft too: the press height differs between presses, by construction)
            assert s.stiffness["x"] < s.stiffness["y"]
            free = [f.stiffness["x"] for f in segments if f not in forced]
            assert s.stiffness["x"] < min(free)


def test_a_force_along_the_turned_tool_is_found_in_the_tool_frame() -> None:
    demos, edges = turned_demos((2, 2, 2, 2), seed=21)
    learned = learn(demos, ControlSettings())
    assert learned.units is None  # equal counts: aligned whole
    # aligned whole, the mirrored world positions in the alignment features cost some precision
    # (measured 0.12 s at worst, 0.05 s for the same presses untouched)
    assert_presses_in_the_tool_frame(learned, edges, tolerance=0.15)
    without = learn(demos, ControlSettings(tool_frame=False))
    assert all("force" not in s.modes.values() for s in without.segmentation.segments)


def test_repetitions_of_a_turned_tool_are_found_in_the_tool_frame() -> None:
    demos, edges = turned_demos((3, 5, 4), seed=22)
    learned = learn(demos, ControlSettings())
    assert learned.units is not None
    assert_presses_in_the_tool_frame(learned, edges, tolerance=0.1)


def test_a_force_that_repeats_in_the_world_keeps_the_world() -> None:
    """Pressing down with the tool turned in every other demonstration: the force repeats in
    the world (and in the tool frame): the world frame keeps the contacts, and the segments are
    those learned without the tool frame."""
    rng = np.random.default_rng(23)
    demos = [pressing_demo(rng, 2, turned=bool(k % 2), along=2)[0] for k in range(4)]
    learned = learn(demos, ControlSettings())
    forced = [s for s in learned.segmentation.segments if "force" in s.modes.values()]
    assert len(forced) == 2
    assert all(s.reference == "world" and s.modes["z"] == "force" for s in forced)
    without = learn(demos, ControlSettings(tool_frame=False))
    assert learned.segmentation.boundaries == without.segmentation.boundaries
    assert [s.modes for s in learned.segmentation.segments] == [
        s.modes for s in without.segmentation.segments
    ]


def test_a_light_press_among_firm_ones_is_a_contact() -> None:
    rng = np.random.default_rng(24)
    levels = [12.0, 4.0, 11.0, 4.5, 12.0]
    demo, edges = pressing_demo(rng, len(levels), levels=levels)
    frames = resample_demo(demo, 50.0)
    noise, _ = rest_noise([frames], 0.3)
    found = contacts(frames, noise, 51)
    assert len(found) == len(levels)
    starts = np.array([frames.times[a] for a, _ in found])
    assert np.abs(starts - np.array(edges[0::2])).max() <= 0.1


def segments_at(edges: list[float], forced: int) -> list[Segment]:
    out = []
    for k in range(len(edges) - 1):
        mode = "force" if k == forced else "position"
        out.append(Segment(edges[k], edges[k + 1], "world", {"x": mode, "y": "position"}))
    return out


def test_snap_moves_the_force_segment_onto_its_contact() -> None:
    segments = segments_at([0.0, 1.0, 2.0, 3.0], forced=1)
    snap_force_edges(segments, 1.2, 1.9)
    assert [(s.t_start, s.t_end) for s in segments] == [(0.0, 1.2), (1.2, 1.9), (1.9, 3.0)]
    apart = segments_at([0.0, 1.0, 2.0, 3.0], forced=1)
    snap_force_edges(apart, 2.5, 2.8)  # no overlap with the force segment: unchanged
    assert [s.t_end for s in apart] == [1.0, 2.0, 3.0]
    order = segments_at([0.0, 1.0, 2.0, 3.0], forced=1)
    snap_force_edges(order, -0.5, 3.5)  # beyond the neighbours: unchanged
    assert [s.t_end for s in order] == [1.0, 2.0, 3.0]
    none = segments_at([0.0, 1.0, 2.0], forced=-1)
    snap_force_edges(none, 0.2, 0.8)
    assert [s.t_end for s in none] == [1.0, 2.0]
