"""Hand-level labels: training targets, the constrained joint finger Viterbi (against brute
force), and the label checks of `train` / `evaluate`."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from interaction_segmenter.common.types import PairPhases, Results, Scene
from interaction_segmenter.phases.hand_labels import constrained_finger_labels, training_targets
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.voting import vote


def _brute_force(scores, transition, inside, rule):
    n_fingers, n_frames = scores.shape
    best, best_labels = -np.inf, None
    for flat in itertools.product((0, 1), repeat=n_fingers * n_frames):
        labels = np.array(flat).reshape(n_fingers, n_frames)
        ok = np.where(inside, vote(labels.astype(bool), rule, axis=0), ~labels.any(axis=0))
        if not ok.all():
            continue
        value = float((labels * scores).sum())
        value += sum(
            transition[labels[f, t - 1], labels[f, t]]
            for f in range(n_fingers)
            for t in range(1, n_frames)
        )
        if value > best:
            best, best_labels = value, labels
    return best_labels, best


@pytest.mark.parametrize("rule", ["majority", "any", "all"])
def test_constrained_finger_labels_equal_brute_force(rule: str) -> None:
    rng = np.random.default_rng(3)
    for _ in range(4):
        n_fingers, n_frames = 3, 4
        scores = rng.normal(0.0, 2.0, (2, n_fingers, n_frames))
        transition = rng.normal(0.0, 1.0, (2, 2))
        inside = rng.random((2, n_frames)) < 0.6
        labels = constrained_finger_labels(scores, transition, inside, rule)  # type: ignore[arg-type]
        for g in range(2):
            expected, best = _brute_force(scores[g], transition, inside[g], rule)
            got = labels[g].astype(int)
            value = float((got * scores[g]).sum()) + sum(
                transition[got[f, t - 1], got[f, t]]
                for f in range(n_fingers)
                for t in range(1, n_frames)
            )
            assert value == pytest.approx(best)  # optimal (ties may pick another labelling)
            ok = np.where(inside[g], vote(got.astype(bool), rule, axis=0), ~got.any(axis=0))  # type: ignore[arg-type]
            assert ok.all()
            assert expected is not None


def _scene() -> Scene:
    return Scene(
        rate_hz=10.0,
        pose_topic="/mocap/{body}/pose",
        hands={"right_hand": ("r1", "r2", "r3"), "left_hand": ("l1", "l2", "l3")},
        objects=("box", "lid"),
    )


def test_hand_labels_become_latent_fingers_and_finger_labels_stay_as_given() -> None:
    scene = _scene()
    layout = PairLayout.for_scene(scene)
    times = np.arange(0.0, 10.0, 0.1)
    labels = Results(
        [
            PairPhases("right_hand", "box", [(2.0, 4.0)]),  # hand only: latent fingers
            PairPhases("left_hand", "lid", [(5.0, 6.0)]),  # with finger labels: as given
            PairPhases("l1", "lid", [(5.0, 6.5)]),
            PairPhases("box", "lid", [(7.0, 9.0)]),
        ]
    )
    targets = training_targets(layout, labels, times, scene.hands)
    names = layout.names
    inside = (times >= 2.0 - 1e-9) & (times <= 4.0 + 1e-9)
    for finger in ("r1", "r2", "r3"):
        assert np.array_equal(targets.states[names.index((finger, "box"))], inside)
    assert targets.states[names.index(("l1", "lid"))].sum() in (15, 16)
    assert not targets.states[names.index(("l2", "lid"))].any()  # listed hand, unlisted finger
    assert targets.states[names.index(("box", "lid"))].sum() in (20, 21)
    assert len(targets.latent) == 1
    assert sorted(targets.latent_pairs) == sorted(
        names.index((f, "box")) for f in ("r1", "r2", "r3")
    )
