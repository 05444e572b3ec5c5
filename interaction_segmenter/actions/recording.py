"""Glove features of a recording read from a bag (the glue between io/ and the CLM)."""

from __future__ import annotations

from dataclasses import dataclass

from interaction_segmenter.actions.features import (
    DEFAULT_MAX_GAP_S,
    ActionFeatures,
    compute_features,
)
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import Recording, Scene


@dataclass(frozen=True)
class GloveBodies:
    joint_state_topic: str
    hand: str
    objects: tuple[str, ...]


def glove_bodies(scene: Scene) -> GloveBodies:
    """The glove topic, the body wearing the glove (``glove_body``, default "hand") and objects."""
    if not scene.joint_state_topic:
        raise UserFacingError("the scene has no joint_state_topic (the data glove)")
    hand = getattr(scene, "glove_body", None) or "hand"
    tracked = set(getattr(scene, "tracked_bodies", scene.bodies))
    if hand not in tracked:
        raise UserFacingError(f"the glove body {hand!r} is not a tracked body of the scene")
    objects = tuple(b for b in scene.objects if b != hand)
    if not objects:
        raise UserFacingError("the scene lists no objects besides the glove body")
    return GloveBodies(scene.joint_state_topic, hand, objects)


def features_of_recording(
    recording: Recording, scene: Scene, max_gap: float = DEFAULT_MAX_GAP_S
) -> ActionFeatures:
    bodies = glove_bodies(scene)
    joints = recording.streams.get(bodies.joint_state_topic)
    if joints is None or len(joints.stamps) < 2:
        raise UserFacingError(f"no glove messages on {bodies.joint_state_topic}")
    order = [bodies.hand, *bodies.objects]
    return compute_features(
        joints.stamps,
        joints.values,
        [recording.bodies[b].stamps for b in order],
        [recording.bodies[b].positions for b in order],
        bodies.objects,
        max_gap,
    )
