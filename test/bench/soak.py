"""Soak test (`make soak`, 15 min by default): the three live nodes at once, for a long run with
faults injected, every sample accounted for by cause.

Three graphs run side by side, each in its own ROS domain with its own `replay --loop` of a
bag that carries the faults of issue 25's rows for its node (`soak_bags`):

* interaction node: 32 bodies at 120 Hz; poses a day ahead, NaN, bytes that are no
  PoseStamped, poses in another frame, a stamp jump 30 s back in the middle; half-way its
  player is killed (SIGKILL, silent input) and started again 10 s later;
* action node: glove + hand and object poses; a glove stamp and a hand pose a day ahead, a
  nanosecond field out of range, NaN joints and poses, bytes that are no PoseStamped, bursts of
  one glove message repeated 20 times, 21 -> 22 joints, a stamp jump 10 s back;
* controller node: end-effector pose, wrench, tactile; a NaN pose, a 10 cm glitch of 30 ms,
  bytes that are no PoseStamped, a pose stamp a day ahead, NaN and inf wrenches, a 1e12 N
  spike, wrenches in another frame (the first one too), a 5 kHz burst, and 6 s of silence at
  the end of every pass (stale inputs: the safe stiffness, then the automatic reset).

Every --loop pass also sends /clock back (the interaction and action nodes run on sim time).
Printed, per node, from its /diagnostics and /proc:

* RSS after warm-up (the first 20 %) and at the end: growth (target < 5 %);
* callback errors (target 0) and that the node stayed alive;
* the accounting: received = accepted + each counted drop cause (+ what the input gates hold
  at the end), the rest "unaccounted" (target 0); for the controller, whose /diagnostics
  counts by cause but not what it received, received is what a listener on the same graph was
  delivered (reliable QoS, queues deep enough to lose nothing);
* each cause against the faults injected, and the health levels seen over time.

Exit 1 when a target is missed. Run: `make soak` (SOAK_MINUTES=2 for a short one), or
`.venv/bin/python test/bench/soak.py --minutes 2`.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench.soak_bags import MARKER, SoakBag, controller_bag, glove_bag, interaction_bag
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.ros.graph import BackgroundSpinner

WARM_UP = 0.2  # share of the run before the RSS reference
SAMPLE_S = 5.0
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}

INTERACTION_CAUSES = (
    "samples_accepted",
    "samples_invalid",
    "samples_out_of_order",
    "samples_outlier_stamp",
    "samples_foreign_frame",
    "samples_undecodable",
    "callback_errors",
)
CONTROLLER_CAUSES = (
    "poses",
    "pose_glitches",
    "undecodable_poses",
    "rejected",
    "wrenches",
    "repeated_wrenches",
    "wrench_out_of_range",
    "wrench_foreign_frame",
    "wrench_held_while_voting_frame",
    "tactile",
    "callback_errors",
)


def _watcher_class() -> type:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    class Watcher(Node):
        """Keeps the last /diagnostics report of one node and counts what the graph delivers
        on the node's input topics."""

        def __init__(self, status: str, topics: dict[str, Any], **kwargs: Any) -> None:
            super().__init__(f"soak_watcher_{status.strip(': ')}", **kwargs)
            self.status = status
            self.values: dict[str, str] = {}
            self.level = "none"
            self.reports = 0
            self.delivered: Counter[str] = Counter()
            self.lock = threading.Lock()
            self.create_subscription(DiagnosticArray, "/diagnostics", self._on_report, 100)
            deep = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE)
            for topic, cls in topics.items():
                self.create_subscription(cls, topic, partial(self._count, topic), deep, raw=True)
            # The controller bag's end-of-pass marker: a subscriber, so the replay does not
            # wait for one; not an input of any node.
            self.create_subscription(String, MARKER, lambda _: None, 10)

        def _on_report(self, report: Any) -> None:
            for status in report.status:
                if self.status in status.name:
                    with self.lock:
                        self.values = {kv.key: kv.value for kv in status.values}
                        self.level = LEVELS.get(int.from_bytes(status.level), "?")
                        self.message = status.message
                        self.reports += 1

        def _count(self, topic: str, _raw: bytes) -> None:
            with self.lock:
                self.delivered[topic] += 1

        def snapshot(self) -> tuple[dict[str, str], Counter[str], int]:
            with self.lock:
                return dict(self.values), Counter(self.delivered), self.reports

    return Watcher


@dataclasses.dataclass
class Graph:
    """One node with its player and a watcher, in a ROS domain of its own."""

    name: str
    data: SoakBag
    node_args: list[str]
    status: str  # a part of the node's /diagnostics status name
    watched: dict[str, Any]  # input topics the watcher counts -> message class
    env: dict[str, str] = dataclasses.field(default_factory=isolated_ros_env)
    rss: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    levels: list[tuple[float, str]] = dataclasses.field(default_factory=list)
    died: str = ""

    def start(self) -> None:
        self.context = joined_context(self.env)
        self.watcher = _watcher_class()(self.status, self.watched, context=self.context)
        self.spinner = BackgroundSpinner(self.watcher, self.context)
        command = [VENV_PYTHON, "-m", *self.node_args]
        self.node = subprocess.Popen(command, env=self.env, stdout=subprocess.DEVNULL)

    def ready(self) -> bool:
        """The node reports (the controller: active), so its subscriptions exist."""
        values, _, reports = self.watcher.snapshot()
        return reports > 0 and values.get("active", "True") == "True"

    def start_player(self) -> None:
        command = [VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay", str(self.data.bag)]
        command += ["--loop", "--quiet", "--wait-for-subscribers", "60"]
        self.player = subprocess.Popen(command, env=self.env, stdout=subprocess.DEVNULL)

    def sample(self, elapsed: float) -> None:
        if self.node.poll() is not None and not self.died:
            self.died = f"exit {self.node.returncode} after {elapsed:.0f} s"
        if not self.died:
            self.rss.append((elapsed, rss_mb(self.node.pid)))
        level = self.watcher.level
        if not self.levels or self.levels[-1][1] != level:
            self.levels.append((elapsed, level))

    def stop_player(self) -> None:
        if self.player.poll() is None:
            self.player.send_signal(signal.SIGINT)
        try:
            self.player.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.player.kill()
            self.player.wait()

    def stop(self) -> None:
        if self.node.poll() is None:
            self.node.send_signal(signal.SIGINT)
            try:
                self.node.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.node.kill()
                self.node.wait()
        self.spinner.stop()
        self.context.try_shutdown()


def rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def _node(room: str, scene: Path) -> list[str]:
    return [f"interaction_segmenter.{room}.node", "--ros-args", "-p", f"scene_file:={scene}"]


def graphs(folder: Path, bodies: int = 32, seconds: float = 60.0) -> list[Graph]:
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float32MultiArray

    from interaction_segmenter.io.scene import load_scene

    mocap = interaction_bag(folder / "interaction", bodies, seconds)
    glove = glove_bag(folder / "actions")
    robot = controller_bag(folder / "control")
    glove_scene, robot_scene = load_scene(glove.scene), load_scene(robot.scene)
    glove_topics: dict[str, Any] = {str(glove_scene.joint_state_topic): JointState}
    for body in (glove_scene.glove_body, *glove_scene.objects):
        glove_topics[glove_scene.topic_of(str(body))] = PoseStamped
    robot_topics: dict[str, Any] = {
        robot_scene.topic_of(str(robot_scene.end_effector)): PoseStamped,
        str(robot_scene.wrench_topic): WrenchStamped,
        str(robot_scene.tactile_topic): Float32MultiArray,
    }
    sim_time = ["-p", "use_sim_time:=true"]
    made = [
        Graph(
            "interaction",
            mocap,
            # Best effort, as a lab runs it: what a busy node loses is counted from the
            # publisher's sequence numbers (samples_lost_in_transport). With deep reliable
            # queues the node works through its backlog and /diagnostics starve (seen).
            [*_node("phases", mocap.scene), *sim_time],
            "interaction_node",
            {},
        ),
        Graph(
            "action",
            glove,
            [
                *_node("actions", glove.scene),
                *sim_time,
                *("-p", "reliability:=reliable", "-p", "reliable_queue_depth:=100000"),
            ],
            "input",
            glove_topics,
        ),
        Graph(
            "controller",
            robot,
            [
                *_node("control", robot.scene),
                "-p",
                f"controller_file:={robot.controller}",
                "-p",
                "reliability:=reliable",
                "-p",
                "reliable_queue_depth:=100000",
            ],
            ": controller",
            robot_topics,
        ),
    ]
    while len({g.env["ROS_DOMAIN_ID"] for g in made}) < len(made):  # one domain each
        made[-1].env = isolated_ros_env()
        made[1].env = isolated_ros_env()
    return made


def _int(values: dict[str, str], key: str) -> int:
    try:
        return int(float(values.get(key, "0")))
    except ValueError:
        return 0


def accounting(graph: Graph, values: dict[str, str], delivered: Counter[str]) -> dict[str, Any]:
    """received, the parts it splits into (cause -> count), and what is left unaccounted."""
    if graph.name == "interaction":
        received = _int(values, "samples_received")
        parts = {k: _int(values, k) for k in INTERACTION_CAUSES}
        extra = {"lost_in_transport": _int(values, "samples_lost_in_transport")}
    elif graph.name == "action":
        received = _int(values, "received_glove") + _int(values, "received_poses")
        parts = {"samples_accepted": _int(values, "samples_accepted"), "held": _int(values, "held")}
        parts.update({k: _int(values, k) for k in values if k.startswith("dropped_")})
        parts["callback_errors"] = _int(values, "callback_errors")
        extra = {"delivered_to_a_listener": sum(delivered.values())}
    else:
        received = sum(delivered.values())
        parts = {k: _int(values, k) for k in CONTROLLER_CAUSES}
        extra = {"pose_reanchored (within poses)": _int(values, "pose_reanchored")}
    unaccounted = received - sum(parts.values())
    sent = _int(values, "samples_sent") if graph.name == "interaction" else sum(delivered.values())
    passes = round(sent / graph.data.messages, 2)
    return {
        "received": received,
        "parts": parts,
        "unaccounted": unaccounted,
        "passes": passes,
        **extra,
    }


def settle(graph_list: list[Graph], timeout_s: float = 180.0) -> None:
    """Wait until every node's counters stopped moving (two reports alike) after the input."""
    last: dict[str, tuple[dict[str, str], int]] = {}
    deadline = time.monotonic() + timeout_s
    steady: set[str] = set()
    while time.monotonic() < deadline and len(steady) < len(graph_list):
        time.sleep(1.0)
        for g in graph_list:
            values, _, reports = g.watcher.snapshot()
            counters = {k: v for k, v in values.items() if not k.endswith(("_s", "_ms_mean"))}
            counters = {k: v for k, v in counters.items() if "ms" not in k and "silent" not in k}
            before = last.get(g.name)
            if before is not None and before[1] < reports and before[0] == counters:
                steady.add(g.name)
            last[g.name] = (counters, reports)


def run_soak(
    minutes: float,
    folder: Path,
    kill_player: bool = True,
    say: Callable[[str], None] = print,
    bodies: int = 32,
    seconds: float = 60.0,
) -> dict[str, dict[str, Any]]:
    """Run the three graphs for `minutes` (the interaction bag: `bodies` at 120 Hz for
    `seconds` a pass); the summary per node (see `summary`)."""
    graph_list = graphs(folder, bodies, seconds)
    for g in graph_list:
        say(f"{g.name}: {g.data.bag.name}, injected per pass {dict(g.data.injected)}")
        g.start()
    deadline = time.monotonic() + 180
    while not all(g.ready() for g in graph_list) and time.monotonic() < deadline:
        time.sleep(0.5)
    for g in graph_list:
        if not g.ready():
            say(f"{g.name}: the node did not report within 180 s")
        g.start_player()
    duration = minutes * 60
    started = time.monotonic()
    killed_at = restarted = None
    interaction = graph_list[0]
    try:
        while time.monotonic() - started < duration:
            time.sleep(SAMPLE_S)
            elapsed = time.monotonic() - started
            for g in graph_list:
                g.sample(elapsed)
            if kill_player and killed_at is None and elapsed > duration / 2:
                interaction.player.kill()  # SIGKILL: the node's input stops without a goodbye
                interaction.player.wait()
                killed_at = elapsed
            elif killed_at is not None and restarted is None and elapsed > killed_at + 10:
                interaction.start_player()
                restarted = elapsed
        for g in graph_list:
            g.stop_player()
        settle(graph_list)
        results = {}
        for g in graph_list:
            g.sample(time.monotonic() - started)
            values, delivered, reports = g.watcher.snapshot()
            results[g.name] = summary(g, values, delivered, reports, duration)
    finally:
        for g in graph_list:
            if g.player.poll() is None:
                g.player.kill()
                g.player.wait()
            g.stop()
    say(f"interaction player killed at {killed_at} s, restarted at {restarted} s")
    return results


def summary(
    g: Graph, values: dict[str, str], delivered: Counter[str], reports: int, duration: float
) -> dict[str, Any]:
    warm = [m for t, m in g.rss if t >= WARM_UP * duration]
    growth = 100 * (warm[-1] - warm[0]) / warm[0] if len(warm) > 1 else float("nan")
    return {
        "alive": not g.died,
        "died": g.died,
        "reports": reports,
        "rss_mb": (warm[0], warm[-1]) if warm else (float("nan"), float("nan")),
        "rss_max_mb": max((m for _, m in g.rss), default=float("nan")),
        "rss_growth_pct": growth,
        "callback_errors": _int(values, "callback_errors"),
        "accounting": accounting(g, values, delivered),
        "delivered": dict(delivered),
        "injected_per_pass": dict(g.data.injected),
        "levels": g.levels,
        "values": values,
    }


def report(results: dict[str, dict[str, Any]], say: Callable[[str], None] = print) -> bool:
    """Print the figures; True when every target is met."""
    ok = True
    for name, r in results.items():
        a = r["accounting"]
        first, last = r["rss_mb"]
        targets = {
            "alive": r["alive"],
            "no callback error": r["callback_errors"] == 0,
            "RSS growth < 5 %": r["rss_growth_pct"] < 5,
            "every sample accounted for": a["unaccounted"] == 0 and a["received"] > 0,
        }
        ok &= all(targets.values())
        say(f"== {name} node: {'all targets met' if all(targets.values()) else 'MISSED'}")
        say(
            f"  RSS after warm-up {first:.1f} MB, at the end {last:.1f} MB: "
            f"{r['rss_growth_pct']:+.2f} % (max {r['rss_max_mb']:.1f} MB)"
        )
        say(f"  alive {r['alive']} {r['died']}; callback errors {r['callback_errors']}")
        parts = ", ".join(f"{k} {v}" for k, v in a["parts"].items() if v)
        say(f"  received {a['received']} = {parts}; unaccounted {a['unaccounted']}")
        say("  " + ", ".join(f"{k} {v}" for k, v in a.items() if k not in ("parts",)))
        say(f"  injected per pass {r['injected_per_pass']}; delivered {r['delivered']}")
        say("  health: " + " ".join(f"{t:.0f}s:{level}" for t, level in r["levels"]))
        for target, met in targets.items():
            if not met:
                say(f"  MISSED: {target}")
    return ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--folder", type=Path, default=Path("/tmp") / f"soak_{os.getpid()}")
    args = parser.parse_args()
    started = time.monotonic()
    load = os.getloadavg()
    try:
        results = run_soak(args.minutes, args.folder, say=lambda s: print(s, flush=True))
    finally:
        shutil.rmtree(args.folder, ignore_errors=True)
    end_load = os.getloadavg()
    print(
        f"{args.minutes:g} min soak, {time.monotonic() - started:.0f} s in all; load average "
        f"at the start {load[0]:.1f}, at the end {end_load[0]:.1f} (1 min), "
        f"{end_load[2]:.1f} (15 min)"
    )
    return 0 if report(results) else 1


if __name__ == "__main__":
    sys.exit(main())
