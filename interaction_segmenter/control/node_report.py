"""controller_node's /diagnostics report: levels, message and the key / value pairs (counts,
segment, progress, stiffness, targets, bridge problems). Without rclpy: the node passes itself."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue


def controller_diagnostics(self: Any) -> DiagnosticStatus:
    status = self.last_status
    runtime = self.runtime
    values: dict[str, str] = {}
    if runtime is not None:
        values.update({k: str(v) for k, v in runtime.all_counts.items()})
    values["callback_errors"] = str(self.callback_errors)
    values["wrench_foreign_frame"] = str(self.wrench_foreign_frame)
    values["wrench_held_while_voting_frame"] = str(self.wrench_voting)
    values["undecodable_poses"] = str(self.undecodable_poses)
    values["bridge"] = self.config["bridge"]
    values["active"] = str(self.active)
    values["compliance_frame"] = self.compliance_frame_id() if runtime else ""
    if self.clamp_warnings:
        values["clamped_segments"] = " | ".join(self.clamp_warnings)
    bridge_problem = None
    if self.bridge is not None:
        values.update({k: str(v) for k, v in self.bridge.counts.items()})
        values["bridge_not_sent"] = "damping_ratio (FZI has no counterpart)"
        bridge_problem = self.bridge.problem()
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
        values["target_wrench"] = " ".join(f"{v:.2f}" for v in setpoint.wrench)
        if setpoint.target_position is not None:
            values["target_position"] = " ".join(f"{v:.4f}" for v in setpoint.target_position)
        if setpoint.target_fault is not None:
            values["target_fault"] = setpoint.target_fault
        values["off_diagonal_dropped"] = f"{setpoint.off_diagonal:.4f}"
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
        level = DiagnosticStatus.WARN
        message = f"no end-effector pose for {silent:.1f} s (steady clock); " + message
    if runtime is None:
        level, message = DiagnosticStatus.WARN, "not configured: nothing is sent"
    elif not self.active:
        level, message = DiagnosticStatus.WARN, "inactive: the safe stiffness was sent"
    if self.last_fault is not None:
        level = DiagnosticStatus.ERROR
        message = f"setpoint guard: {self.last_fault}: the safe stiffness; " + message
        values["guard_fault"] = self.last_fault
        self.last_fault = None  # reported once per fault burst
    if bridge_problem is not None:
        level, message = DiagnosticStatus.ERROR, f"{bridge_problem}; " + message
        values["bridge_problem"] = bridge_problem
    return DiagnosticStatus(
        name=f"{self.get_fully_qualified_name()}: controller",
        hardware_id="robot",
        level=level,
        message=message,
        values=[KeyValue(key=k, value=v) for k, v in values.items()],
    )
