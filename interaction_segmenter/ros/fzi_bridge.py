"""Setting a robot controller's parameters from a node, with the results read.

`ParameterBridge` calls ``<target>/set_parameters_atomically`` (rcl_interfaces): all values of
one setpoint are applied together or not at all (the controller never runs with half of a new
stiffness). At most ``rate_hz`` calls a second, only when the values changed, one call in
flight at a time. Every answer is read: a rejected set (the controller's reason, e.g. a
parameter of another type), a failed call, no answer within ``timeout_s`` or no service at all
for ``timeout_s`` make `problem()` return a one-line reason, which the node reports as ERROR.
`send_and_wait` is for deactivation and shutdown: the safe values, waited for.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node


class ParameterBridge:
    def __init__(
        self,
        node: Node,
        target: str,
        names: Sequence[str],
        rate_hz: float,
        timeout_s: float,
    ) -> None:
        self.service = target.rstrip("/") + "/set_parameters_atomically"
        self.client = node.create_client(
            SetParametersAtomically, self.service, callback_group=ReentrantCallbackGroup()
        )
        self.names = tuple(names)
        self.period = 1.0 / rate_hz
        self.timeout_s = timeout_s
        self.created = time.monotonic()
        self.sent: np.ndarray | None = None
        self.last_call = -np.inf
        self.pending: tuple[float, Any] | None = None
        self.last_problem: str | None = None
        self.ever_ready = False
        self.counts = {
            "bridge_calls": 0,
            "bridge_accepted": 0,
            "bridge_rejected": 0,
            "bridge_failed": 0,
            "bridge_timeouts": 0,
            "bridge_skipped_not_ready": 0,
        }
        self._lock = threading.Lock()

    def request(self, values: np.ndarray) -> SetParametersAtomically.Request:
        request = SetParametersAtomically.Request()
        request.parameters = [
            Parameter(
                name=name,
                value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v)),
            )
            for name, v in zip(self.names, values, strict=True)
        ]
        return request

    def push(self, values: np.ndarray) -> None:
        """Send `values` (already guarded) if the rate and the previous call allow."""
        now = time.monotonic()
        with self._lock:
            if self.pending is not None:
                if now - self.pending[0] > self.timeout_s:
                    self.counts["bridge_timeouts"] += 1
                    self.last_problem = f"no answer from {self.service} within {self.timeout_s} s"
                    self.pending = None
                else:
                    return
            if now - self.last_call < self.period:
                return
            if self.sent is not None and np.allclose(values, self.sent, atol=1e-6):
                return
            if not self.client.service_is_ready():
                self.counts["bridge_skipped_not_ready"] += 1
                return
            self.ever_ready = True
            future = self.client.call_async(self.request(values))
            self.pending = (now, future)
            self.sent = np.array(values, dtype=np.float64)
            self.last_call = now
            self.counts["bridge_calls"] += 1
        future.add_done_callback(self._done)

    def _done(self, future: Any) -> None:
        with self._lock:
            if self.pending is not None and self.pending[1] is future:
                self.pending = None
            self.last_problem = self._judge(future)
            if self.last_problem is not None:
                self.sent = None  # send again at the next chance

    def _judge(self, future: Any) -> str | None:
        error = future.exception()
        if error is not None:
            self.counts["bridge_failed"] += 1
            return f"{self.service} failed: {error!r}"
        result = future.result().result
        if not result.successful:
            self.counts["bridge_rejected"] += 1
            return f"{self.service} rejected the set: {result.reason or '(no reason given)'}"
        self.counts["bridge_accepted"] += 1
        return None

    def problem(self) -> str | None:
        """Why the robot controller may not have the values (None: it has the last ones)."""
        now = time.monotonic()
        with self._lock:
            if self.pending is not None and now - self.pending[0] > self.timeout_s:
                return f"no answer from {self.service} within {self.timeout_s} s"
            if not self.client.service_is_ready() and now - self.created > self.timeout_s:
                return f"robot controller absent: no service {self.service}"
            return self.last_problem

    def send_and_wait(self, values: np.ndarray, timeout_s: float) -> str | None:
        """Send `values` now (no rate limit) and wait for the answer; returns the problem, if
        any. The node's executor must be spinning in another thread (the answer arrives there)."""
        if not self.client.wait_for_service(timeout_sec=timeout_s):
            return f"robot controller absent: no service {self.service}"
        done = threading.Event()
        future = self.client.call_async(self.request(values))
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout_s):
            return f"no answer from {self.service} within {timeout_s} s"
        with self._lock:
            self.counts["bridge_calls"] += 1
            self.last_problem = self._judge(future)
            self.sent = np.array(values, dtype=np.float64) if self.last_problem is None else None
            return self.last_problem
