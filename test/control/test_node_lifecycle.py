"""controller_node's lifecycle and robot link over DDS (node in its own process), issue 25 rows
1, 4-7, 9 and issue 22's lifecycle:

* numeric parameters that are not finite or out of bounds: one line, exit 2, nothing sent;
* configure / activate / deactivate driven by lifecycle_msgs/ChangeState; deactivate in the
  middle of the force segment (the stand-in reading a pressing target wrench) sends the safe
  stiffness and a zero target wrench at once (topic and robot controller,
  waited for); a set of a read-only parameter is refused; ~/reset answers;
* Ctrl-C while the robot controller holds another stiffness: the safe one is set before exit;
* a robot controller that refuses the set (integer parameters) or is absent: ERROR with the
  reason in /diagnostics;
* the first wrench in another frame (tool0) does not decide the expected frame."""

from __future__ import annotations

import signal
import subprocess
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import rclpy
import rclpy.executors
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from interaction_segmenter_msgs.msg import CartesianStiffness
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter as RclpyParameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger
from support.kinesthetic_live import LearnedSetup, StandInCompliance, learned_setup
from support.kinesthetic_scoring import demo_input
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.control.node_settings import FZI_PARAMETERS
from interaction_segmenter.control.runtime import segment_new_demo

pytestmark = pytest.mark.ros

SAFE = [300.0] * 3 + [20.0] * 3
RATE_HZ = 100.0


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> LearnedSetup:
    return learned_setup(tmp_path_factory.mktemp("lifecycle"), n_learn=4)


def node_command(setup: LearnedSetup, **overrides: Any) -> list[str]:
    values: dict[str, Any] = {
        "controller_file": setup.controller_file,
        "scene_file": setup.scene_file,
        "reliability": "reliable",
        "diagnostics_period": 0.2,
        "rate_hz": RATE_HZ,
    }
    values.update(overrides)
    command = [VENV_PYTHON, "-m", "interaction_segmenter.control.node", "--ros-args"]
    for name, value in values.items():
        command += ["-p", f"{name}:={value}"]
    return command


@pytest.mark.parametrize(
    "name, value",
    [
        ("max_rate_translation", ".inf"),
        ("k_max_translation", ".inf"),
        ("stale_timeout_s", ".inf"),
        ("k_max_rotation", "1e9"),
        ("bridge_rate_hz", ".nan"),
    ],
)
def test_a_parameter_out_of_bounds_stops_the_node_with_one_line(
    setup: LearnedSetup, name: str, value: str
) -> None:
    result = subprocess.run(
        node_command(setup, **{name: value}),
        env=isolated_ros_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in result.stderr


class Graph:
    """The node in its own process, and this process's peer with a stand-in controller."""

    def __init__(self, setup: LearnedSetup, stand_in: bool, integer: bool = False, **params: Any):
        self.env = isolated_ros_env()
        self.process = subprocess.Popen(
            node_command(setup, **params),
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
        self.context = joined_context(self.env)
        self.peer = rclpy.create_node("lifecycle_test_peer", context=self.context)
        self.stand_in = (
            StandInCompliance("stand_in_compliance", integer=integer, context=self.context)
            if stand_in
            else None
        )
        self.received: list[tuple[float, CartesianStiffness]] = []
        self.diagnostics: list[DiagnosticStatus] = []
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.peer.create_subscription(
            CartesianStiffness,
            "/stiffness",
            lambda m: self.received.append((time.monotonic(), m)),
            reliable,
        )
        self.peer.create_subscription(
            DiagnosticArray, "/diagnostics", lambda a: self.diagnostics.extend(a.status), 10
        )
        scene = setup.sim.scene
        self.poses = {
            body: self.peer.create_publisher(PoseStamped, scene.topic_of(body), reliable)
            for body in ("ee", *setup.sim.objects)
        }
        self.wrench = self.peer.create_publisher(WrenchStamped, scene.wrench_topic, reliable)
        self.executor = rclpy.executors.MultiThreadedExecutor(context=self.context)
        for node in (self.peer, self.stand_in):
            if node is not None:
                self.executor.add_node(node)
        threading.Thread(target=self.executor.spin, daemon=True).start()

    def wait(self, condition: Callable[[], bool], what: str, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            assert self.process.poll() is None, self.output()
            time.sleep(0.02)

    def call(self, kind: Any, service: str, request: Any) -> Any:
        client = self.peer.create_client(kind, service)
        self.wait(lambda: client.service_is_ready(), service)
        future = client.call_async(request)
        self.wait(future.done, f"the answer of {service}")
        return future.result()

    def transition(self, transition_id: int) -> bool:
        request = ChangeState.Request()
        request.transition.id = transition_id
        return bool(self.call(ChangeState, "/controller_node/change_state", request).success)

    def output(self) -> str:
        if self.process.poll() is None:
            return ""
        assert self.process.stdout is not None
        return self.process.stdout.read().decode()

    def last_status(self, key: str | None = None) -> Any:
        status = self.diagnostics[-1]
        return status if key is None else {kv.key: kv.value for kv in status.values}.get(key)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2)
        self.context.try_shutdown()
        if self.process.poll() is None:
            self.process.terminate()
            self.process.wait(timeout=20)


def send_demo(graph: Graph, setup: LearnedSetup, until: float, first_frame: str) -> None:
    """The held-out demonstration at its own pace up to demo time `until`; the first wrench
    message in `first_frame`, the others in ft_sensor."""
    demo = demo_input(setup.held_out)
    events = [(t, "ee", i) for i, t in enumerate(demo.end_effector.stamps)]
    events += [(t, "wrench", i) for i, t in enumerate(demo.wrench.stamps)]
    for name, stream in demo.objects.items():
        events += [(t, name, i) for i, t in enumerate(stream.stamps)]
    events.sort(key=lambda e: e[0])
    start_wall, start_demo = time.monotonic(), events[0][0]
    for t, kind, i in events:
        if t > until:
            return
        delay = start_wall + (t - start_demo) - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if kind == "wrench":
            msg = WrenchStamped()
            msg.header.frame_id = first_frame if i == 0 else "ft_sensor"
            v = demo.wrench.values[i]
            msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = map(float, v[:3])
            msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = map(float, v[3:])
            graph.wrench.publish(msg)
            continue
        stream = demo.end_effector if kind == "ee" else demo.objects[kind]
        pose = PoseStamped()
        pose.header.stamp.sec, pose.header.stamp.nanosec = divmod(round(t * 1e9), 10**9)
        p, q = stream.positions[i], stream.quaternions[i]
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = map(float, q)
        graph.poses[kind].publish(pose)


def test_lifecycle_deactivate_and_ctrl_c_send_the_safe_stiffness_first(
    setup: LearnedSetup,
) -> None:
    offline = [s.t_end for s in segment_new_demo(setup.model, demo_input(setup.held_out))]
    graph = Graph(
        setup,
        stand_in=True,
        autostart="false",
        bridge="fzi",
        fzi_controller="/stand_in_compliance",
        bridge_rate_hz=20.0,
        # wrench_frame_id left empty: voted; the first message comes in tool0
    )
    assert graph.stand_in is not None
    try:
        graph.wait(lambda: bool(graph.diagnostics), "the first /diagnostics")
        assert "not configured" in graph.last_status().message
        assert not graph.received  # unconfigured: nothing is sent
        assert graph.transition(Transition.TRANSITION_CONFIGURE)
        graph.wait(lambda: graph.wrench.get_subscription_count() > 0, "the subscriptions")
        time.sleep(0.3)
        assert not graph.received  # configured, inactive: still nothing
        assert graph.transition(Transition.TRANSITION_ACTIVATE)
        graph.wait(lambda: bool(graph.received), "the first setpoint")
        assert np.allclose(graph.received[-1][1].stiffness, SAFE)  # no input yet
        # A read-only parameter cannot be set while running: refused with a reason.
        request = SetParameters.Request()
        request.parameters = [
            Parameter(
                name="k_max_translation",
                value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE, double_value=float("inf")
                ),
            )
        ]
        answer = graph.call(SetParameters, "/controller_node/set_parameters", request)
        assert not answer.results[0].successful and answer.results[0].reason

        # Into the force segment, then deactivate while the robot presses.
        press_until = offline[0] + 1.5
        send_demo(graph, setup, press_until, first_frame="tool0")
        pressing = graph.received[-1][1]
        assert pressing.segment_index == 1 and not np.allclose(pressing.stiffness, SAFE)
        stand_in_before = graph.stand_in.current()
        assert not np.allclose(list(stand_in_before.values()), SAFE)
        # the FZI stand-in reads a target wrench that presses (the end effector's z)
        graph.wait(lambda: bool(graph.stand_in.target_wrenches), "a target wrench")
        assert graph.stand_in.target_wrenches[-1].wrench.force.z > 1.0
        asked = time.time()
        assert graph.transition(Transition.TRANSITION_DEACTIVATE)
        answered = time.time()
        # The robot controller has the safe stiffness when the transition returns (waited
        # for); on the topic the setpoint after the last regular one is the safe stiffness at
        # once (no ramp over further periods), stamped during the transition.
        assert np.allclose([graph.stand_in.current()[p] for p in FZI_PARAMETERS], SAFE)
        graph.wait(
            lambda: np.allclose(graph.received[-1][1].stiffness, SAFE), "the safe setpoint", 5.0
        )
        last, before = graph.received[-1][1], graph.received[-2][1]
        assert not np.allclose(before.stiffness, SAFE)  # pressing, then safe: one step
        stamp = last.header.stamp.sec + 1e-9 * last.header.stamp.nanosec
        assert asked - 0.01 <= stamp <= answered + 0.01
        # and the safe targets: a zero wrench
        graph.wait(
            lambda: graph.stand_in.target_wrenches[-1].wrench.force.z == 0.0,
            "the safe target wrench",
            5.0,
        )
        count = len(graph.received)
        time.sleep(0.3)
        assert len(graph.received) == count  # inactive: nothing more
        graph.wait(lambda: "inactive" in graph.last_status().message, "inactive diagnostics")
        # The wrench frame was voted: the first message (tool0) did not decide it.
        report = {kv.key: kv.value for kv in graph.last_status().values}
        assert int(report["wrenches"]) > 50 and report["wrench_foreign_frame"] == "0"
        assert int(report["wrench_held_while_voting_frame"]) >= 1
        reset = graph.call(Trigger, "/controller_node/reset", Trigger.Request())
        assert reset.success

        # Active again, then Ctrl-C while the robot controller holds another stiffness.
        assert graph.transition(Transition.TRANSITION_ACTIVATE)
        graph.wait(lambda: len(graph.received) > count, "setpoints again")
        graph.stand_in.set_parameters([RclpyParameter(p, value=999.0) for p in FZI_PARAMETERS])
        graph.process.send_signal(signal.SIGINT)
        assert graph.process.wait(timeout=30) == 0, graph.output()
        assert np.allclose([graph.stand_in.current()[p] for p in FZI_PARAMETERS], SAFE)
        assert np.allclose(graph.received[-1][1].stiffness, SAFE)
    finally:
        graph.close()


@pytest.mark.parametrize("case", ["integer parameters", "absent"])
def test_a_refused_or_missing_robot_controller_is_an_error_with_the_reason(
    setup: LearnedSetup, case: str
) -> None:
    graph = Graph(
        setup,
        stand_in=case != "absent",
        integer=True,
        bridge="fzi",
        # A name no other test's stand-in has: a stand-in still shutting down in a reused
        # domain once answered for the absent controller.
        fzi_controller="/stand_in_compliance" if case != "absent" else "/absent_compliance",
        bridge_timeout_s=0.5,
    )
    try:
        graph.wait(
            lambda: bool(graph.diagnostics) and graph.last_status().level == DiagnosticStatus.ERROR,
            "an ERROR in /diagnostics",
        )
        problem = graph.last_status("bridge_problem")
        if case == "absent":
            assert "absent" in problem and "/absent_compliance" in problem
        else:
            assert "rejected the set" in problem and "type" in problem.lower()
            assert int(graph.last_status("bridge_rejected")) >= 1
        assert graph.process.poll() is None  # the node keeps running (and sending the topic)
        graph.wait(lambda: bool(graph.received), "setpoints on the topic")
        assert np.allclose(graph.received[-1][1].stiffness, SAFE)
    finally:
        graph.close()
