"""A small synthetic sequence whose segmentation is known, through train and segment."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.features import ActionFeatures, feature_names

NAMES = feature_names(["cup", "box"])
# Per action: f0, |v_hand|, |v_cup|, |v_box| (the dot products follow from co-motion).
LEVELS = {"empty": (3.0, 0.05, 0.0, 0.0), "cup": (13.0, 0.3, 0.3, 0.0), "box": (8.0, 0.3, 0.0, 0.3)}


def sequence(plan: list[tuple[str, int]], seed: int) -> tuple[ActionFeatures, list[str]]:
    rng = np.random.default_rng(seed)
    labels = [label for label, count in plan for _ in range(count)]
    n = len(labels)
    values = np.zeros((n, len(NAMES)))
    for t, label in enumerate(labels):
        f0, hand, cup, box = LEVELS[label]
        speeds = np.array([hand, cup, box]) * (1 + 0.1 * rng.normal(size=3))
        values[t, 0] = f0 + 0.2 * rng.normal()
        values[t, 2:5] = np.abs(speeds)
        values[t, 5] = speeds[0] * speeds[1]
        values[t, 6] = speeds[0] * speeds[2]
        values[t, 7] = speeds[1] * speeds[2]
        values[t, 8] = 0.05 if label == "cup" else 0.3 + 0.05 * rng.random()  # |p_hand - p_cup|
        values[t, 9] = 0.05 if label == "box" else 0.3 + 0.05 * rng.random()
        values[t, -1] = t
    values[1:, 1] = np.diff(values[:, 0]) * 30
    times = np.arange(n) / 30.0
    return ActionFeatures(times, values, np.ones_like(values, dtype=bool), NAMES), labels


def test_known_segmentation_is_found_and_named() -> None:
    train = sequence([("empty", 40), ("cup", 30), ("empty", 30), ("box", 30), ("empty", 20)], 0)
    model = clm.train([train], clm.ClmSettings(prototypes=40))
    plan = [("empty", 25), ("box", 45), ("empty", 15), ("cup", 20), ("empty", 35), ("cup", 10)]
    features, truth = sequence(plan, 1)
    result = clm.segment(model, features)
    assert result.labels == truth
    starts = np.cumsum([0] + [count for _, count in plan[:-1]])
    assert [s.start for s in result.segments] == starts.tolist()
    assert [s.label for s in result.segments] == [label for label, _ in plan]
    assert result.result.converged
