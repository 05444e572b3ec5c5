"""A subscriber that keeps every message it gets as raw CDR bytes, with its arrival time.

In a test: ``with RawListener(env, {"/a": "geometry_msgs/msg/PoseStamped"}) as listener: ...``
joins the domain of `env` (an `isolated_ros_env()`) in this process and spins in a thread.
As a process (benchmarks): ``python raw_listener.py TYPE TOPIC...`` counts messages until
SIGINT, then prints ``{"count": N, "first": t0, "last": t1}`` (monotonic seconds) as JSON.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from types import TracebackType

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions


def _rclpy_class(msgtype: str) -> type:
    package, kind, name = msgtype.split("/")
    module = __import__(f"{package}.{kind}", fromlist=[name])
    return getattr(module, name)


@dataclass
class Received:
    topic: str
    arrival: float  # time.monotonic() when the callback ran
    raw: bytes


@dataclass
class RawListener:
    env: Mapping[str, str]
    topics: Mapping[str, str]  # topic -> ROS type name
    reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE
    keep: bool = True  # False: count only (benchmarks)
    received: list[Received] = field(default_factory=list)
    count: int = 0
    first_arrival: float = 0.0
    last_arrival: float = 0.0

    def __enter__(self) -> RawListener:
        # Discovery settings are read from the environment when the context starts.
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
        self.context = rclpy.Context()
        rclpy.init(
            context=self.context,
            domain_id=int(self.env["ROS_DOMAIN_ID"]),
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node("raw_listener", context=self.context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=self.reliability)
        self._lock = threading.Lock()
        for topic, msgtype in self.topics.items():
            self.node.create_subscription(
                _rclpy_class(msgtype), topic, self._keeper(topic), qos, raw=True
            )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        return self

    def _keeper(self, topic: str) -> Callable[[bytes], None]:
        def keep(raw: bytes) -> None:
            now = time.monotonic()
            with self._lock:
                if self.count == 0:
                    self.first_arrival = now
                self.count += 1
                self.last_arrival = now
                if self.keep:
                    self.received.append(Received(topic, now, bytes(raw)))

        return keep

    def _spin(self) -> None:
        while not self._stopping.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def on(self, topic: str) -> list[Received]:
        with self._lock:
            return [r for r in self.received if r.topic == topic]

    def wait_for(self, count: int, timeout_s: float, topics: Collection[str] = ()) -> bool:
        """Wait until `count` messages (on `topics`, or on any topic) have arrived."""

        def arrived() -> int:
            if not topics:
                return self.count
            with self._lock:
                return sum(1 for r in self.received if r.topic in topics)

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if arrived() >= count:
                return True
            time.sleep(0.02)
        return arrived() >= count

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._stopping.set()
        self._thread.join(timeout=5)
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        self.context.try_shutdown()


def main(argv: list[str]) -> int:
    msgtype, topics = argv[0], argv[1:]
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    listener = RawListener(
        os.environ, dict.fromkeys(topics, msgtype), ReliabilityPolicy.BEST_EFFORT, keep=False
    )
    with listener:
        print("listening", flush=True)
        stop.wait()
    result = {"count": listener.count, "first": listener.first_arrival}
    result["last"] = listener.last_arrival
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
