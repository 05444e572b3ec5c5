"""Ground truth of the data-glove simulator against its own tracks and joint angles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.sim.glove import (
    BOX,
    CUP,
    HAND,
    JOINT_NAMES,
    JOINT_STATE_TOPIC,
    SimulatedGlove,
    simulate_glove,
)


@pytest.fixture(scope="module", params=[0, 7])
def sim(request: pytest.FixtureRequest) -> SimulatedGlove:
    return simulate_glove(request.param)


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
    assert set(sim.frame_labels) == {"", CUP, BOX}
    for obj in (CUP, BOX):
        expected = held_mask(sim, obj, joints.stamps)
        np.testing.assert_array_equal(np.array(sim.frame_labels) == obj, expected)


def test_objects_move_only_while_held_and_rigidly_with_the_hand(sim: SimulatedGlove) -> None:
    truth = sim.truth
    hand = truth.index(HAND)
    hand_rotation = Rotation.from_quat(truth.quaternions[hand])
    for obj in (CUP, BOX):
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
    assert ring[labels == CUP].mean() > ring[labels == BOX].mean() + 0.3


def test_deterministic_per_seed(sim: SimulatedGlove) -> None:
    again = simulate_glove(sim.seed)
    np.testing.assert_array_equal(again.truth.positions, sim.truth.positions)
    assert again.truth_dict() == sim.truth_dict()
    assert simulate_glove(sim.seed + 1).truth_dict() != sim.truth_dict()
