"""Live controller node: end-effector pose, wrench, tactile and object poses in, Cartesian
stiffness setpoints out; a lifecycle node.

Lifecycle (rclpy.lifecycle): *configure* checks the parameters, loads and validates the
controller file and the scene (the file must have been learned with this scene's bodies and
streams) and subscribes; *activate* starts publishing setpoints; *deactivate*, *shutdown* and
*error* send the safe stiffness first (on the topic and, with the fzi bridge, to the robot
controller, waiting for its answer), then stop. With ``autostart`` (default) the node
configures and activates itself; Ctrl-C / SIGTERM go through shutdown (the safe stiffness) too.

While active it runs `control.runtime.ControllerRuntime` on a steady clock (time.monotonic()):
progress along the reference demonstration by open-end DTW, the current segment's stiffness
rotated into ``compliance_frame``, the setpoint guard (finite, clamps, ramps), the safe
stiffness when inputs are stale. Publishes

* `stiffness` (interaction_segmenter_msgs/CartesianStiffness): on every fresh wrench sample, at
  most `rate_hz` times a second; a timer keeps the rate while the wrench is silent (then with
  the safe stiffness). header.frame_id is the compliance frame (the end effector's body name,
  `world_frame`, or an object), stiffness the diagonal of R K R^T in it;
* `target_wrench` (geometry_msgs/WrenchStamped, compliance frame; `target_wrench_topic`): the
  force the robot should apply on the segment's force axes, the negated GMR of the learned
  force at the current surface speed (`control.targets`), rated and ramped; zero when safe;
* `target_pose` (geometry_msgs/PoseStamped, `world_frame`; `target_pose_topic`): the segment's
  attractor on its position axes, the measured position on its force axes, speed- and
  offset-limited; the measured pose when safe. With the fzi bridge both also go to
  `<fzi_controller>/target_wrench` and `<fzi_controller>/target_frame`;
* `/diagnostics`: segment, progress, stale inputs, guard faults and bridge problems (ERROR),
  the dropped off-diagonal share, counts, update time.

`~/reset` (std_srvs/Trigger): progress starts again at the beginning (a new run).

Bridges (`bridge`): `topic` (the message only) or `fzi`: also sets `stiffness.trans_x ...
stiffness.rot_z` of the FZI cartesian_compliance_controller (`fzi_controller`) atomically
through its set_parameters_atomically service (`ros.fzi_bridge`), reading every answer;
damping_ratio has no FZI counterpart and is not sent (reported in /diagnostics). A bad message
is dropped and counted; it never stops the node.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from interaction_segmenter_msgs.msg import CartesianStiffness
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float32MultiArray
from std_srvs.srv import Trigger

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.params import ParameterError
from interaction_segmenter.control.guard import Limits
from interaction_segmenter.control.inputs import FrameVote
from interaction_segmenter.control.model_file import load_controller, scene_mismatch
from interaction_segmenter.control.node_report import controller_diagnostics
from interaction_segmenter.control.node_settings import FZI_PARAMETERS, NODE_NAME, PARAMETERS
from interaction_segmenter.control.recording import reference_objects
from interaction_segmenter.control.runtime import (
    END_EFFECTOR,
    WORLD,
    ControllerRuntime,
    RuntimeOptions,
    RuntimeStatus,
)
from interaction_segmenter.control.targets import TargetLimits
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.ros.fzi_bridge import ParameterBridge
from interaction_segmenter.ros.parameters import declare_all
from interaction_segmenter.ros.pose_input import pose_decoder, pose_message_class

WINDOW = 4096
SAFE_WAIT_S = 2.0  # how long deactivation / shutdown wait for the robot controller's answer
AXES6 = ("x", "y", "z", "rx", "ry", "rz")


class ControllerNode(LifecycleNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.config = declare_all(self, PARAMETERS)  # every value checked, one-line refusal
        self.active = False
        self.runtime: ControllerRuntime | None = None
        self.bridge: ParameterBridge | None = None
        self.last_update: float | None = None
        self.last_status: RuntimeStatus | None = None
        self.last_fault: str | None = None
        self.callback_errors = 0
        self.wrench_foreign_frame = 0
        self.wrench_voting = 0
        self.undecodable_poses = 0
        self.update_ms: deque[float] = deque(maxlen=WINDOW)
        self.last_input_wall: float | None = None
        self.clamp_warnings: list[str] = []
        self.configure_error = ""
        self.stiffness_pub = self.create_publisher(CartesianStiffness, "stiffness", 10)
        self.target_pubs: list[tuple[Any, Any]] = []  # (wrench publisher or None, pose or None)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_service(Trigger, "~/reset", self.on_reset)
        self._lock = threading.RLock()  # callbacks here, transitions from main() too
        # The robot link's client lives on a helper node with its own executor thread, so that
        # a transition callback can wait for the robot controller's answer.
        self.link = rclpy.create_node(
            f"{NODE_NAME}_robot_link", namespace=self.get_namespace(), context=self.context
        )
        # Steady clock, not /clock: a replay that stops or dies must still be reported.
        self.create_timer(
            self.config["diagnostics_period"],
            self.publish_diagnostics,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )

    # --- lifecycle --------------------------------------------------------------------

    def configure_from_parameters(self) -> None:
        """Load and check everything; raises ParameterError / FileFormatError (one line)."""
        c = self.config
        if not c["controller_file"]:
            raise ParameterError(f"{NODE_NAME}: controller_file is required")
        if not c["scene_file"]:
            raise ParameterError(f"{NODE_NAME}: scene_file is required")
        self.model = load_controller(c["controller_file"])
        self.scene = load_scene(c["scene_file"])
        if not self.scene.end_effector:
            raise ParameterError(f"{c['scene_file']}: the scene names no end_effector")
        missing = set(self.model.features.objects) - set(reference_objects(self.scene))
        if missing:
            raise ParameterError(f"the scene lacks the controller's objects {sorted(missing)}")
        errors, warnings = scene_mismatch(self.model, self.scene)
        if errors:
            raise ParameterError(
                f"{c['controller_file']} was learned with another scene than "
                f"{c['scene_file']}: " + "; ".join(errors)
            )
        for warning in warnings:
            self.get_logger().warning(f"{c['controller_file']}: {warning}")
        try:
            self.limits = Limits(
                (c["k_min_translation"], c["k_min_rotation"]),
                (c["k_max_translation"], c["k_max_rotation"]),
                (c["max_rate_translation"], c["max_rate_rotation"]),
                (c["safe_stiffness_translation"], c["safe_stiffness_rotation"]),
            )
            options = RuntimeOptions(
                stale_timeout_s=c["stale_timeout_s"],
                compliance_frame=c["compliance_frame"],
                pose_gate=c["pose_gate"],
                max_speed_mps=c["max_speed_mps"],
                pose_tolerance_m=c["pose_tolerance_m"],
                pose_reanchor_s=c["pose_reanchor_s"],
                max_force_n=c["max_force_n"],
                max_torque_nm=c["max_torque_nm"],
                auto_reset_s=max(c["auto_reset_s"], c["stale_timeout_s"]),
                cost_cap=c["tracker_cost_cap"] or None,
                segment_clock=c["segment_clock"],
            )
            targets = TargetLimits(
                c["max_target_force_n"],
                c["max_target_force_rate"],
                c["max_target_offset_m"],
                c["max_target_speed_mps"],
                c["reach_horizon_s"],
                c["path_lookahead_s"],
            )
            self.runtime = ControllerRuntime(
                self.model, self.limits, options=options, target_limits=targets
            )
        except ValueError as error:
            raise ParameterError(f"{NODE_NAME}: {error}") from error
        self.clamp_warnings = self.clamped_segments()
        for warning in self.clamp_warnings:
            self.get_logger().warning(warning)
        self.period = 1.0 / c["rate_hz"]
        self.vote = FrameVote(c["wrench_frame_id"], c["wrench_frame_window_s"])
        qos = (
            qos_profile_sensor_data
            if c["reliability"] == "best_effort"
            else QoSProfile(depth=c["reliable_queue_depth"], reliability=ReliabilityPolicy.RELIABLE)
        )
        ee = self.scene.end_effector
        pose_class = pose_message_class(self.scene)
        self.decode_pose = pose_decoder(self.scene, lambda: self.get_clock().now().nanoseconds)
        self.subscriptions_made = [
            self.create_subscription(
                pose_class, self.scene.topic_of(ee), self.on_end_effector, qos, raw=True
            )
        ]
        for name in self.model.features.objects:
            self.subscriptions_made.append(
                self.create_subscription(
                    pose_class,
                    self.scene.topic_of(name),
                    partial(self.on_object, name),
                    qos,
                    raw=True,
                )
            )
        if self.scene.wrench_topic:
            self.subscriptions_made.append(
                self.create_subscription(
                    WrenchStamped, self.scene.wrench_topic, self.on_wrench, qos
                )
            )
        if self.scene.tactile_topic:
            self.subscriptions_made.append(
                self.create_subscription(
                    Float32MultiArray, self.scene.tactile_topic, self.on_tactile, qos
                )
            )
        self.update_timer: Any = self.create_timer(
            self.period, self.on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.make_target_publishers()
        if c["bridge"] == "fzi":
            self.bridge = ParameterBridge(
                self.link,
                c["fzi_controller"],
                FZI_PARAMETERS,
                c["bridge_rate_hz"],
                c["bridge_timeout_s"],
            )
        self.get_logger().info(
            f"controller {c['controller_file']}: {len(self.model.segments)} segments, "
            f"references {', '.join(self.model.references)}; end effector on "
            f"{self.scene.topic_of(ee)}, wrench on {self.scene.wrench_topic}; stiffness in "
            f"{self.compliance_frame_id()}; bridge {c['bridge']}"
        )

    def make_target_publishers(self) -> None:
        """Our own target topics, and with the fzi bridge FZI's (target_wrench, target_frame
        under the controller's name)."""
        c = self.config
        topics = [(c["target_wrench_topic"], c["target_pose_topic"])]
        if c["bridge"] == "fzi":
            base = c["fzi_controller"].rstrip("/")
            topics.append((f"{base}/target_wrench", f"{base}/target_frame"))
        for wrench, pose in topics:
            self.target_pubs.append(
                (
                    self.create_publisher(WrenchStamped, wrench, 10) if wrench else None,
                    self.create_publisher(PoseStamped, pose, 10) if pose else None,
                )
            )

    def clamped_segments(self) -> list[str]:
        """The segments whose learned stiffness the clamps change (a warning at configure)."""
        assert self.runtime is not None
        low = self.limits.per_axis(self.limits.k_min)
        high = self.limits.per_axis(self.limits.k_max)
        out = []
        for i in range(len(self.model.segments)):
            values = self.runtime.schedule.stiffness(i)
            axes = [
                a
                for a, v, lo, hi in zip(AXES6, values, low, high, strict=True)
                if not lo <= v <= hi
            ]
            if axes:
                out.append(
                    f"segment {i}: learned stiffness on {', '.join(axes)} outside the clamps "
                    f"({', '.join(f'{v:g}' for v in values)}): clamped"
                )
        return out

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.configure_from_parameters()
        except (UserFacingError, OSError) as error:
            self.get_logger().error(f"configure failed: {error}")
            self.configure_error = str(error)
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        with self._lock:
            self.active = True
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.send_safe("deactivated")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.drop_configuration()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.send_safe("shut down")
        self.drop_configuration()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.send_safe("error")
        return TransitionCallbackReturn.SUCCESS

    def drop_configuration(self) -> None:
        with self._lock:
            for subscription in getattr(self, "subscriptions_made", []):
                self.destroy_subscription(subscription)
            self.subscriptions_made = []
            for publisher in (p for pair in self.target_pubs for p in pair if p is not None):
                self.destroy_publisher(publisher)
            self.target_pubs = []
            if getattr(self, "update_timer", None) is not None:
                self.destroy_timer(self.update_timer)
                self.update_timer = None
            if self.bridge is not None:
                self.link.destroy_client(self.bridge.client)
                self.bridge = None
            self.runtime = None

    def send_safe(self, why: str) -> None:
        """The safe stiffness at once on the topic and to the robot controller (waited for);
        then no more setpoints until activated again."""
        with self._lock:
            self.active = False
            if self.runtime is None:
                return
            safe = self.runtime.guard.jump_to_safe(time.monotonic())
            status = self.runtime.update(time.monotonic())
            status.setpoint.stiffness = safe
            status.setpoint.wrench = np.zeros(6)  # safe targets: no force, hold where it is
            if self.runtime.ee is not None:
                status.setpoint.target_position = self.runtime.ee[1].copy()
                status.setpoint.target_orientation = self.runtime.ee[2].copy()
            self.last_status = status
            self.stiffness_pub.publish(self.message(status))
            self.publish_targets(status)
            bridge = self.bridge
        problem = None
        if bridge is not None:
            problem = bridge.send_and_wait(safe, SAFE_WAIT_S)
        if problem is not None:
            self.get_logger().error(f"{why}: the safe stiffness may not have arrived: {problem}")
        else:
            self.get_logger().info(f"{why}: the safe stiffness sent")

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            if self.runtime is None:
                response.success, response.message = False, "not configured"
                return response
            self.runtime.reset()
        response.success, response.message = True, "progress reset to the beginning"
        self.get_logger().info(response.message)
        return response

    # --- inputs ---------------------------------------------------------------------

    def on_end_effector(self, raw: bytes) -> None:
        now = time.monotonic()
        self.last_input_wall = now
        pose = self.decode_pose(raw)
        if pose is None:  # bytes that are not a pose message: counted in /diagnostics
            self.undecodable_poses += 1
            return
        stamp = pose.sec + 1e-9 * pose.nanosec if pose.sec or pose.nanosec else None
        self._guarded(
            "on_end_effector", now, np.array(pose.position), np.array(pose.orientation), stamp
        )

    def on_object(self, name: str, raw: bytes) -> None:
        pose = self.decode_pose(raw)
        if pose is None:
            self.undecodable_poses += 1
            return
        now = time.monotonic()
        self._guarded("on_object", name, now, np.array(pose.position), np.array(pose.orientation))

    def on_wrench(self, msg: WrenchStamped) -> None:
        now = time.monotonic()
        expected, decided = self.vote.frame(now, msg.header.frame_id)
        if self.vote.note:
            self.get_logger().info(self.vote.note)
            self.vote.note = ""
        if not decided and msg.header.frame_id != expected:
            self.wrench_voting += 1  # a tie, or not the leading frame while voting
            return
        if msg.header.frame_id != expected:
            self.wrench_foreign_frame += 1
            self.get_logger().warning(
                f"dropping a wrench in frame '{msg.header.frame_id}' (expected '{expected}')",
                throttle_duration_sec=5.0,
            )
            return
        f, t = msg.wrench.force, msg.wrench.torque
        fresh = self._guarded("on_wrench", now, np.array([f.x, f.y, f.z, t.x, t.y, t.z]))
        if fresh and (self.last_update is None or now - self.last_update >= 0.95 * self.period):
            self.update(now)

    def on_tactile(self, msg: Float32MultiArray) -> None:
        self._guarded("on_tactile", time.monotonic())

    def on_timer(self) -> None:
        now = time.monotonic()
        if self.last_update is None or now - self.last_update >= 1.5 * self.period:
            self.update(now)

    def _guarded(self, method: str, *args: Any) -> Any:
        try:
            with self._lock:
                if self.runtime is None:
                    return None
                return getattr(self.runtime, method)(*args)
        except Exception as error:  # one bad message must never stop the node
            self.callback_errors += 1
            self.get_logger().error(f"dropped a message: {error!r}", throttle_duration_sec=5.0)
            return None

    # --- output ---------------------------------------------------------------------

    def update(self, _arrival: float) -> None:
        start = time.perf_counter()
        with self._lock:
            if self.runtime is None or not self.active:
                return
            now, stamp = self.clocks()
            try:
                status = self.runtime.update(now)
            except Exception as error:
                self.callback_errors += 1
                self.get_logger().error(f"update failed: {error!r}", throttle_duration_sec=5.0)
                return
            self.last_update = now
            self.last_status = status
            if status.setpoint.fault is not None:
                self.last_fault = status.setpoint.fault
            self.stiffness_pub.publish(self.message(status, stamp))
            self.publish_targets(status, stamp)
            self.update_ms.append((time.perf_counter() - start) * 1e3)
            if self.bridge is not None:
                self.bridge.push(status.setpoint.stiffness)

    def clocks(self) -> tuple[float, Any]:
        """The steady time (the ramps') and the node's clock (the stamp) read together: again
        when another thread came between the two (a loaded machine), so that the stamps'
        intervals are the ramps' to within 0.5 ms."""
        for _ in range(5):
            before = time.monotonic()
            stamp = self.get_clock().now().to_msg()
            after = time.monotonic()
            if after - before < 5e-4:
                break
        return after, stamp

    def compliance_frame_id(self) -> str:
        frame = self.config["compliance_frame"]
        if frame == END_EFFECTOR:
            return str(self.scene.end_effector)
        return self.config["world_frame"] if frame == WORLD else frame

    def message(self, status: RuntimeStatus, stamp: Any = None) -> CartesianStiffness:
        """The guarded setpoint, stamped with the node's clock (/clock with use_sim_time) when
        it was computed."""
        setpoint = status.setpoint
        msg = CartesianStiffness()
        msg.header.stamp = self.get_clock().now().to_msg() if stamp is None else stamp
        msg.header.frame_id = self.compliance_frame_id()
        msg.stiffness = [float(v) for v in setpoint.stiffness]
        msg.damping_ratio = float(self.model.damping_ratio)
        msg.reference_object = setpoint.segment.reference
        msg.axis_mode = [
            CartesianStiffness.MODE_FORCE
            if setpoint.segment.modes[a] == "force"
            else CartesianStiffness.MODE_POSITION
            for a in AXES6
        ]
        msg.segment_index = setpoint.segment_index
        return msg

    def publish_targets(self, status: RuntimeStatus, stamp: Any = None) -> None:
        """The guarded target wrench (compliance frame) and target pose (world_frame); no pose
        before the first end-effector pose."""
        setpoint = status.setpoint
        stamp = self.get_clock().now().to_msg() if stamp is None else stamp
        wrench = WrenchStamped()
        wrench.header.stamp, wrench.header.frame_id = stamp, self.compliance_frame_id()
        f, t = (float(v) for v in setpoint.wrench[:3]), (float(v) for v in setpoint.wrench[3:])
        force, torque = wrench.wrench.force, wrench.wrench.torque
        force.x, force.y, force.z = f
        torque.x, torque.y, torque.z = t
        pose = None
        if setpoint.target_position is not None and setpoint.target_orientation is not None:
            pose = PoseStamped()
            pose.header.stamp, pose.header.frame_id = stamp, self.config["world_frame"]
            p, q = pose.pose.position, pose.pose.orientation
            p.x, p.y, p.z = (float(v) for v in setpoint.target_position)
            q.x, q.y, q.z, q.w = (float(v) for v in setpoint.target_orientation)
        for wrench_pub, pose_pub in self.target_pubs:
            if wrench_pub is not None:
                wrench_pub.publish(wrench)
            if pose_pub is not None and pose is not None:
                pose_pub.publish(pose)

    def publish_diagnostics(self) -> None:
        with self._lock:
            report = self.diagnostics()
        array = DiagnosticArray(status=[report])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)

    def diagnostics(self) -> DiagnosticStatus:
        return controller_diagnostics(self)


def main(argv: Sequence[str] | None = None) -> int:
    """Spin until Ctrl-C / SIGTERM; then the safe stiffness (waited for), then exit. A
    configuration error is one line on stderr and exit code 2."""
    try:
        rclpy.init(
            args=list(sys.argv if argv is None else argv),
            signal_handler_options=SignalHandlerOptions.NO,
        )
    except Exception as error:  # rclpy raises RCLError for unparsable --ros-args
        print(f"{NODE_NAME}: error: {str(error).splitlines()[0]}", file=sys.stderr)
        return 2
    stop = threading.Event()
    previous = {
        sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)
    }
    node = None
    executor = SingleThreadedExecutor()
    link_executor = SingleThreadedExecutor()
    spinners: list[threading.Thread] = []
    try:
        node = ControllerNode()
        executor.add_node(node)
        link_executor.add_node(node.link)
        for spinning in (executor, link_executor):
            spinners.append(threading.Thread(target=spinning.spin, daemon=True))
            spinners[-1].start()
        if node.config["autostart"]:
            if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                print(f"{NODE_NAME}: error: {node.configure_error}", file=sys.stderr)
                return 2
            node.trigger_activate()
        while not stop.wait(0.2):
            pass
        node.trigger_shutdown()
    except (UserFacingError, OSError) as error:
        print(f"{NODE_NAME}: error: {error}", file=sys.stderr)
        return 2
    finally:
        executor.shutdown(timeout_sec=2.0)
        link_executor.shutdown(timeout_sec=2.0)
        for spinner in spinners:
            spinner.join(timeout=2.0)
        if node is not None:
            node.link.destroy_node()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


if __name__ == "__main__":
    sys.exit(main())
