"""Operator controls of the interaction node: `~/reset`, and parameters changed at run time
where that is safe (vote rule, smoothing lag), refused with a reason where not."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy
import rclpy.executors
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.phases.node import InteractionNode

pytestmark = pytest.mark.ros
SCENE = Scene(
    rate_hz=100.0, pose_topic="/ctl/{body}/pose", hands={"h": ("f1", "f2")}, objects=("box",)
)


@pytest.fixture
def graph(
    tmp_path: Path,
) -> Iterator[tuple[InteractionNode, rclpy.node.Node, rclpy.executors.Executor]]:
    scene_file = tmp_path / "scene.yaml"
    save_scene(SCENE, scene_file)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=98)
    node = InteractionNode(
        context=context, parameter_overrides=[Parameter("scene_file", value=str(scene_file))]
    )
    client_node = rclpy.create_node("operator", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(client_node)
    yield node, client_node, executor
    executor.shutdown(timeout_sec=1)
    node.destroy_node()
    client_node.destroy_node()
    context.try_shutdown()


def call(executor, client, request):
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=10)
    return future.result()


def test_reset_service_clears_the_state(graph) -> None:
    node, operator, executor = graph
    for k in range(50):
        node.assembler.push(0, 1.0 + k / 100, [0, 0, 0], [0, 0, 0, 1])
    assert node.assembler.stats.accepted[0] == 50
    tracker_before = node.tracker
    reply = call(
        executor, operator.create_client(Trigger, "/interaction_node/reset"), Trigger.Request()
    )
    assert reply.success and "reset" in reply.message
    assert node.tracker is not tracker_before and node.resets == 1
    # the assembler starts over: a stamp from before is accepted again (no out-of-order drop)
    node.assembler.push(0, 1.0, [0, 0, 0], [0, 0, 0, 1])
    assert node.assembler.stats.dropped_out_of_order[0] == 0


def set_parameters(executor, operator, *parameters: Parameter):
    client = operator.create_client(SetParameters, "/interaction_node/set_parameters")
    request = SetParameters.Request(parameters=[p.to_parameter_msg() for p in parameters])
    return call(executor, client, request).results


def test_live_parameters_change_and_others_are_refused_with_a_reason(graph) -> None:
    node, operator, executor = graph
    (result,) = set_parameters(executor, operator, Parameter("smoothing_lag_s", value=0.25))
    assert result.successful
    assert node.tracker.model.smoothing_lag_s == 0.25 and node.tracker.lag == 25
    (result,) = set_parameters(executor, operator, Parameter("vote_rule", value="all"))
    assert result.successful and node.tracker.model.vote_rule == "all"
    (result,) = set_parameters(executor, operator, Parameter("vote_rule", value="most"))
    assert not result.successful and "must be one of" in result.reason
    assert node.tracker.model.vote_rule == "all"
    (result,) = set_parameters(executor, operator, Parameter("max_frame_skew", value=0.5))
    assert not result.successful and "read-only" in result.reason.lower()


@pytest.mark.parametrize("reliability", ["best_effort", "reliable"])
def test_only_reliable_input_subscriptions_carry_qos_event_handlers(
    tmp_path: Path, reliability: str
) -> None:
    """Every QoS event handler is polled for every message; a best-effort subscription's
    incompatible-QoS event cannot happen, so the node's pose subscriptions get none then (at
    32 bodies that is some 15 % of a core), and keep rclpy's warning when reliable."""
    scene_file = tmp_path / "scene.yaml"
    save_scene(SCENE, scene_file)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=97)
    node = InteractionNode(
        context=context,
        parameter_overrides=[
            Parameter("scene_file", value=str(scene_file)),
            Parameter("reliability", value=reliability),
        ],
    )
    try:
        topics = {SCENE.topic_of(body) for body in SCENE.bodies}
        inputs = [s for s in node.subscriptions if s.topic_name in topics]
        assert len(inputs) == len(topics)
        handlers = [len(s.event_handlers) for s in inputs]
        if reliability == "best_effort":
            assert handlers == [0] * len(inputs)
        else:
            assert min(handlers) >= 1  # incompatible QoS (and the type event where supported)
    finally:
        node.destroy_node()
        context.try_shutdown()
