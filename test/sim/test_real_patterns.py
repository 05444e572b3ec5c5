"""The real-recording patterns style against the simulator's own ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_segmenter.sim.assembly import SimulatedAssembly, simulate_assembly
from interaction_segmenter.sim.real_patterns import (
    BRUSH_DISTANCE_M,
    BRUSH_WOBBLE_M,
    REAL_PATTERNS,
    simulate_real_patterns,
)

SEED = 91  # a demonstration with a brush (held out of every choice of the decision table)


@pytest.fixture(scope="module")
def demo() -> SimulatedAssembly:
    return simulate_real_patterns(SEED)


def test_the_assembly_and_its_labels_are_the_style_s_without_brushes(
    demo: SimulatedAssembly,
) -> None:
    plain = simulate_assembly(SEED, REAL_PATTERNS)
    assert demo.labels.phases == plain.labels.phases
    assert demo.labels.assembly_order == plain.labels.assembly_order
    for ours, theirs in zip(demo.labels.constraints, plain.labels.constraints, strict=True):
        assert (ours.parent, ours.child) == (theirs.parent, theirs.child)
        np.testing.assert_array_equal(ours.translation, theirs.translation)
    by_start = sorted(plain.actions, key=lambda action: action.start)
    assert [a for a in demo.actions if a.kind != "brush"] == by_start
    np.testing.assert_array_equal(demo.truth.quaternions, plain.truth.quaternions)
    parts = [demo.truth.bodies.index(o) for o in demo.scene.objects]
    np.testing.assert_array_equal(demo.truth.positions[parts], plain.truth.positions[parts])


def test_a_brush_brings_a_free_hand_close_to_a_moving_part_without_a_phase(
    demo: SimulatedAssembly,
) -> None:
    brushes = [a for a in demo.actions if a.kind == "brush"]
    assert brushes
    times = demo.truth.times
    for brush in brushes:
        during = (times >= brush.start) & (times <= brush.end)
        part = demo.truth.positions[demo.truth.bodies.index(brush.part)]
        speed = np.linalg.norm(np.diff(part, axis=0), axis=1) * demo.scene.rate_hz
        assert speed[during[1:]].min() > 0.05  # the part is carried meanwhile
        for finger in demo.scene.hands[brush.hand]:
            finger_pos = demo.truth.positions[demo.truth.bodies.index(finger)]
            distance = np.linalg.norm(finger_pos[during] - part[during], axis=1)
            assert distance.max() <= BRUSH_DISTANCE_M[1] + np.sqrt(3) * BRUSH_WOBBLE_M + 1e-9
        for phase in demo.labels.phases:
            if phase.a == brush.hand or phase.a in demo.scene.hands[brush.hand]:
                assert all(e < brush.start or s > brush.end for s, e in phase.intervals)


def test_hands_rest_on_released_parts_and_hold_placements(demo: SimulatedAssembly) -> None:
    rests = [a for a in demo.actions if a.kind == "rest"]
    assert len(rests) >= 3
    assert REAL_PATTERNS.rest_offset_m[1] <= 0.012
    assert REAL_PATTERNS.hold_before_release_s[0] >= 0.8
