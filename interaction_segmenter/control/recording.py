"""A recorded demonstration (`common.types.Recording` of a kinesthetic scene) as method input.

The scene names the end effector (`end_effector`, its pose topic usually via `body_topics`),
the wrench and tactile topics and the objects; `objects` may be empty (the world frame is then
the only reference). The wrench is taken to be expressed in the end-effector frame (a sensor on
the flange whose frame_id is aligned with the end effector's).
"""

from __future__ import annotations

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import BodySamples, Recording, Scene
from interaction_segmenter.control.demo import DemoInput, PoseStream, VectorStream


def _pose(samples: BodySamples) -> PoseStream:
    return PoseStream(samples.stamps, samples.positions, samples.quaternions)


def reference_objects(scene: Scene) -> tuple[str, ...]:
    return tuple(o for o in scene.objects if o != scene.end_effector)


def demo_from_recording(recording: Recording, name: str) -> DemoInput:
    scene = recording.scene
    if not scene.end_effector:
        raise UserFacingError(f"{name}: the scene names no end_effector (needed: end_effector:)")
    ee = recording.bodies.get(scene.end_effector)
    if ee is None or len(ee.stamps) < 2:
        raise UserFacingError(
            f"{name}: no end-effector poses on {scene.topic_of(scene.end_effector)}"
        )
    wrench = None
    if scene.wrench_topic and scene.wrench_topic in recording.streams:
        stream = recording.streams[scene.wrench_topic]
        wrench = VectorStream(stream.stamps, stream.values)
    tactile = None
    if scene.tactile_topic and scene.tactile_topic in recording.streams:
        stream = recording.streams[scene.tactile_topic]
        tactile = VectorStream(stream.stamps, stream.values)
    objects = {}
    for body in reference_objects(scene):
        samples = recording.bodies.get(body)
        if samples is None or len(samples.stamps) == 0:
            raise UserFacingError(
                f"{name}: object {body!r} is never seen on {scene.topic_of(body)}"
            )
        objects[body] = _pose(samples)
    return DemoInput(_pose(ee), wrench, tactile, objects, name)
