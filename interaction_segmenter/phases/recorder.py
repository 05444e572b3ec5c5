"""A node that keeps the interaction node's output as raw CDR bytes (demo, tests, benchmarks).

Subscribes reliably to `interaction_phases`, `hand_phases` and (transient-local)
`constraints` in its namespace and appends every message, with its arrival time, to lists;
`phases.live_results` turns them back into per-frame arrays and a `Results`. It also keeps the
interaction node's latest /diagnostics report (`health`: key -> value).
"""

from __future__ import annotations

import math
import time
from functools import partial
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from interaction_segmenter_msgs.msg import ConstraintArray, InteractionPhaseArray, PhaseTransition
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
STALE = 3
WORST_ORDER = {"OK": 0, "WARN": 1, "ERROR": 2}
OUTPUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


class PhaseRecorder(Node):
    def __init__(self, name: str = "phase_recorder", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.phases: list[bytes] = []
        self.hand_phases: list[bytes] = []
        self.constraints: list[bytes] = []
        self.arrivals: list[float] = []  # monotonic arrival time of each `phases` message
        # The online (no-lag) hand states and the transition events, with arrival times.
        self.filtered_hand_phases: list[tuple[float, bytes]] = []
        self.hand_arrivals: list[float] = []  # of each `hand_phases` message
        self.transitions: list[tuple[float, bytes]] = []
        self.health: dict[str, str] = {}
        self.health_level = ""  # OK, WARN, ERROR or STALE of the latest report
        self.health_message = ""
        # The worst report of the run (OK < WARN < ERROR; STALE, before any input, is left
        # out) and its message: a run that lost input says so even if it recovered.
        self.worst_level = ""
        self.worst_message = ""
        self.health_arrival = -math.inf  # monotonic arrival time of `health`
        self.last_arrival = -math.inf  # of any phase message
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        # The node's outputs; `matched` checks that each has found the node's publisher.
        self._outputs = [
            self.create_subscription(
                InteractionPhaseArray, "interaction_phases", self._on_phases, OUTPUT_QOS, raw=True
            ),
            self.create_subscription(
                InteractionPhaseArray, "hand_phases", self._on_hand_phases, OUTPUT_QOS, raw=True
            ),
            self.create_subscription(
                ConstraintArray,
                "constraints",
                self._on_constraints,
                LATCHED_QOS,
                raw=True,
            ),
        ]
        self.create_subscription(
            InteractionPhaseArray,
            "hand_phases_filtered",
            partial(self._keep, self.filtered_hand_phases),
            OUTPUT_QOS,
            raw=True,
        )
        self.create_subscription(
            PhaseTransition,
            "phase_transitions",
            partial(self._keep, self.transitions),
            OUTPUT_QOS,
            raw=True,
        )

    def matched(self) -> bool:
        """Every output subscription is matched with a publisher (the node is connected)."""
        return all(sub.get_publisher_count() > 0 for sub in self._outputs)

    def quiet_since(self, seconds: float) -> bool:
        """No phase message has arrived for `seconds` (and at least one has)."""
        return time.monotonic() - self.last_arrival >= seconds

    def health_received_after(self, moment: float) -> bool:
        """A /diagnostics report of the node arrived after monotonic time `moment`."""
        return self.health_arrival > moment

    def _on_diagnostics(self, report: DiagnosticArray) -> None:
        for status in report.status:
            if "interaction_node" in status.name:
                self.health = {kv.key: kv.value for kv in status.values}
                level = int.from_bytes(status.level)
                self.health_level = LEVEL_NAMES.get(level, "?")
                self.health_message = status.message
                worst = WORST_ORDER.get(self.worst_level, -1)
                if level in LEVEL_NAMES and level != STALE and level > worst:
                    self.worst_level, self.worst_message = LEVEL_NAMES[level], status.message
                self.health_arrival = time.monotonic()

    def _on_constraints(self, raw: bytes) -> None:
        self.constraints.append(bytes(raw))

    def _on_phases(self, raw: bytes) -> None:
        self.last_arrival = time.monotonic()
        self.arrivals.append(self.last_arrival)
        self.phases.append(bytes(raw))

    @staticmethod
    def _keep(into: list[tuple[float, bytes]], raw: bytes) -> None:
        into.append((time.monotonic(), bytes(raw)))

    def _on_hand_phases(self, raw: bytes) -> None:
        self.last_arrival = time.monotonic()
        self.hand_arrivals.append(self.last_arrival)
        self.hand_phases.append(bytes(raw))
