"""Ground truth of the data-glove simulator against its own tracks and joint angles."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.sim.glove import (
    BOX,
    CUP,
    GLOVE_STYLES,
    HAND,
    JOINT_NAMES,
    JOINT_STATE_TOPIC,
    SimulatedGlove,
    simulate_glove,
)

CASES = [(0, "default"), (7, "default"), (3, "person_b"), (5, "person_c_3obj"), (4, "person_a")]


@pytest.fixture(scope="module", params=CASES, ids=[f"{s}-{n}" for s, n in CASES])
def sim(request: pytest.FixtureRequest) -> SimulatedGlove:
    seed, style = request.param
    return simulate_glove(seed, GLOVE_STYLES[style])


def held_objects(sim: SimulatedGlove) -> list[str]:
    return sorted(set(sim.frame_labels) - {""})


def held_mask(sim: SimulatedGlove, obj: str, times: np.ndarray) -> np.ndarray:
    mask = np.zeros(len(times), dtype=bool)
    for phase in sim.phases:
        if phase.b == obj:
            for t0, t1 in phase.intervals:
                mask |= (times >= t0) & (times <= t1)
    return mask


def test_frame_count_rate_and_labels(sim: SimulatedGlove) -> None:
    joints = sim.streams[JOINT_STATE_TOPIC]
    assert 350 <= len(joints.stamps) <= 2000
    assert joints.values.shape == (len(joints.stamps), 22)
    assert joints.names == JOINT_NAMES
    assert 1.0 / np.median(np.diff(joints.stamps)) == pytest.approx(30.0, rel=0.05)
    assert len(sim.frame_labels) == len(joints.stamps)
    assert set(sim.frame_labels) <= {"", *sim.scene.objects}
    assert len(held_objects(sim)) >= 2
    for obj in sim.scene.objects:
        expected = held_mask(sim, obj, joints.stamps)
        np.testing.assert_array_equal(np.array(sim.frame_labels) == obj, expected)


def test_objects_move_only_while_held_and_rigidly_with_the_hand(sim: SimulatedGlove) -> None:
    truth = sim.truth
    hand = truth.index(HAND)
    hand_rotation = Rotation.from_quat(truth.quaternions[hand])
    for obj in held_objects(sim):
        index = truth.index(obj)
        held = held_mask(sim, obj, truth.times)
        steps = np.linalg.norm(np.diff(truth.positions[index], axis=0), axis=1)
        idle = ~(held[1:] | held[:-1])
        assert steps[idle].max() == 0.0
        assert steps[~idle].sum() > 0.1  # it was carried somewhere
        relative = hand_rotation.inv().apply(truth.positions[index] - truth.positions[hand])
        edges = np.flatnonzero(np.diff(np.concatenate([[0], held, [0]]).astype(int)))
        for start, end in zip(edges[0::2], edges[1::2], strict=True):
            # The first frame of a held interval may precede the fine-clock grasp moment.
            spread = np.ptp(relative[start + 1 : end - 1], axis=0)
            assert spread.max() < 1e-9


def test_hand_closes_to_grasp(sim: SimulatedGlove) -> None:
    joints = sim.streams[JOINT_STATE_TOPIC]
    flexion = joints.values[:, [JOINT_NAMES.index(f"{f}_mcp") for f in ("index", "middle")]]
    labels = np.array(sim.frame_labels)
    assert flexion[labels != ""].mean() > flexion[labels == ""].mean() + 0.3
    # The cup is held in a power grasp: the ring finger flexes far more than for the box.
    ring = joints.values[:, JOINT_NAMES.index("ring_mcp")]
    if {CUP, BOX} <= set(held_objects(sim)):
        assert ring[labels == CUP].mean() > ring[labels == BOX].mean() + 0.3


def test_deterministic_per_seed(sim: SimulatedGlove) -> None:
    again = simulate_glove(sim.seed, sim.style)
    np.testing.assert_array_equal(again.truth.positions, sim.truth.positions)
    assert again.truth_dict() == sim.truth_dict()
    assert simulate_glove(sim.seed + 1, sim.style).truth_dict() != sim.truth_dict()


@pytest.mark.parametrize(
    ("style", "low", "high"),
    [("person_a", 350, 400), ("person_b", 350, 400), ("person_b_long", 1400, 1600)],
)
def test_styles_reach_their_lengths(style: str, low: int, high: int) -> None:
    for seed in (1, 2):
        frames = len(simulate_glove(seed, GLOVE_STYLES[style]).frame_labels)
        assert low <= frames <= high


def test_calibration_is_gain_and_offset_on_the_same_motion() -> None:
    plain = replace(GLOVE_STYLES["person_a"], calibration_gain=(1.0, 1.0))
    gained = replace(plain, calibration_gain=(1.1, 1.1))
    a = simulate_glove(2, plain).streams[JOINT_STATE_TOPIC].values
    b = simulate_glove(2, gained).streams[JOINT_STATE_TOPIC].values
    np.testing.assert_allclose(b, 1.1 * a)


def test_regrasps_split_a_carry_with_a_short_empty_gap() -> None:
    style = replace(GLOVE_STYLES["person_a"], regrasp_probability=1.0, target_frames=None)
    sim = simulate_glove(3, style)
    for phase in sim.phases:
        assert len(phase.intervals) % 2 == 0  # every pick is two held intervals
        for (_, end), (start, _) in zip(phase.intervals[0::2], phase.intervals[1::2], strict=True):
            assert 0.2 < start - end < 2.0  # let go and grasped again on the spot


def test_three_objects_and_the_scene_names_the_glove_body() -> None:
    sim = simulate_glove(5, GLOVE_STYLES["person_c_3obj"])
    assert sim.scene.objects == ("cup", "box", "ball") and sim.scene.glove_body == HAND
    assert set(sim.samples) == {HAND, "cup", "box", "ball"}
