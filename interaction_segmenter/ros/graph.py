"""Joining the DDS graph of child processes from this process.

`interaction-segmenter run`, the demo and the tests start nodes as child processes with an
environment that picks their graph (domain id, discovery range, static peers). A recorder in
this process must join the same graph: its rclpy context is created with those variables set
for the moment of initialisation, and this process's environment is restored afterwards.
"""

from __future__ import annotations

import os
from typing import Any

GRAPH_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS")


def joined_context(env: dict[str, str]) -> Any:  # rclpy.Context (rclpy imported lazily)
    """An initialised rclpy context on the graph that processes started with `env` join."""
    import rclpy

    saved = {key: os.environ.get(key) for key in GRAPH_VARIABLES}
    os.environ.update({key: env[key] for key in GRAPH_VARIABLES if key in env})
    try:
        context = rclpy.Context()
        rclpy.init(context=context)
        return context
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


class BackgroundSpinner:
    """Spins one node on its own executor thread until `stop()` (recorders in the demo/tests).

    ``spinner = BackgroundSpinner(node, context)`` starts at once; ``stop()`` shuts the
    executor down, destroys the node and joins the thread.
    """

    def __init__(self, node: Any, context: Any) -> None:
        import threading

        import rclpy.executors

        self.node = node
        self.executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self.executor.add_node(node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        self._thread.join(timeout=5)


def rmw_identifier() -> str:
    """The ROS middleware this install loads (imports rclpy)."""
    import rclpy

    return str(rclpy.get_rmw_implementation_identifier())


# Fast DDS (and the RTPS standard's port mapping) puts domain d's discovery on UDP port
# 7400 + 250 d (multicast) and the first participant's unicast metatraffic on 7410 + 250 d.
_PORT_BASE, _DOMAIN_GAIN, _UNICAST_OFFSET = 7400, 250, 10
MAX_DOMAIN_ID = 101  # higher ids collide with the ephemeral port range on Linux


def domain_in_use(domain: int) -> bool:
    """Whether a DDS participant of `domain` already runs on this machine (its first unicast
    discovery port is taken)."""
    import socket

    port = _PORT_BASE + _DOMAIN_GAIN * domain + _UNICAST_OFFSET
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("", port))
        except OSError:
            return True
    return False


def isolated_env(environ: dict[str, str], seed: int | None = None) -> tuple[dict[str, str], str]:
    """The environment for a self-contained graph (a replay into the suite, the demo): the
    caller's ROS_DOMAIN_ID when set, else a domain no participant on this machine uses, and
    discovery kept on this machine unless the caller chose otherwise. Returns the environment
    and a sentence saying which domain and why."""
    import random

    env = dict(environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if env.get("ROS_DOMAIN_ID"):
        return env, f"ROS domain {env['ROS_DOMAIN_ID']} (from ROS_DOMAIN_ID)"
    candidates = list(range(1, MAX_DOMAIN_ID + 1))
    random.Random(seed).shuffle(candidates)
    domain = next((d for d in candidates if not domain_in_use(d)), 0)
    env["ROS_DOMAIN_ID"] = str(domain)
    return env, f"ROS domain {domain} (free on this machine; set ROS_DOMAIN_ID to choose one)"
