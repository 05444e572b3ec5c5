"""Live action node: glove JointState + hand/object poses in, CLM action segments out.

Subscribes (sensor-data QoS by default) to the scene's ``joint_state_topic`` and to the
PoseStamped topic of the glove body and of every object; computes the features of each glove
frame ``max_gap`` after its stamp (`actions.features.FeatureStream`, the same rows as the
offline `segment`), runs the CLM on the last ``window_frames`` frames every ``update_every``
new frames (`actions.clm.StreamingSegmenter`, warm-started) and publishes:

* ``action_segments`` (ActionSegmentArray): the segments of the window in time order, the last
  one open (still growing), each with its layer, label and confidence; frame indices count
  from the first glove frame the node saw;
* ``/diagnostics`` every ``diagnostics_period`` s: frames, drops, CLM update time (mean, p99).

After ``idle_flush`` s without glove messages the waiting frames are segmented too (the end of
a recording). A jump back of the clock (a looped replay) starts afresh. The inputs pass the
bag reader's gates (`actions.glove_input`: a stamp gate for the glove, one for the poses, and
the glove layout decided by a vote over the first second), so one bad stamp or a changed joint
count never stops the output and live and offline use the same samples. A bad message is
dropped and counted by cause; it never stops the node. Every message received is accounted
for in /diagnostics: ``received_glove`` + ``received_poses`` = ``samples_accepted`` + the
``dropped_*`` causes + ``held`` (by the gates, not yet decided) + ``callback_errors``.
"""

from __future__ import annotations

import sys
import time
from collections import Counter, deque
from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from interaction_segmenter_msgs.msg import ActionSegment, ActionSegmentArray
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState

from interaction_segmenter.actions.clm import Segmentation, StreamingSegmenter
from interaction_segmenter.actions.features import ActionFeatures
from interaction_segmenter.actions.files import load_model
from interaction_segmenter.actions.glove_input import GloveInput
from interaction_segmenter.actions.recording import glove_bodies
from interaction_segmenter.actions.settings import NODE_NAME, PARAMETERS
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.stamps import NS_PER_S, stamp_seconds
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.ros.node_main import run_node
from interaction_segmenter.ros.parameters import declare_all
from interaction_segmenter.ros.pose_input import pose_decoder, pose_message_class

WINDOW = 4096  # update times kept for the percentiles in /diagnostics


class ActionNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.config = declare_all(self, PARAMETERS)
        if not self.config["scene_file"]:
            raise UserFacingError(f"{NODE_NAME}: parameter scene_file is required")
        self.scene = load_scene(self.config["scene_file"])
        self.bodies = glove_bodies(self.scene)
        model_file = self.config["model_file"] or str(paths.config_path("default_clm_model.json"))
        self.model = load_model(model_file)
        self.received: Counter[str] = Counter()  # "glove", "poses"
        # Counts of the inputs before the last reset, and drops before the inputs' gates.
        self.carried: Counter[str] = Counter()
        self.callback_errors = 0
        self.updates_ms: deque[float] = deque(maxlen=WINDOW)
        self.frames = 0
        self.resets = 0
        self.reset_pending = False
        self.last_glove_wall = time.monotonic()
        self.flushed = True
        self.reset()

        self.segments_pub = self.create_publisher(ActionSegmentArray, "action_segments", 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        qos = (
            qos_profile_sensor_data
            if self.config["reliability"] == "best_effort"
            else QoSProfile(
                depth=self.config["reliable_queue_depth"], reliability=ReliabilityPolicy.RELIABLE
            )
        )
        self.create_subscription(JointState, self.bodies.joint_state_topic, self.on_glove, qos)
        self.decode_pose = pose_decoder(self.scene, lambda: self.get_clock().now().nanoseconds)
        for index, body in enumerate([self.bodies.hand, *self.bodies.objects]):
            self.create_subscription(
                pose_message_class(self.scene),
                self.scene.topic_of(body),
                partial(self.on_pose, index),
                qos,
                raw=True,
            )
        # Steady clock, not /clock: a replay that stops or dies must still be reported, and
        # flushed (idle_flush counts wall seconds).
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.config["diagnostics_period"], self.publish_diagnostics, clock=steady)
        if self.config["idle_flush"] > 0:
            self.create_timer(
                min(0.25, self.config["idle_flush"]), self.flush_if_idle, clock=steady
            )
        self._jump = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(seconds=-1.0)),
            post_callback=self._on_time_jump,
        )
        self.get_logger().info(
            f"segmenting {self.bodies.joint_state_topic} with {self.bodies.hand} and "
            f"{', '.join(self.bodies.objects)}; window {self.config['window_frames']} frames "
            f"every {self.config['update_every']}; model {model_file}"
        )

    def reset(self) -> None:
        previous: GloveInput | None = getattr(self, "inputs", None)
        if previous is not None:  # the counts so far stay; what the gates held is given up
            self.carried.update(previous.counts())
            self.carried["dropped_on_reset"] += previous.held
        self.inputs = GloveInput(self.bodies.objects, self.config["max_gap"])
        self.restart_segmenter()

    def restart_segmenter(self) -> None:
        self.segmenter = StreamingSegmenter(
            self.model, self.config["window_frames"], self.config["update_every"]
        )

    def _on_time_jump(self, jump: TimeJump) -> None:
        self.reset_pending = True

    def _stamp(self, sec: int, nanosec: int) -> float | None:
        if self.config["stamp_source"] == "receive":
            return self.get_clock().now().nanoseconds * 1e-9
        if nanosec >= NS_PER_S:
            return None
        return float(stamp_seconds(sec, nanosec))

    # --- input ---------------------------------------------------------------------

    def on_glove(self, msg: JointState) -> None:
        self.received["glove"] += 1
        try:
            if self.reset_pending:
                self.reset_pending = False
                self.resets += 1
                self.reset()
            stamp = self._stamp(msg.header.stamp.sec, msg.header.stamp.nanosec)
            if stamp is None:
                self.carried["dropped_bad_stamp"] += 1
                return
            tail = self.inputs.push_glove(stamp, msg.name, np.asarray(msg.position, dtype=float))
            if tail is not None:  # the glove clock jumped: finish the old stream, start afresh
                self.process(tail, force=True)
                self.restart_segmenter()
            self.last_glove_wall = time.monotonic()
            self.flushed = False
            self.process(self.inputs.pop_ready())
        except Exception as error:  # one bad message must never stop the node
            self.callback_errors += 1
            self.get_logger().error(f"dropped a glove message: {error!r}", throttle_duration_sec=5)

    def on_pose(self, body: int, raw: bytes) -> None:
        self.received["poses"] += 1
        try:
            pose = self.decode_pose(raw)
            if pose is None:  # not a pose message
                self.carried["dropped_undecodable"] += 1
                return
            stamp = self._stamp(pose.sec, pose.nanosec)
            if stamp is None:
                self.carried["dropped_bad_stamp"] += 1
                return
            self.inputs.push_pose(body, stamp, np.asarray(pose.position, dtype=float))
        except Exception as error:
            self.callback_errors += 1
            self.get_logger().error(f"dropped a pose: {error!r}", throttle_duration_sec=5)

    def flush_if_idle(self) -> None:
        if self.flushed or time.monotonic() - self.last_glove_wall < self.config["idle_flush"]:
            return
        self.flushed = True
        self.process(self.inputs.flush(), force=True)

    # --- CLM ----------------------------------------------------------------------

    def process(self, block: ActionFeatures, force: bool = False) -> None:
        self.frames += block.n_frames
        start = time.perf_counter()
        result = self.segmenter.push(block)
        if result is None and force:
            result = self.segmenter.solve_now(final=True)
        if result is None:
            return
        self.updates_ms.append((time.perf_counter() - start) * 1e3)
        self.segments_pub.publish(self.message(result))

    def message(self, segmentation: Segmentation) -> ActionSegmentArray:
        out = ActionSegmentArray()
        out.header.stamp = _time(float(segmentation.times[-1]))
        first = self.segmenter.first_frame
        for s in segmentation.segments:
            segment = ActionSegment()
            segment.header = out.header
            segment.start = _time(float(segmentation.times[s.start]))
            segment.end = _time(float(segmentation.times[s.end]))
            segment.start_frame = first + s.start
            segment.end_frame = first + s.end
            segment.layer = s.layer
            segment.label = s.label
            segment.confidence = float(s.confidence)
            out.segments.append(segment)
        return out

    # --- health -------------------------------------------------------------------

    def publish_diagnostics(self) -> None:
        counts = Counter(self.carried)
        counts.update(self.inputs.counts())
        causes = {k: n for k, n in sorted(counts.items()) if k.startswith("dropped_")}
        dropped = sum(causes.values())
        handed = counts["handed_glove"] + counts["handed_poses"]
        accepted = handed - counts["dropped_out_of_order_or_invalid"]
        values = {
            "frames": str(self.frames),
            "received_glove": str(self.received["glove"]),
            "received_poses": str(self.received["poses"]),
            "samples_accepted": str(accepted),
            "held": str(self.inputs.held),
            "dropped": str(dropped),
            **{cause: str(n) for cause, n in causes.items()},
            "glove_stamp_jumps": str(self.inputs.glove_jumps),
            "pose_stamp_jumps": str(self.inputs.pose_jumps),
            "callback_errors": str(self.callback_errors),
            "resets_on_time_jump": str(self.resets),
        }
        if self.updates_ms:
            times = np.asarray(self.updates_ms)
            values["update_ms_mean"] = f"{times.mean():.3f}"
            values["update_ms_p99"] = f"{np.percentile(times, 99):.3f}"
        problems = dropped + self.callback_errors
        status = DiagnosticStatus(
            name=f"{self.get_fully_qualified_name()}: input",
            hardware_id="glove",
            level=DiagnosticStatus.WARN if problems else DiagnosticStatus.OK,
            message=f"{problems} messages dropped" if problems else "ok",
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)


def _time(seconds: float) -> Any:
    from builtin_interfaces.msg import Time

    ns = round(seconds * 1e9)
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def main(argv: Sequence[str] | None = None) -> int:
    return run_node(ActionNode, NODE_NAME, argv)


if __name__ == "__main__":
    sys.exit(main())
