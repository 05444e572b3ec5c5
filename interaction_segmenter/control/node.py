"""Live controller node: end-effector pose, wrench, tactile and object poses in, Cartesian
stiffness setpoints out.

Loads controller.json (`learn-controller`), subscribes (sensor-data QoS by default) to the
scene's end-effector pose, object poses, wrench and tactile topics, and runs
`control.runtime.ControllerRuntime`: progress along the reference demonstration by open-end
DTW, the current segment's stiffness, ramps across segment changes, clamps, and the safe
stiffness when inputs are stale. Publishes

* `stiffness` (interaction_segmenter_msgs/CartesianStiffness): on every fresh wrench sample, at
  most `rate_hz` times a second; a timer keeps the rate while the wrench is silent (then with
  the safe stiffness). header.frame_id is the segment's reference object (`world_frame` for the
  world);
* `/diagnostics`: segment, progress, stale inputs and why, counts, update time.

Bridges (`bridge`): `topic` (the message only) or `fzi`: also sets `stiffness.trans_x ...
stiffness.rot_z` of the FZI cartesian_compliance_controller (`fzi_controller`) through its
set_parameters service, at most `bridge_rate_hz` calls a second, after the clamps. A bad message
is dropped and counted; it never stops the node.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from interaction_segmenter_msgs.msg import CartesianStiffness
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import Float32MultiArray

from interaction_segmenter.common.params import ParameterError
from interaction_segmenter.control.model_file import load_controller
from interaction_segmenter.control.node_settings import FZI_PARAMETERS, NODE_NAME, PARAMETERS
from interaction_segmenter.control.recording import reference_objects
from interaction_segmenter.control.runtime import ControllerRuntime, RuntimeStatus
from interaction_segmenter.control.tracker import Limits
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.ros.node_main import run_node
from interaction_segmenter.ros.parameters import declare_all
from interaction_segmenter.ros.pose_input import pose_decoder, pose_message_class

WINDOW = 4096


class ControllerNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.config = declare_all(self, PARAMETERS)
        if not self.config["controller_file"]:
            raise ParameterError(f"{NODE_NAME}: controller_file is required")
        if not self.config["scene_file"]:
            raise ParameterError(f"{NODE_NAME}: scene_file is required")
        self.model = load_controller(self.config["controller_file"])
        self.scene = load_scene(self.config["scene_file"])
        if not self.scene.end_effector:
            raise ParameterError(f"{self.config['scene_file']}: the scene names no end_effector")
        missing = set(self.model.features.objects) - set(reference_objects(self.scene))
        if missing:
            raise ParameterError(f"the scene lacks the controller's objects {sorted(missing)}")
        c = self.config
        try:
            self.limits = Limits(
                (c["k_min_translation"], c["k_min_rotation"]),
                (c["k_max_translation"], c["k_max_rotation"]),
                (c["max_rate_translation"], c["max_rate_rotation"]),
                (c["safe_stiffness_translation"], c["safe_stiffness_rotation"]),
            )
        except ValueError as error:
            raise ParameterError(f"{NODE_NAME}: {error}") from error
        self.runtime = ControllerRuntime(self.model, self.limits, c["stale_timeout_s"])
        self.period = 1.0 / c["rate_hz"]
        self.last_update: float | None = None
        self.last_status: RuntimeStatus | None = None
        self.callback_errors = 0
        self.wrench_frame: str | None = c["wrench_frame_id"] or None
        self.wrench_foreign_frame = 0
        self.update_ms: deque[float] = deque(maxlen=WINDOW)

        self.stiffness_pub = self.create_publisher(CartesianStiffness, "stiffness", 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        qos = (
            qos_profile_sensor_data
            if c["reliability"] == "best_effort"
            else QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        )
        ee = self.scene.end_effector
        pose_class = pose_message_class(self.scene)
        self.decode_pose = pose_decoder(self.scene, lambda: self.get_clock().now().nanoseconds)
        self.undecodable_poses = 0
        self.create_subscription(
            pose_class, self.scene.topic_of(ee), self.on_end_effector, qos, raw=True
        )
        for name in self.model.features.objects:
            self.create_subscription(
                pose_class, self.scene.topic_of(name), partial(self.on_object, name), qos, raw=True
            )
        if self.scene.wrench_topic:
            self.create_subscription(WrenchStamped, self.scene.wrench_topic, self.on_wrench, qos)
        if self.scene.tactile_topic:
            self.create_subscription(
                Float32MultiArray, self.scene.tactile_topic, self.on_tactile, qos
            )
        self.create_timer(self.period, self.on_timer)
        # Wall clock, not /clock: a replay that stops or dies must still be reported.
        self.last_input_wall: float | None = None
        self.create_timer(
            c["diagnostics_period"],
            self.publish_diagnostics,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )

        self.bridge_client = None
        self.bridge_sent: np.ndarray | None = None
        self.bridge_last = -np.inf
        self.bridge_calls = 0
        self.bridge_skipped = 0
        if c["bridge"] == "fzi":
            service = c["fzi_controller"].rstrip("/") + "/set_parameters"
            self.bridge_client = self.create_client(SetParameters, service)
        self.get_logger().info(
            f"controller {c['controller_file']}: {len(self.model.segments)} segments, "
            f"references {', '.join(self.model.references)}; end effector on "
            f"{self.scene.topic_of(ee)}, wrench on {self.scene.wrench_topic}; bridge {c['bridge']}"
        )

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- inputs ---------------------------------------------------------------------

    def on_end_effector(self, raw: bytes) -> None:
        self.last_input_wall = time.monotonic()
        pose = self.decode_pose(raw)
        if pose is None:  # bytes that are not a pose message: counted in /diagnostics
            self.undecodable_poses += 1
            return
        self._guarded(
            self.runtime.on_end_effector,
            self.now(),
            np.array(pose.position),
            np.array(pose.orientation),
        )

    def on_object(self, name: str, raw: bytes) -> None:
        pose = self.decode_pose(raw)
        if pose is None:
            self.undecodable_poses += 1
            return
        self._guarded(self.runtime.on_object, name, self.now(), np.array(pose.position))

    def on_wrench(self, msg: WrenchStamped) -> None:
        if self.wrench_frame is None:
            self.wrench_frame = msg.header.frame_id
            self.get_logger().info(f"the wrench is expected in frame '{self.wrench_frame}'")
        if msg.header.frame_id != self.wrench_frame:
            self.wrench_foreign_frame += 1
            self.get_logger().warning(
                f"dropping a wrench in frame '{msg.header.frame_id}' (expected "
                f"'{self.wrench_frame}')",
                throttle_duration_sec=5.0,
            )
            return
        f, t = msg.wrench.force, msg.wrench.torque
        now = self.now()
        fresh = self._guarded(self.runtime.on_wrench, now, np.array([f.x, f.y, f.z, t.x, t.y, t.z]))
        if fresh and (self.last_update is None or now - self.last_update >= 0.95 * self.period):
            self.update(now)

    def on_tactile(self, msg: Float32MultiArray) -> None:
        self._guarded(self.runtime.on_tactile, self.now())

    def on_timer(self) -> None:
        now = self.now()
        if self.last_update is None or now - self.last_update >= 1.5 * self.period:
            self.update(now)

    def _guarded(self, function: Any, *args: Any) -> Any:
        try:
            return function(*args)
        except Exception as error:  # one bad message must never stop the node
            self.callback_errors += 1
            self.get_logger().error(f"dropped a message: {error!r}", throttle_duration_sec=5.0)
            return None

    # --- output ---------------------------------------------------------------------

    def update(self, now: float) -> None:
        start = time.perf_counter()
        try:
            status = self.runtime.update(now)
        except Exception as error:
            self.callback_errors += 1
            self.get_logger().error(f"update failed: {error!r}", throttle_duration_sec=5.0)
            return
        self.last_update = now
        self.last_status = status
        self.stiffness_pub.publish(self.message(status, now))
        self.update_ms.append((time.perf_counter() - start) * 1e3)
        if self.bridge_client is not None:
            self.push_to_fzi(now, status.setpoint.stiffness)

    def message(self, status: RuntimeStatus, now: float) -> CartesianStiffness:
        """The setpoint, stamped with the time it was computed for (the ramps' clock)."""
        setpoint = status.setpoint
        msg = CartesianStiffness()
        nanoseconds = round(now * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(nanoseconds, 1_000_000_000)
        reference = setpoint.segment.reference
        msg.header.frame_id = self.config["world_frame"] if reference == "world" else reference
        msg.stiffness = [float(v) for v in setpoint.stiffness]
        msg.damping_ratio = float(self.model.damping_ratio)
        msg.reference_object = reference
        msg.axis_mode = [
            CartesianStiffness.MODE_FORCE
            if setpoint.segment.modes[a] == "force"
            else CartesianStiffness.MODE_POSITION
            for a in ("x", "y", "z", "rx", "ry", "rz")
        ]
        msg.segment_index = setpoint.segment_index
        return msg

    def push_to_fzi(self, now: float, stiffness: np.ndarray) -> None:
        assert self.bridge_client is not None
        if now - self.bridge_last < 1.0 / self.config["bridge_rate_hz"]:
            return
        if self.bridge_sent is not None and np.allclose(stiffness, self.bridge_sent, atol=1e-6):
            return
        if not self.bridge_client.service_is_ready():
            self.bridge_skipped += 1
            return
        request = SetParameters.Request()
        request.parameters = [
            Parameter(
                name=name,
                value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v)),
            )
            for name, v in zip(FZI_PARAMETERS, stiffness, strict=True)
        ]
        self.bridge_client.call_async(request)
        self.bridge_sent = stiffness.copy()
        self.bridge_last = now
        self.bridge_calls += 1

    def publish_diagnostics(self) -> None:
        status = self.last_status
        values: dict[str, str] = {k: str(v) for k, v in self.runtime.counts.items()}
        values["callback_errors"] = str(self.callback_errors)
        values["wrench_foreign_frame"] = str(self.wrench_foreign_frame)
        values["undecodable_poses"] = str(self.undecodable_poses)
        values["bridge"] = self.config["bridge"]
        values["bridge_calls"] = str(self.bridge_calls)
        values["bridge_skipped_not_ready"] = str(self.bridge_skipped)
        if self.update_ms:
            samples = np.asarray(self.update_ms)
            values["update_ms_mean"] = f"{samples.mean():.3f}"
            values["update_ms_p99"] = f"{np.percentile(samples, 99):.3f}"
        level, message = DiagnosticStatus.STALE, "no input yet"
        silent = None if self.last_input_wall is None else time.monotonic() - self.last_input_wall
        if silent is not None:
            values["input_silent_s"] = f"{silent:.3f}"
        if status is not None:
            setpoint = status.setpoint
            values["segment"] = str(setpoint.segment_index)
            values["reference_object"] = setpoint.segment.reference
            values["progress"] = f"{status.progress}/{len(self.model.times) - 1}"
            values["reference_time"] = f"{status.reference_time:.3f}"
            values["stiffness"] = " ".join(f"{v:.1f}" for v in setpoint.stiffness)
            values["stale"] = "; ".join(status.stale_reasons)
            if status.stale_reasons:
                level = DiagnosticStatus.WARN
                message = "stale inputs, safe stiffness: " + "; ".join(status.stale_reasons)
            else:
                level = DiagnosticStatus.OK
                message = f"segment {setpoint.segment_index} ({setpoint.segment.reference})"
        if silent is None:
            level, message = DiagnosticStatus.STALE, "no input yet: the safe stiffness"
        elif silent > self.config["stale_timeout_s"]:
            # With use_sim_time the setpoints follow /clock; this reports a stopped clock too.
            level = DiagnosticStatus.WARN
            message = f"no end-effector pose for {silent:.1f} s (wall clock); " + message
        report = DiagnosticStatus(
            name=f"{self.get_fully_qualified_name()}: controller",
            hardware_id="robot",
            level=level,
            message=message,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
        array = DiagnosticArray(status=[report])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)


def main(argv: Sequence[str] | None = None) -> int:
    return run_node(ControllerNode, NODE_NAME, argv)


if __name__ == "__main__":
    sys.exit(main())
