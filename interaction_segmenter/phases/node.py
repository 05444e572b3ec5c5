"""Live interaction node: mocap poses in, interaction phases and constraints out.

Subscribes to one geometry_msgs/PoseStamped (or, with the scene's `pose_type`,
TransformStamped or header-less Pose) topic per scene body, or to the scene's `tf_topic`
(sensor-data QoS by default), assembles frames on the scene clock
(`common.frames.FrameAssembler`: a body without a sample in a frame is a missing sample),
runs the streaming interaction pipeline (`phases.tracker.InteractionTracker`: CRF per
finger-object and object-object pair, finger vote per hand, constraints) and publishes, per
frame:

* `interaction_phases` (InteractionPhaseArray): finger-object and object-object pairs;
* `hand_phases` (InteractionPhaseArray): hand-object pairs, from the finger vote;
* `constraints` (ConstraintArray, transient-local: a late subscriber gets the current
  assembly) whenever a constraint is established or its estimate changes;
* `/tf_static` (tf2_msgs/TFMessage, transient-local, the tf_static convention: one message
  with every current constraint, re-sent with each `constraints` message): each constraint
  as the frame PARENT/constraint/CHILD in the parent's frame (`phases.visualization`);
* with `publish_tf` / `publish_markers` (off by default: a mocap driver often publishes tf
  itself): world -> body on `/tf` per frame, parent `world_frame`, and a frame-locked marker
  per body on `body_markers` once a second (`phases.live_visuals`), for RViz and Foxglove;
* `/diagnostics` (DiagnosticArray) every `diagnostics_period` seconds: samples sent (from the
  publishers' sequence numbers), received, accepted, and lost by cause (in transport, invalid,
  out of order, outlier stamp, foreign frame, undecodable) per body; frames computed and shed;
  in-node and sample-to-publication latency; ERROR with the reason when less than 99 % of the
  samples sent were accepted or of the frames were computed (`common.health`).

Falling behind (a stalled callback, a busy machine) is not a time jump: the stamp gate allows
the stamps to advance as far as the receive clock did (`common.stamps.StampGate`). The node
sheds load in two stated ways: its best-effort input queue keeps each body's newest samples
(sensor-data QoS, KEEP_LAST) and the publishers' sequence numbers count what it lost; and
frames due more than `max_backlog` behind the newest sample are not computed
(`common.frame_stream`, counted in frames_shed), so the node resumes at the present.

The node is thin: all decisions are in the pure modules of phases/, and the messages come
from the same encoders that `analyze` uses for results.mcap, so a live run and an offline run
of the same bag agree. A bad message is dropped and counted; it never stops the node.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from interaction_segmenter_msgs.msg import (
    ConstraintArray,
    InteractionPhaseArray,
    PhaseTransition,
)
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from interaction_segmenter.common.frame_stream import Frame, FrameAssembler
from interaction_segmenter.common.health import (
    HealthThresholds,
    InputCounts,
    PeriodCounts,
    StreamHealth,
    assess,
)
from interaction_segmenter.common.params import ParameterError
from interaction_segmenter.common.stamps import NS_PER_S
from interaction_segmenter.io.cdr import DecodedPose
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases.constraint_messages import constraint_array_bytes
from interaction_segmenter.phases.constraint_timeline import PublicationSchedule
from interaction_segmenter.phases.frame_outputs import PhaseOutputs
from interaction_segmenter.phases.live_visuals import LiveVisuals
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.model_file import default_model_path
from interaction_segmenter.phases.settings import (
    NODE_NAME,
    PARAMETERS,
    frame_clock,
    prepare_model,
)
from interaction_segmenter.phases.tracker import InteractionTracker
from interaction_segmenter.phases.visualization import constraint_tf_bytes
from interaction_segmenter.ros.node_main import run_node
from interaction_segmenter.ros.parameters import accept_live_changes, declare_all
from interaction_segmenter.ros.pose_input import (
    pose_decoder,
    pose_message_class,
    pose_of_message,
)

LEVELS = {
    "OK": DiagnosticStatus.OK,
    "WARN": DiagnosticStatus.WARN,
    "ERROR": DiagnosticStatus.ERROR,
    "STALE": DiagnosticStatus.STALE,
}
LATENCY_WINDOW = 4096  # frames kept for the latency percentiles in /diagnostics
TIME_JUMP_BACK_S = 1.0  # a jump back of the ROS clock this large resets the node


class InteractionNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.config = declare_all(self, PARAMETERS)
        scene_file = self.config["scene_file"]
        if not scene_file:
            raise ParameterError(
                f"{NODE_NAME}: scene_file is required: the scene YAML of the recording, e.g. "
                "-p scene_file:=bags/assembly_demo.scene.yaml (interaction-segmenter run "
                "--scene S.yaml sets it)"
            )
        model_file = self.config["model_file"] or str(default_model_path())
        self.scene = load_scene(scene_file)
        model = prepare_model(Path(model_file), self.config)
        self.bodies = self.scene.bodies
        self.tracker = InteractionTracker(self.scene, model)
        clock = frame_clock(self.scene, self.config)
        try:
            self.assembler = FrameAssembler(
                self.bodies,
                clock,
                max_stamp_jump_s=self.config["max_stamp_jump"],
                max_backlog_s=self.config["max_backlog"],
            )
        except ValueError as error:
            raise ParameterError(f"{NODE_NAME}: {error}") from error
        self.inputs = InputCounts(len(self.bodies))

        self.segment = 0  # the assembler's segment the tracker is on (a stamp jump: new one)
        self.health_limits = HealthThresholds(input_timeout_s=self.config["input_timeout"])
        self.last_arrival: list[float | None] = [None] * len(self.bodies)
        self._reported = PeriodCounts()  # totals at the previous report
        self.outputs = PhaseOutputs(self.tracker)
        self.constraint_schedule = PublicationSchedule(self.config["constraint_period"])

        # None: the first pose decides (expected_frame_id ""); Pose input has no frame at all.
        self.expected_frame_id: str | None = self.config["expected_frame_id"] or None
        self.foreign_frame = [0] * len(self.bodies)
        self.undecodable = [0] * len(self.bodies)
        self.callback_errors = 0
        self.latencies_ms: deque[float] = deque(maxlen=LATENCY_WINDOW)
        # From the publisher's send time (DDS source timestamp) to the frame's publication.
        self.sample_to_publication_ms: deque[float] = deque(maxlen=LATENCY_WINDOW)
        self.processing_ms: deque[float] = deque(maxlen=LATENCY_WINDOW)
        self.callback_ms: deque[float] = deque(maxlen=LATENCY_WINDOW)  # whole pose callbacks
        self.started = time.monotonic()

        self.phase_pub = self.create_publisher(InteractionPhaseArray, "interaction_phases", 10)
        self.hand_pub = self.create_publisher(InteractionPhaseArray, "hand_phases", 10)
        # The online states (no smoothing lag) and the transition events at both speeds.
        self.filtered_pub = self.create_publisher(
            InteractionPhaseArray, "interaction_phases_filtered", 10
        )
        self.filtered_hand_pub = self.create_publisher(
            InteractionPhaseArray, "hand_phases_filtered", 10
        )
        self.transition_pub = self.create_publisher(
            PhaseTransition,
            "phase_transitions",
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
        )
        latched = QoSProfile(
            depth=1,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.constraint_pub = self.create_publisher(ConstraintArray, "constraints", latched)
        # Absolute: tf listeners read /tf_static whatever the node's namespace.
        self.tf_static_pub = self.create_publisher(TFMessage, "/tf_static", latched)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # For RViz / Foxglove without a driver's tf: world -> body and a shape per body.
        self.visuals = LiveVisuals(self.scene, self.config["world_frame"])
        self.tf_pub = (
            self.create_publisher(TFMessage, "/tf", 100) if self.config["publish_tf"] else None
        )
        self.marker_pub = (
            self.create_publisher(MarkerArray, "body_markers", 1)
            if self.config["publish_markers"]
            else None
        )
        self.markers_due = -math.inf  # frame time of the next marker message

        self.model_file = Path(model_file)
        self.create_service(Trigger, "~/reset", self._on_reset_request)
        accept_live_changes(self, PARAMETERS, self._apply_live_changes)

        input_qos = self._input_qos(self.config["reliability"], self.config["reliable_queue_depth"])
        # Raw subscriptions: the poses are decoded straight from their CDR bytes (io.cdr), which
        # costs a fraction of building a Python message object for each of thousands per second.
        self.body_index = {body: index for index, body in enumerate(self.bodies)}
        self.pose_subscriptions: list[tuple[int, Any]] = []  # (body index, subscription)
        self.ignored_tf_frames = 0
        if self.scene.tf_topic:
            # One TFMessage topic carries every body (as the offline reader reads it). A
            # callback of two arguments gets the message info (sequence numbers) too.
            self.create_subscription(
                TFMessage,
                self.scene.tf_topic,
                self.on_tf,  # type: ignore[arg-type]
                input_qos,
                event_callbacks=self._input_events(),
            )
        else:
            self.decode_pose = pose_decoder(self.scene, lambda: self.get_clock().now().nanoseconds)
            for index, body in enumerate(self.bodies):
                subscription = self.create_subscription(
                    pose_message_class(self.scene),
                    self.scene.topic_of(body),
                    partial(self.on_pose, index),
                    input_qos,
                    raw=True,
                    event_callbacks=self._input_events(),
                )
                self.pose_subscriptions.append((index, subscription))
        if self.scene.pose_type == "Pose":
            self.get_logger().info(
                "geometry_msgs/Pose has no header: samples are stamped when they arrive, on the "
                "node's clock, and no frame is checked"
            )
        # Wall clock, not /clock: a replay that stops or dies must still be reported.
        self.create_timer(
            self.config["diagnostics_period"],
            self.publish_diagnostics,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        # A jump back of the ROS clock (a looped replay, a restarted recording with
        # use_sim_time) would make every later sample look out of order: start afresh then.
        self.reset_pending = False
        self.resets = 0
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(seconds=-TIME_JUMP_BACK_S)),
            post_callback=self._on_time_jump,
        )
        self.get_logger().info(
            f"tracking {len(self.bodies)} bodies ({len(self.tracker.layout.names)} pairs, "
            f"{len(self.tracker.layout.hand_pairs)} hand pairs) at {self.scene.rate_hz:g} Hz "
            f"from {self.scene.tf_topic or self.scene.topic_of('{body}')}; scene {scene_file}, "
            f"model {model_file}"
        )

    def _input_events(self) -> SubscriptionEventCallbacks:
        """The QoS event handlers of an input subscription. Each one is a waitable that the
        executor polls for every message: at 32 bodies rclpy's default handler cost some 15 %
        of a core (live benchmark: 88 % of a core with it, 73 % without). A best-effort,
        volatile subscription accepts every publisher's QoS, so its incompatible-QoS event
        cannot happen and it gets none; a reliable one keeps rclpy's warning about best-effort
        publishers. (rclpy's other default, the incompatible-type event, is not raised by
        rmw_fastrtps here: a String publisher on a pose topic gave no warning either way.)"""
        return SubscriptionEventCallbacks(
            use_default_callbacks=self.config["reliability"] != "best_effort"
        )

    @staticmethod
    def _input_qos(reliability: str, depth: int) -> QoSProfile:
        if reliability == "best_effort":
            return qos_profile_sensor_data
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)

    # --- input ----------------------------------------------------------------------

    @contextmanager
    def _input_callback(self, what: Callable[[], str]) -> Iterator[float]:
        """Around every input callback: yields the arrival time; an exception is counted and
        logged (throttled), never raised (one bad message must never stop the node); the
        callback's duration goes to the diagnostics."""
        arrival = time.perf_counter()
        try:
            yield arrival
        except Exception as error:
            self._callback_failed(what(), error)
        finally:
            self.callback_ms.append((time.perf_counter() - arrival) * 1e3)

    def _callback_failed(self, what: str, error: Exception) -> None:
        self.callback_errors += 1
        self.get_logger().error(f"dropped {what}: {error!r}"[:300], throttle_duration_sec=5.0)

    @staticmethod
    def _sent_s(info: dict[str, Any]) -> float:
        """The stamp gate's clock for a sample (s): when its publisher sent it (DDS source
        timestamp), which no backlog of this node can delay. Neither DDS's reception time
        nor the time the node took the sample will do: on a loaded machine both lag for
        samples from before a stall (measured after a 3 s stall: stamps 2.8 s ahead, reception
        times 0.64 s; take times 0.005 s). Without a source timestamp: now."""
        source = info.get("source_timestamp") or 0
        return source * 1e-9 if source else time.time()

    def on_pose(self, body_index: int, raw: bytes, info: dict[str, Any]) -> None:
        """The executor hands over one pose message; every other one already waiting in the
        input queues is taken with it, straight from the subscriptions, and all are handled
        in the order DDS received them. One executor round per wake-up instead of one per
        message: rclpy's take and dispatch cost 0.45-0.55 ms per message on the loaded
        2-core machine, a direct take 0.018 ms (docs/replay_and_run.md, input path)."""
        batch = [(info.get("received_timestamp") or 0, 0, body_index, raw, info)]
        for index, subscription in self.pose_subscriptions:
            try:
                with subscription.handle:
                    while True:
                        taken = subscription.handle.take_message(subscription.msg_type, True)
                        if taken is None:
                            break
                        received = taken[1].get("received_timestamp") or 0
                        batch.append((received, len(batch), index, taken[0], taken[1]))
            except InvalidHandle:  # the node is being destroyed
                return
        batch.sort(key=lambda item: (item[0], item[1]))
        for _, _, index, message, message_info in batch:
            self.on_one_pose(index, message, message_info)

    def on_one_pose(self, body_index: int, raw: bytes, info: dict[str, Any]) -> None:
        # `_input_callback`'s guard written out: this runs for every sample (7 680 a second
        # at 32 bodies and 240 Hz), where a context manager's generator costs a few percent of
        # a core.
        arrival = time.perf_counter()
        try:
            self.last_arrival[body_index] = time.monotonic()
            self.inputs.received(body_index, info.get("publication_sequence_number"))
            pose = self.decode_pose(raw)
            if pose is None:  # bytes that are not a pose message: a counted drop
                self.undecodable[body_index] += 1
                return
            self.on_sample(body_index, pose, arrival, info)
        except Exception as error:
            self._callback_failed(f"a pose of {self.bodies[body_index]}", error)
        finally:
            self.callback_ms.append((time.perf_counter() - arrival) * 1e3)

    def on_tf(self, message: Any, info: dict[str, Any]) -> None:
        """`tf2_msgs/TFMessage` input (scene `tf_topic`): each transform whose child frame is a
        scene body is one pose sample of it (a leading / is ignored, as offline)."""
        with self._input_callback(lambda: "a TF message") as arrival:
            samples = 0
            for transform in message.transforms:
                index = self.body_index.get(transform.child_frame_id.lstrip("/"))
                if index is None:
                    self.ignored_tf_frames += 1
                    continue
                samples += 1
                self.last_arrival[index] = time.monotonic()
                self.on_sample(index, pose_of_message(transform), arrival, info)
            self.inputs.received_bundle(samples, info.get("publication_sequence_number"))

    def on_sample(
        self, body_index: int, pose: DecodedPose, arrival: float, info: dict[str, Any]
    ) -> None:
        """One decoded pose sample of a body, from any input: checked, gated, framed."""
        if not self._frame_id_ok(body_index, pose.frame_id):
            return
        if self.reset_pending:
            self.reset()
        if self.config["stamp_source"] == "header":
            if pose.nanosec >= NS_PER_S:  # not a valid builtin_interfaces/Time: as the reader
                self.assembler.stats.dropped_invalid[body_index] += 1
                return
            # `stamp_seconds` on Python numbers (the same IEEE operations), without numpy's
            # per-call cost on a single sample.
            stamp_s = float(pose.sec) + float(pose.nanosec) * 1e-9
        else:
            stamp_s = self.get_clock().now().nanoseconds * 1e-9
        frames = self.assembler.push(
            body_index, stamp_s, pose.position, pose.orientation, self._sent_s(info)
        )
        for frame in frames:
            if frame.segment != self.segment:
                self.segment = frame.segment
                self.restart_tracker(
                    f"the header stamps jumped {self.assembler.last_jump_note} (frames from "
                    f"{frame.time:.3f} s)"
                )
            self.process(frame, arrival, info.get("source_timestamp") or 0)

    def _frame_id_ok(self, body_index: int, frame_id: str) -> bool:
        if self.expected_frame_id is None:
            self.expected_frame_id = frame_id
            self.get_logger().info(f"poses are expected in frame '{frame_id[:64]}'")
        if frame_id == self.expected_frame_id:
            return True
        self.foreign_frame[body_index] += 1
        shown = frame_id if len(frame_id) <= 64 else f"{frame_id[:64]}... ({len(frame_id)} chars)"
        self.get_logger().warning(
            f"dropping poses of {self.bodies[body_index]} in frame '{shown}' "
            f"(expected '{self.expected_frame_id}')",
            throttle_duration_sec=5.0,
        )
        return False

    def _on_time_jump(self, jump: TimeJump) -> None:
        self.reset_pending = True

    def reset(self) -> None:
        """Forget all frames and phases: the clock jumped back."""
        self.reset_pending = False
        self.assembler.reset()
        self.restart_tracker("time jumped backwards")

    def _on_reset_request(self, _request: Any, response: Any) -> Any:
        """`~/reset` (std_srvs/Trigger): forget every frame, phase and constraint."""
        self.assembler.reset()
        self.restart_tracker("reset requested on ~/reset")
        response.success = True
        response.message = f"phases and constraints reset ({self.resets} resets so far)"
        return response

    def _apply_live_changes(self, changes: dict[str, Any]) -> str:
        config = {**self.config, **changes}
        model = prepare_model(self.model_file, config)  # raises ParameterError on a bad mix
        self.config = config
        self.tracker = InteractionTracker(self.scene, model)
        self.restart_tracker(
            "parameters changed (" + ", ".join(f"{k} = {v!r}" for k, v in changes.items()) + ")"
        )
        return f"now vote_rule = {model.vote_rule}, smoothing lag {model.smoothing_lag_s:g} s"

    def restart_tracker(self, reason: str, model: InteractionModel | None = None) -> None:
        """Phases and constraints start afresh (a new segment of the recording)."""
        self.resets += 1
        self.tracker = InteractionTracker(self.scene, model or self.tracker.model)
        self.outputs = PhaseOutputs(self.tracker)
        self.constraint_schedule = PublicationSchedule(self.config["constraint_period"])
        self.get_logger().warning(f"{reason}: phases and constraints reset")

    # --- per frame ------------------------------------------------------------------

    def process(self, frame: Frame, arrival: float, source_ns: int = 0) -> None:
        start = time.perf_counter()
        result = self.tracker.update(frame.positions, frame.quaternions, frame.valid, frame.time)
        online = self.outputs.filtered(frame, result)
        self.filtered_pub.publish(online.pairs)
        self.filtered_hand_pub.publish(online.hands)
        for event in self.outputs.transition_messages(result):
            self.transition_pub.publish(event)
        messages = self.outputs.after_update(frame, result)
        if messages is not None:
            self.phase_pub.publish(messages.pairs)
            self.hand_pub.publish(messages.hands)
        # New constraints go out at once; running estimates at most every constraint_period.
        if self.constraint_schedule.due(
            frame.time, bool(result.constraints_established), bool(result.constraints_updated)
        ):
            self.publish_constraints(frame.time)
        done = time.perf_counter()
        self.processing_ms.append((done - start) * 1e3)
        self.latencies_ms.append((done - arrival) * 1e3)
        if source_ns:
            self.sample_to_publication_ms.append((time.time_ns() - source_ns) * 1e-6)
        self.publish_visuals(frame)

    def publish_visuals(self, frame: Frame) -> None:
        if self.tf_pub is not None:
            tf = self.visuals.tf_bytes(frame.time, frame.positions, frame.quaternions, frame.valid)
            if tf is not None:
                self.tf_pub.publish(tf)
        if self.marker_pub is not None and frame.time >= self.markers_due:
            self.marker_pub.publish(self.visuals.marker_bytes(frame.time))
            self.markers_due = frame.time + 1.0

    def publish_constraints(self, stamp: float) -> None:
        constraints = self.tracker.current_constraints()
        self.constraint_pub.publish(
            constraint_array_bytes(constraints, self.tracker.assembly_order(), stamp)
        )
        self.tf_static_pub.publish(constraint_tf_bytes(constraints, stamp))

    # --- health ---------------------------------------------------------------------

    def publish_diagnostics(self) -> None:
        stats = self.assembler.stats
        now = time.monotonic()
        dropped_per_body = [
            stats.dropped_invalid[i]
            + stats.dropped_out_of_order[i]
            + stats.dropped_outlier[i]
            + self.foreign_frame[i]
            + self.undecodable[i]
            for i in range(len(self.bodies))
        ]
        accepted = sum(stats.accepted)
        lost = self.inputs.lost_samples()
        values: dict[str, float] = {
            "frames": stats.frames_emitted,
            "frames_shed": stats.frames_shed,
            "frames_emitted_by_skew": stats.frames_by_skew,
            "samples_sent": self.inputs.received_samples() + lost,
            "samples_received": self.inputs.received_samples(),
            "samples_lost_in_transport": lost,
            "samples_accepted": accepted,
            "tf_frames_ignored": self.ignored_tf_frames,
            "samples_invalid": sum(stats.dropped_invalid),
            "samples_out_of_order": sum(stats.dropped_out_of_order),
            "samples_outlier_stamp": sum(stats.dropped_outlier),
            "samples_late": sum(stats.late),
            "samples_foreign_frame": sum(self.foreign_frame),
            "samples_undecodable": sum(self.undecodable),
            "callback_errors": self.callback_errors,
            "time_jumps": stats.time_jumps,
            "resets_on_time_jump": self.resets,
        }
        values.update(_percentiles("processing_ms", self.processing_ms))
        values.update(_percentiles("latency_ms", self.latencies_ms))
        values.update(_percentiles("callback_ms", self.callback_ms))
        values.update(_percentiles("sample_to_publication_ms", self.sample_to_publication_ms))
        totals = PeriodCounts(
            samples=accepted + sum(dropped_per_body) + self.callback_errors,
            dropped=sum(dropped_per_body) + self.callback_errors,
            lost=lost,
            frames=stats.frames_emitted,
            frames_shed=stats.frames_shed,
            frames_by_skew=stats.frames_by_skew,
            time_jumps=stats.time_jumps + self.resets,
        )
        last = self._reported
        period = PeriodCounts(
            samples=totals.samples - last.samples,
            dropped=totals.dropped - last.dropped,
            lost=totals.lost - last.lost,
            frames=totals.frames - last.frames,
            frames_shed=totals.frames_shed - last.frames_shed,
            frames_by_skew=totals.frames_by_skew - last.frames_by_skew,
            time_jumps=totals.time_jumps - last.time_jumps,
            latency_p99_ms=values.get("latency_ms_p99"),
        )
        self._reported = totals
        streams = [
            StreamHealth(
                body,
                stats.accepted[i] + dropped_per_body[i],
                None if arrived is None else now - arrived,
            )
            for i, (body, arrived) in enumerate(zip(self.bodies, self.last_arrival, strict=True))
        ]
        level, message = assess(streams, period, self.health_limits)
        never_seen = [b for i, b in enumerate(self.bodies) if stats.accepted[i] == 0]
        status = DiagnosticStatus(
            name=f"{self.get_fully_qualified_name()}: input",
            hardware_id="mocap",
            level=LEVELS[level],
            message=message,
            values=[KeyValue(key=k, value=_format(v)) for k, v in values.items()]
            + [KeyValue(key="bodies_never_seen", value=",".join(never_seen))]
            + [
                KeyValue(
                    key=f"body/{body}",
                    value=f"accepted={stats.accepted[i]} invalid={stats.dropped_invalid[i]} "
                    f"out_of_order={stats.dropped_out_of_order[i]} "
                    f"outlier_stamp={stats.dropped_outlier[i]} late={stats.late[i]} "
                    f"foreign_frame={self.foreign_frame[i]} "
                    f"undecodable={self.undecodable[i]} "
                    f"lost_in_transport={self.inputs.lost[i]} silent_s="
                    + ("never" if stream.silent_s is None else f"{stream.silent_s:.2f}"),
                )
                for i, (body, stream) in enumerate(zip(self.bodies, streams, strict=True))
            ],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)


def _percentiles(name: str, samples: Sequence[float]) -> dict[str, float]:
    if not samples:
        return {}
    values = np.asarray(samples)
    return {
        f"{name}_mean": float(values.mean()),
        f"{name}_p50": float(np.percentile(values, 50)),
        f"{name}_p99": float(np.percentile(values, 99)),
        f"{name}_max": float(values.max()),
    }


def _format(value: float | int) -> str:
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def main(argv: Sequence[str] | None = None) -> int:
    return run_node(InteractionNode, NODE_NAME, argv)


if __name__ == "__main__":
    sys.exit(main())
