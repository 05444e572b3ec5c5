"""What the live interaction node can publish for RViz / Foxglove beside its outputs: the
world -> body transforms of a frame on /tf and the bodies' frame-locked shapes (markers), as
CDR bytes (the node publishes them as they are; rclpy takes serialized messages).

Both are off by default (node parameters ``publish_tf`` and ``publish_markers``): a mocap
driver often publishes /tf itself, and two publishers of one transform make tf jump.

API
---
``LiveVisuals(scene, world_frame="world")``
``visuals.tf_bytes(stamp_s, positions, quaternions, valid) -> bytes | None``
    A TFMessage with world -> body for every body seen in this frame (`valid`), stamped with
    the frame's time; None when no body is seen. The layout of each set of seen bodies is
    built once (`phases.visualization.tf_layout`), so a frame costs one row encoding.
``visuals.marker_bytes(stamp_s) -> bytes``
    The MarkerArray of one shape per body in the body's own frame (frame-locked: it follows
    the transforms; publishing it once a second is enough).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from interaction_segmenter.common.stamps import scalar_stamp
from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.cdr_template import FixedLayout
from interaction_segmenter.phases.visualization import body_marker_layout, tf_layout


class LiveVisuals:
    def __init__(self, scene: Scene, world_frame: str = "world") -> None:
        self.bodies = scene.tracked_bodies
        self.world_frame = world_frame
        self._tf_layouts: dict[bytes, tuple[FixedLayout, np.ndarray]] = {}
        self._markers = body_marker_layout(scene, self.bodies)

    def tf_bytes(
        self, stamp_s: float, positions: Any, quaternions: Any, valid: Any
    ) -> bytes | None:
        seen_mask = np.asarray(valid, dtype=bool)
        if not seen_mask.any():
            return None
        key = np.packbits(seen_mask).tobytes() + bytes([len(seen_mask) % 8])
        if key not in self._tf_layouts:
            seen = np.flatnonzero(seen_mask)
            names = [self.bodies[b] for b in seen]
            self._tf_layouts[key] = (tf_layout(self.world_frame, names), seen)
        layout, seen = self._tf_layouts[key]
        sec, nanosec = scalar_stamp(stamp_s)
        row = layout.encode(
            {
                "sec": np.array([sec]),
                "nanosec": np.array([nanosec]),
                "translation": np.asarray(positions, dtype=np.float64)[seen].reshape(1, -1),
                "rotation": np.asarray(quaternions, dtype=np.float64)[seen].reshape(1, -1),
            }
        )
        return row[0].tobytes()

    def marker_bytes(self, stamp_s: float) -> bytes:
        sec, nanosec = scalar_stamp(stamp_s)
        return self._markers.encode({"sec": np.array([sec]), "nanosec": np.array([nanosec])})[
            0
        ].tobytes()
