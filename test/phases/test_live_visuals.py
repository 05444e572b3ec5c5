"""The node's optional /tf and body markers (phases/live_visuals.py) decode, with rosbags'
deserializer, to the poses they were made from."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.common import paths
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.live_visuals import LiveVisuals


def test_tf_and_markers_decode_to_the_frame_they_were_made_from() -> None:
    scene = load_scene(paths.bags_dir() / "assembly_demo.scene.yaml")
    visuals = LiveVisuals(scene)
    rng = np.random.default_rng(4)
    n = len(scene.tracked_bodies)
    store = project_typestore()
    for _ in range(3):  # different sets of seen bodies
        positions = rng.normal(size=(n, 3))
        quaternions = rng.normal(size=(n, 4))
        quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
        valid = rng.random(n) < 0.7
        valid[0] = True
        data = visuals.tf_bytes(12.25, positions, quaternions, valid)
        assert data is not None
        message = store.deserialize_cdr(data, "tf2_msgs/msg/TFMessage")
        children = [t.child_frame_id for t in message.transforms]
        assert children == [b for b, seen in zip(scene.tracked_bodies, valid, strict=True) if seen]
        for t in message.transforms:
            b = scene.tracked_bodies.index(t.child_frame_id)
            assert t.header.frame_id == "world"
            assert (t.header.stamp.sec, t.header.stamp.nanosec) == (12, 250_000_000)
            got = t.transform.translation
            np.testing.assert_array_equal([got.x, got.y, got.z], positions[b])
            q = t.transform.rotation
            np.testing.assert_array_equal([q.x, q.y, q.z, q.w], quaternions[b])
    assert visuals.tf_bytes(1.0, positions, quaternions, np.zeros(n, dtype=bool)) is None
    markers = store.deserialize_cdr(visuals.marker_bytes(3.5), "visualization_msgs/msg/MarkerArray")
    assert [m.header.frame_id for m in markers.markers] == list(scene.tracked_bodies)
    assert all(m.frame_locked for m in markers.markers)
