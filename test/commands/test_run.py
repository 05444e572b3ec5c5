"""`interaction-segmenter run`: process supervision and replay wiring, with real processes.

The supervision tests run the real `run` command with its node list replaced by small test
nodes (support/tiny_node.py through support/run_harness.py): they check what the nodes saw
(parameters, replayed messages, /clock), how each ended, and that no child outlives `run`.
The command lines `run` builds are tested in test_run_options.py, the launch file in
test_launch_file.py.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from support.bags import write_bag
from support.ros_env import REPO, VENV_PYTHON, isolated_ros_env, joined_context
from support.run_cases import (
    NS,
    SCENE,
    START_NS,
    parse_run,
    wait_topics,
)

from interaction_segmenter.commands import run
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError

pytestmark = pytest.mark.ros


HARNESS = str(REPO / "test" / "support" / "run_harness.py")


TEST_NODES_CONFIG = """\
alpha:
  ros__parameters:
    mode: listen
    greeting: shipped
beta:
  ros__parameters:
    mode: listen
    greeting: shipped
crasher:
  ros__parameters:
    mode: crash
    crash_after: 1.0
stubborn:
  ros__parameters:
    mode: stubborn
"""


class Supervised:
    """`run` (through the harness) in a subprocess, with its output collected line by line."""

    def __init__(self, tmp_path: Path, nodes: list[str], *run_args: str) -> None:
        config = tmp_path / "test_nodes.yaml"
        config.write_text(TEST_NODES_CONFIG)
        suite = [
            {"name": n, "module": "support.tiny_node", "executable": "tiny", "config": str(config)}
            for n in nodes
        ]
        env = isolated_ros_env(PYTHONPATH=str(REPO / "test"))
        self.process = subprocess.Popen(
            [VENV_PYTHON, HARNESS, json.dumps(suite), *run_args],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.lines: list[str] = []
        self._lock = threading.Lock()
        assert self.process.stdout is not None and self.process.stderr is not None
        self._readers = [
            threading.Thread(target=self._read, args=(stream,), daemon=True)
            for stream in (self.process.stdout, self.process.stderr)
        ]
        for reader in self._readers:
            reader.start()

    def _read(self, stream: Any) -> None:
        for line in stream:
            with self._lock:
                self.lines.append(line.rstrip("\n"))

    def wait_for(self, pattern: str, timeout_s: float = 60) -> re.Match[str]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                for line in self.lines:
                    found = re.search(pattern, line)
                    if found:
                        return found
            if self.process.poll() is not None and not any(r.is_alive() for r in self._readers):
                break
            time.sleep(0.05)
        raise AssertionError(f"no line matching {pattern!r} in:\n" + "\n".join(self.lines))

    def finish(self, timeout_s: float = 30) -> int:
        code = self.process.wait(timeout=timeout_s)
        for reader in self._readers:
            reader.join(timeout=5)
        return code

    def output(self) -> str:
        with self._lock:
            return "\n".join(self.lines)

    def child_pids(self) -> dict[str, int]:
        return {
            m["name"]: int(m["pid"])
            for m in re.finditer(
                r"run: started (?P<name>\S+) \(child \d+, pid (?P<pid>\d+)\)", self.output()
            )
        }


@pytest.fixture
def supervised(tmp_path: Path) -> Iterator[list[Supervised]]:
    started: list[Supervised] = []
    yield started
    for item in started:  # never leave a test's processes behind, whatever happened
        if item.process.poll() is None:
            item.process.kill()
            item.process.wait()
        for pid in item.child_pids().values():
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(pid, signal.SIGKILL)


def is_gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # A zombie whose parent (init) has not reaped it yet counts as gone.
    status = Path(f"/proc/{pid}/stat")
    return status.exists() and status.read_text().split()[2] == "Z"


def wait_gone(pids: dict[str, int], timeout_s: float = 5) -> list[str]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        alive = [name for name, pid in pids.items() if not is_gone(pid)]
        if not alive:
            return []
        time.sleep(0.05)
    return alive


def test_run_with_a_bag_starts_every_node_with_config_replays_into_them_and_ctrl_c_stops_all(
    tmp_path: Path, supervised: list[Supervised]
) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)  # next to the bag: the default scene
    stamps = [START_NS + i * 20_000_000 for i in range(50)]  # 1 s of bag time
    write_bag(tmp_path / "bag", ["/mocap/cup/pose", "/mocap/plate/pose", "/other"], stamps)
    user_params = tmp_path / "mine.yaml"
    user_params.write_text("alpha:\n  ros__parameters:\n    greeting: from-user\n")
    suite = Supervised(
        tmp_path,
        ["alpha", "beta"],
        *("--bag", str(tmp_path / "bag"), "--rate", "2", "--params-file", str(user_params)),
    )
    supervised.append(suite)

    scene = tmp_path / "scene.yaml"
    suite.wait_for(
        rf"^\[alpha\] ready name=alpha mode=listen greeting=from-user scene={scene} "
        r"use_sim_time=True$"
    )
    suite.wait_for(
        rf"^\[beta\] ready name=beta mode=listen greeting=shipped scene={scene} "
        r"use_sim_time=True$"
    )
    # Each node gets both bodies' poses (2 x 50) from the replay; "/other" is not waited for.
    for name in ("alpha", "beta"):
        last = suite.wait_for(rf"^\[{name}\] received 100 now=(\d+)$")
        # With use_sim_time the node's clock is the replay's /clock: bag time.
        assert stamps[0] <= int(last[1]) <= stamps[-1]
    suite.wait_for(r"^\[replay\] replay: done: 150 messages")
    suite.wait_for(r"^run: replay finished; the nodes keep running")
    assert suite.process.poll() is None, "the nodes keep running after the replay"

    pids = suite.child_pids()
    assert set(pids) == {"alpha", "beta", "replay"}
    suite.process.send_signal(signal.SIGINT)
    assert suite.finish() == 0, suite.output()
    for name in ("alpha", "beta"):
        suite.wait_for(rf"^\[{name}\] stopped on SIGINT$")
        suite.wait_for(rf"^run: {name} exited with code 0$")
    assert wait_gone(pids) == []
    assert "Traceback" not in suite.output()


def test_a_crashing_node_stops_the_others_and_the_exit_code_names_it(
    tmp_path: Path, supervised: list[Supervised]
) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    suite = Supervised(tmp_path, ["alpha", "crasher"], "--scene", str(tmp_path / "scene.yaml"))
    supervised.append(suite)
    suite.wait_for(r"^\[alpha\] ready .* use_sim_time=False$")  # live mode: wall clock
    assert suite.finish() == run.EXIT_CHILD_BASE + 1, suite.output()  # crasher is child 1
    suite.wait_for(r"^run: crasher exited with code 3; stopping the others$")
    suite.wait_for(r"^\[alpha\] stopped on SIGINT$")
    assert wait_gone(suite.child_pids()) == []


def test_a_child_ignoring_sigint_and_sigterm_is_killed_after_the_timeouts(
    tmp_path: Path, supervised: list[Supervised]
) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    suite = Supervised(
        tmp_path,
        ["alpha", "stubborn"],
        "--scene",
        str(tmp_path / "scene.yaml"),
        "--stop-timeout",
        "1",
    )
    supervised.append(suite)
    suite.wait_for(r"^\[stubborn\] ready ")
    suite.wait_for(r"^\[alpha\] ready ")
    pids = suite.child_pids()
    asked = time.monotonic()
    suite.process.send_signal(signal.SIGTERM)  # as a service manager would stop `run`
    assert suite.finish() == 0, suite.output()
    took = time.monotonic() - asked
    suite.wait_for(r"^run: still running after 1 s: stubborn; sending SIGTERM$")
    suite.wait_for(r"^run: killing stubborn \(SIGKILL\)$")
    suite.wait_for(r"^run: stubborn ended by SIGKILL$")
    suite.wait_for(r"^\[alpha\] stopped on SIGINT$")
    assert 2.0 <= took < 10, "one timeout after SIGINT and one after SIGTERM, then SIGKILL"
    assert wait_gone(pids) == []


def test_a_child_that_cannot_start_is_an_error_and_the_started_ones_are_stopped() -> None:
    sleeper = run.ChildSpec("sleeper", (sys.executable, "-c", "import time; time.sleep(60)"))
    ghost = run.ChildSpec("ghost", ("/nonexistent/interaction_ghost",))
    supervisor = run.Supervisor([sleeper, ghost], stop_timeout_s=5)
    with pytest.raises(UserFacingError, match=r"cannot start ghost \(/nonexistent/"):
        supervisor.run()
    (started,) = supervisor.children
    assert started.process.poll() is not None, "the sleeper was stopped"


ASSEMBLY_SCENE = """\
rate_hz: 120
pose_topic: "/mocap/{body}/pose"
hands:
  right_hand: [right_thumb, right_index, right_middle]
objects: [base_plate, bracket]
"""


def test_run_drives_the_real_interaction_node_from_a_bag_and_stops_after_the_replay(
    tmp_path: Path,
) -> None:
    bodies = ["right_thumb", "right_index", "right_middle", "base_plate", "bracket"]
    (tmp_path / "demo.scene.yaml").write_text(ASSEMBLY_SCENE)
    stamps = [START_NS + i * NS // 120 for i in range(60)]  # 0.5 s at 120 Hz
    write_bag(tmp_path / "demo", [f"/mocap/{b}/pose" for b in bodies], stamps)
    result = subprocess.run(
        [
            *(VENV_PYTHON, "-m", "interaction_segmenter.cli", "run"),
            *("--bag", str(tmp_path / "demo"), "--stop-after-replay"),
        ],
        env=isolated_ros_env(),
        capture_output=True,
        text=True,
        timeout=90,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    scene = tmp_path / "demo.scene.yaml"
    assert re.search(rf"^\[interaction_node\] .*tracking 5 bodies .*scene {scene}", output, re.M)
    assert f"[replay] replay: done: {5 * len(stamps)} messages" in output
    # The node logs the frame of the first pose it gets: the replayed poses reached it.
    assert re.search(r"^\[interaction_node\] .*poses are expected in frame", output, re.M)
    assert "run: replay finished; stopping the nodes" in output
    assert "run: interaction_node exited with code 0" in output
    assert "Traceback" not in output


def _live_subscriptions(children: list[run.ChildSpec], timeout_s: float = 60) -> set[str]:
    """Start the node children (not the replay) and return every topic they subscribe to, as
    the ROS graph reports it (rclpy's own parameter-event and clock topics left out)."""
    from rclpy.node import Node

    env = isolated_ros_env()
    nodes = [c for c in children if not c.is_replay]
    processes = [
        subprocess.Popen(c.command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        for c in nodes
    ]
    context = joined_context(env)
    own = {"/parameter_events", "/clock"}
    try:
        probe = Node("subscription_probe", context=context)

        def subscribed() -> dict[str, set[str]]:
            return {
                c.name: {
                    topic for topic, _ in probe.get_subscriber_names_and_types_by_node(c.name, "/")
                }
                - own
                for c in nodes
            }

        deadline = time.monotonic() + timeout_s
        while True:
            for process, child in zip(processes, nodes, strict=True):
                if process.poll() is not None:
                    raise AssertionError(f"{child.name} ended: {process.stderr.read().decode()}")
            up = {name for name, _ in probe.get_node_names_and_namespaces()}
            if all(c.name in up for c in nodes):
                first = subscribed()
                time.sleep(1.0)  # settled: the graph reports the same twice
                if all(first.values()) and subscribed() == first:
                    break
            assert time.monotonic() < deadline, "the nodes never subscribed"
            time.sleep(0.2)
        probe.destroy_node()
        return set().union(*first.values())
    finally:
        context.try_shutdown()
        for process in processes:
            process.terminate()
        for process in processes:
            process.wait(timeout=20)


def test_the_replay_waits_for_exactly_the_topics_the_started_nodes_subscribe(
    tmp_path: Path,
) -> None:
    """Kinesthetic demo without --controller: only the interaction node (object poses), not
    wrench or tactile (nobody subscribes them); with --controller: the controller node's
    topics; a glove scene: the interaction and the action node. The truth is the ROS graph."""
    from support.kinesthetic_live import learned_setup

    kinesthetic = paths.bags_dir() / "kinesthetic_s1_demo0"
    children = run.build_children(parse_run("--bag", str(kinesthetic)))
    assert [c.name for c in children] == ["interaction_node", "replay"]
    wait = wait_topics(children)
    assert not {"/ft_sensor/wrench", "/tactile/pressure"} & set(wait)
    assert set(wait) == _live_subscriptions(children)

    setup = learned_setup(tmp_path)
    children = run.build_children(
        parse_run(
            *("--bag", str(setup.held_out_bag), "--scene", str(setup.scene_file)),
            *("--controller", str(setup.controller_file)),
        )
    )
    assert [c.name for c in children] == ["controller_node", "replay"]
    wait = wait_topics(children)
    assert setup.sim.scene.wrench_topic in wait
    assert set(wait) == _live_subscriptions(children)

    glove = paths.bags_dir() / "glove_s1"
    children = run.build_children(parse_run("--bag", str(glove)))
    assert [c.name for c in children] == ["interaction_node", "action_node", "replay"]
    assert set(wait_topics(children)) == _live_subscriptions(children)
