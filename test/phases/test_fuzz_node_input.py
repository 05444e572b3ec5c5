"""Fuzzing the interaction node's pose callback with hypothesis (in this process, no spin).

Arbitrary bytes and PoseStamped messages with any stamp, frame_id and values go through
`InteractionNode.on_pose`, the code a subscription runs. Nothing may escape it, and every
message must be accounted for by a documented counter (accepted, invalid, out of order,
outlier stamp, foreign frame, undecodable) or be held by the stamp gate: `callback_errors`
(the catch-all for bugs) stays 0.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator

import pytest
import rclpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter

from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.phases.node import InteractionNode

pytestmark = pytest.mark.ros

SCENE = Scene(
    rate_hz=100.0, pose_topic="/fuzz/{body}/pose", hands={"h": ("f1", "f2")}, objects=("box",)
)


@pytest.fixture(scope="module")
def node(tmp_path_factory: pytest.TempPathFactory) -> Iterator[InteractionNode]:
    scene_file = tmp_path_factory.mktemp("fuzz") / "scene.yaml"
    save_scene(SCENE, scene_file)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=97)
    node = InteractionNode(
        context=context, parameter_overrides=[Parameter("scene_file", value=str(scene_file))]
    )
    yield node
    node.destroy_node()
    context.try_shutdown()


def pose_cdr(sec: int, nanosec: int, frame_id: bytes, values: list[float]) -> bytes:
    """PoseStamped CDR as DDS delivers it (little endian), any field values."""
    head = struct.pack("<2BxxiII", 0, 1, sec, nanosec, len(frame_id) + 1) + frame_id + b"\0"
    head += bytes(-(len(head) - 4) % 8)  # align the doubles to 8 after the encapsulation
    return head + struct.pack("<7d", *values)


doubles = st.floats(allow_nan=True, allow_infinity=True, width=64)
messages = st.one_of(
    st.binary(max_size=120),  # anything at all
    st.builds(
        pose_cdr,
        sec=st.integers(-(2**31), 2**31 - 1),
        nanosec=st.integers(0, 2**32 - 1),
        frame_id=st.sampled_from([b"world", b"camera", b"", b"w" * 2000, b"\xff\xfe"]),
        values=st.lists(doubles, min_size=7, max_size=7),
    ),
    st.builds(  # plausible poses around one clock, so the gate and the frames get exercised
        pose_cdr,
        sec=st.integers(1000, 1003),
        nanosec=st.integers(0, 999_999_999),
        frame_id=st.just(b"world"),
        values=st.lists(st.floats(-1, 1), min_size=7, max_size=7),
    ),
)


@settings(
    max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(batch=st.lists(st.tuples(st.integers(0, 2), messages), min_size=1, max_size=30))
def test_every_message_is_handled_and_counted(
    node: InteractionNode, batch: list[tuple[int, bytes]]
) -> None:
    stats = node.assembler.stats
    for body, raw in batch:
        node.on_pose(body, raw, {})  # no message info: as from a bare rmw
    assert node.callback_errors == 0
    counted = (
        sum(stats.accepted)
        + sum(stats.dropped_invalid)
        + sum(stats.dropped_out_of_order)
        + sum(stats.dropped_outlier)
        + sum(node.foreign_frame)
        + sum(node.undecodable)
    )
    held = len(node.assembler._gate._held)
    node.handled = getattr(node, "handled", 0) + len(batch)
    assert counted + held == node.handled
    node.publish_diagnostics()  # the report is built from these counters, whatever they hold
    assert all(math.isfinite(v) for v in node.processing_ms)
