"""Glove features and labels from the simulator (ground truth) for the action tests."""

from __future__ import annotations

from interaction_segmenter.actions.features import ActionFeatures, compute_features
from interaction_segmenter.sim.glove import (
    GLOVE_STYLES,
    HAND,
    JOINT_STATE_TOPIC,
    SimulatedGlove,
    simulate_glove,
)


def features_of(sim: SimulatedGlove) -> ActionFeatures:
    joints = sim.streams[JOINT_STATE_TOPIC]
    objects = [b for b in sim.scene.objects if b != HAND]
    bodies = [HAND, *objects]
    return compute_features(
        joints.stamps,
        joints.values,
        [sim.samples[b].stamps for b in bodies],
        [sim.samples[b].positions for b in bodies],
        objects,
    )


def labelled(seed: int, style: str) -> tuple[ActionFeatures, list[str]]:
    sim = simulate_glove(seed, GLOVE_STYLES[style])
    return features_of(sim), list(sim.frame_labels)
