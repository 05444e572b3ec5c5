"""`interaction-segmenter run`: process supervision, replay wiring and the launch file.

The supervision tests run the real `run` command with its node list replaced by small test
nodes (support/tiny_node.py through support/run_harness.py): they check what the nodes saw
(parameters, replayed messages, /clock), how each ended, and that no child outlives `run`.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import pytest
from support.bags import write_bag
from support.ros_env import REPO, VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.commands import run
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError

pytestmark = pytest.mark.ros

HARNESS = str(REPO / "test" / "support" / "run_harness.py")
LAUNCH_FILE = REPO / "launch" / "interaction_segmenter.launch.py"
NS = 1_000_000_000
START_NS = 1_700_000_000 * NS
SCENE = 'rate_hz: 50\npose_topic: "/mocap/{body}/pose"\nobjects: [cup, plate]\n'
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


# -- the command lines `run` builds (no processes) ---------------------------------------------


def parse_run(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    run.configure(parser)
    return parser.parse_args(argv)


def test_the_real_suite_runs_the_interaction_node_with_its_config_and_the_replay(
    tmp_path: Path,
) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    write_bag(tmp_path / "bag", ["/mocap/cup/pose", "/other"], [START_NS])
    params = tmp_path / "mine.yaml"
    params.write_text("interaction_node:\n  ros__parameters:\n    vote_rule: any\n")
    children = run.build_children(
        parse_run("--bag", str(tmp_path / "bag"), "--rate", "0.5", "--params-file", str(params))
    )
    node, replay = children
    assert node.name == "interaction_node" and not node.is_replay
    assert node.command == (
        sys.executable,
        *("-m", "interaction_segmenter.phases.node", "--ros-args"),
        *("-r", "__node:=interaction_node"),
        *("--params-file", str(paths.config_path("interaction_node.yaml"))),
        *("--params-file", str(params)),
        *("-p", f"scene_file:={tmp_path / 'scene.yaml'}"),
        *("-p", "use_sim_time:=true"),
    )
    assert replay.is_replay
    assert replay.command == (
        sys.executable,
        *("-m", "interaction_segmenter.cli", "replay", str(tmp_path / "bag")),
        *("--rate", "0.5", "--wait-for-subscribers", repr(run.REPLAY_WAIT_S)),
        *("--wait-topics", "/mocap/cup/pose"),  # the scene's topics that the bag has
    )


def test_without_a_bag_the_nodes_run_on_wall_time_with_the_given_scene(tmp_path: Path) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    (node,) = run.build_children(parse_run("--scene", str(tmp_path / "scene.yaml")))
    assert node.command[-2:] == ("-p", f"scene_file:={tmp_path / 'scene.yaml'}")
    assert "use_sim_time:=true" not in node.command


def test_without_scene_or_bag_the_node_keeps_the_scene_of_its_parameter_file() -> None:
    (node,) = run.build_children(parse_run())
    assert node.command[-2:] == ("--params-file", str(paths.config_path("interaction_node.yaml")))


def test_loop_is_passed_on_to_the_replay(tmp_path: Path) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    write_bag(tmp_path / "bag", ["/mocap/cup/pose"], [START_NS])
    _node, replay = run.build_children(parse_run("--bag", str(tmp_path / "bag"), "--loop"))
    assert replay.command[-1] == "--loop" and "--rate" in replay.command


@pytest.mark.parametrize(
    ("make", "argv", "message"),
    [
        ("bag", ["--bag", "{tmp}/bag"], "no scene file next to the bag"),
        ("bag+scene", ["--bag", "{tmp}/bag", "--scene", "{tmp}/nope.yaml"], "no such scene file"),
        (
            "scene",
            ["--scene", "{tmp}/scene.yaml", "--params-file", "{tmp}/x.yaml"],
            "no such parameter file",
        ),
        ("bag+scene", ["--bag", "{tmp}/missing"], "no such bag"),
        ("other-bag+scene", ["--bag", "{tmp}/bag"], "none of the scene's topics"),
        ("bag+scene", ["--bag", "{tmp}/bag", "--rate", "0"], "--rate must be > 0"),
    ],
)
def test_bad_run_options_are_clear_errors_before_anything_starts(
    tmp_path: Path, make: str, argv: list[str], message: str
) -> None:
    if "scene" in make:
        (tmp_path / "scene.yaml").write_text(SCENE)
    if make.startswith("bag"):
        write_bag(tmp_path / "bag", ["/mocap/cup/pose"], [START_NS])
    if make.startswith("other-bag"):
        write_bag(tmp_path / "bag", ["/elsewhere"], [START_NS])
    args = parse_run(*(a.format(tmp=tmp_path) for a in argv))
    with pytest.raises(UserFacingError, match=re.escape(message)):
        run.build_children(args)


@pytest.mark.parametrize(
    ("present", "found"),
    [
        (["demo.scene.yaml", "demo/scene.yaml", "scene.yaml"], "demo.scene.yaml"),
        (["demo/scene.yaml", "scene.yaml"], "demo/scene.yaml"),
        (["scene.yaml", "other.scene.yaml"], "scene.yaml"),
    ],
)
def test_the_scene_next_to_the_bag_is_found_in_order(
    tmp_path: Path, present: list[str], found: str
) -> None:
    write_bag(tmp_path / "demo", ["/mocap/cup/pose"], [START_NS])
    for name in present:
        (tmp_path / name).write_text(SCENE)
    assert run.default_scene_for(tmp_path / "demo") == tmp_path / found


@pytest.mark.parametrize("option", [["--rate", "2"], ["--loop"], ["--stop-after-replay"]])
def test_replay_options_without_a_bag_are_an_error(tmp_path: Path, option: list[str]) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    with pytest.raises(UserFacingError, match=f"{option[0]} only apply with --bag"):
        run.build_children(parse_run("--scene", str(tmp_path / "scene.yaml"), *option))


# -- the launch file (launch_ros is not installed here: parse it, run it on recording stubs) --


class _Recorded:
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: dict[str, str]) -> str:
        return context[self.name]


def load_launch_file(monkeypatch: pytest.MonkeyPatch, share: Path) -> types.ModuleType:
    """Import the launch file with launch / launch_ros replaced by recording stand-ins."""
    stubs = {
        "launch": {"LaunchContext": dict, "LaunchDescription": _Recorded},
        "launch.actions": {
            name: _Recorded
            for name in (
                "DeclareLaunchArgument",
                "ExecuteProcess",
                "OpaqueFunction",
                "EmitEvent",
                "RegisterEventHandler",
            )
        },
        "launch.events": {"matches_action": lambda action: action},
        "launch.substitutions": {"LaunchConfiguration": _LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": _Recorded, "LifecycleNode": _Recorded},
        # controller_node's lifecycle wiring (checked in test/control/test_launch_lifecycle.py)
        "launch_ros.event_handlers": {"OnStateTransition": _Recorded},
        "launch_ros.events": {},
        "launch_ros.events.lifecycle": {"ChangeState": _Recorded},
        "ament_index_python.packages": {"get_package_share_directory": lambda _pkg: str(share)},
    }
    for module_name, attributes in stubs.items():
        module = types.ModuleType(module_name)
        for attribute, value in attributes.items():
            setattr(module, attribute, value)
        monkeypatch.setitem(sys.modules, module_name, module)
    spec = importlib.util.spec_from_file_location("interaction_segmenter_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_file_starts_the_suite_with_the_same_config_as_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    launch_file = load_launch_file(monkeypatch, share=paths.share_dir())
    description = launch_file.generate_launch_description()
    declared = [a.args[0] for a in description.args[0] if a.args]
    assert declared[:5] == ["scene_file", "params_file", "use_sim_time", "bag", "rate"]
    assert declared[5:] == ["namespace", "log_level", "remappings", "controller_file"]

    (tmp_path / "scene.yaml").write_text(SCENE)
    write_bag(tmp_path / "bag", ["/mocap/cup/pose"], [START_NS])
    params = tmp_path / "mine.yaml"
    params.write_text("{}\n")
    context = {
        "scene_file": "",
        "params_file": str(params),
        "use_sim_time": "auto",
        "bag": str(tmp_path / "bag"),
        "rate": "2.0",
        "namespace": "",
        "log_level": "info",
        "remappings": "",
        "controller_file": "",
    }
    node, replay = launch_file.launch_setup(context)
    expected, _replay = run.build_children(
        parse_run("--bag", str(tmp_path / "bag"), "--params-file", str(params))
    )
    assert node.kwargs["package"] == "interaction_segmenter"
    assert node.kwargs["name"] == expected.name == run.SUITE[0].name
    assert node.kwargs["executable"] == run.SUITE[0].executable
    # The same parameter sources in the same order as `run`'s command line.
    files = [p for p in node.kwargs["parameters"] if isinstance(p, str)]
    assert files == [
        expected.command[i + 1] for i, a in enumerate(expected.command) if a == "--params-file"
    ]
    overrides = node.kwargs["parameters"][-1]
    assert overrides == {"use_sim_time": True, "scene_file": str(tmp_path / "scene.yaml")}
    assert Path(replay.kwargs["cmd"][0]).name == "interaction-segmenter"
    assert replay.kwargs["cmd"][1:5] == [
        "replay",
        str(tmp_path / "bag"),
        "--rate",
        "2.0",
    ]
    wait_topics = replay.kwargs["cmd"][replay.kwargs["cmd"].index("--wait-topics") + 1 :]
    assert wait_topics == ["/mocap/cup/pose", "/mocap/plate/pose"]  # the scene's topics

    live = launch_file.launch_setup(dict(context, bag="", params_file=""))
    assert len(live) == len(run.SUITE)
    assert live[0].kwargs["parameters"][-1] == {"use_sim_time": False}


def test_launch_file_takes_namespace_remaps_log_level_and_the_install_scripts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    launch_file = load_launch_file(monkeypatch, share=paths.share_dir())
    # A colcon install puts console scripts in <prefix>/lib/<package>, not on PATH.
    script = tmp_path / "lib" / "interaction_segmenter" / "interaction-segmenter"
    script.parent.mkdir(parents=True)
    script.write_text("#!/bin/sh\n")
    script.chmod(0o755)
    monkeypatch.setattr(
        sys.modules["ament_index_python.packages"],
        "get_package_prefix",
        lambda _pkg: str(tmp_path),
        raising=False,
    )
    assert launch_file.package_executable("interaction-segmenter") == str(script)
    (tmp_path / "scene.yaml").write_text(SCENE)
    context = {
        "scene_file": str(tmp_path / "scene.yaml"),
        "params_file": "",
        "use_sim_time": "false",
        "bag": "",
        "rate": "1.0",
        "namespace": "lab1",
        "log_level": "debug",
        "remappings": "/mocap/cup/pose:=/vrpn/cup/pose, /diagnostics:=/lab1/diagnostics",
        "controller_file": "",
    }
    (node,) = launch_file.launch_setup(context)
    assert node.kwargs["namespace"] == "lab1"
    assert node.kwargs["remappings"] == [
        ("/mocap/cup/pose", "/vrpn/cup/pose"),
        ("/diagnostics", "/lab1/diagnostics"),
    ]
    assert node.kwargs["arguments"] == ["--ros-args", "--log-level", "debug"]
    with pytest.raises(ValueError, match="not from:=to"):
        launch_file.launch_setup(dict(context, remappings="/a=/b"))


def test_package_xml_lists_every_runtime_dependency_the_code_imports() -> None:
    """Third-party modules imported by the package, mapped to their rosdep keys."""
    rosdep_key = {
        "numpy": "python3-numpy",
        "scipy": "python3-scipy",
        "yaml": "python3-yaml",
        "matplotlib": "python3-matplotlib",
        "tqdm": "python3-tqdm",
        "sklearn": "python3-sklearn",
    }
    # pip-installed, said in package.xml and the README; threadpoolctl has no rosdep key
    # (python3-sklearn depends on it); c3d, pympi (pympi-ling) and foxglove (foxglove-sdk)
    # are imported only by `import`, `labels` and the Foxglove bridge.
    no_rosdep_key = {"rosbags", "backports", "dtaidistance", "hmmlearn", "numba"}
    no_rosdep_key |= {"threadpoolctl", "c3d", "pympi", "foxglove"}
    # The standard library's zstd from Python 3.14 (io/mcap_file.py; backports.zstd before).
    no_rosdep_key |= {"compression"}
    # Optional: imported only by `analyze --scheduler` (setup.py extra "cluster").
    no_rosdep_key |= {"distributed"}
    tree = ElementTree.parse(REPO / "package.xml")
    declared = {e.text for e in tree.getroot() if e.tag in ("exec_depend", "depend")}
    imported: set[str] = set()
    for source in (REPO / "interaction_segmenter").rglob("*.py"):
        for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                imported |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                imported.add(node.module.split(".")[0])
    third_party = {
        name
        for name in imported - set(sys.stdlib_module_names) - {"interaction_segmenter"}
        if name not in no_rosdep_key
    }
    missing = sorted(name for name in third_party if rosdep_key.get(name, name) not in declared)
    assert missing == [], f"package.xml lacks exec_depend for: {missing}"


# -- which nodes start, and which topics the replay waits for ---------------------------------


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


def _wait_topics(children: list[run.ChildSpec]) -> list[str]:
    replay = children[-1]
    assert replay.is_replay
    return list(replay.command[replay.command.index("--wait-topics") + 1 :])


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
    wait = _wait_topics(children)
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
    wait = _wait_topics(children)
    assert setup.sim.scene.wrench_topic in wait
    assert set(wait) == _live_subscriptions(children)

    glove = paths.bags_dir() / "glove_s1"
    children = run.build_children(parse_run("--bag", str(glove)))
    assert [c.name for c in children] == ["interaction_node", "action_node", "replay"]
    assert set(_wait_topics(children)) == _live_subscriptions(children)


def test_launch_file_starts_the_nodes_run_starts_for_every_kind_of_scene(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Assembly, glove and kinesthetic scenes, with and without a controller file: the same
    node names, executables, parameter files and wait topics as `run`."""
    from support.kinesthetic_live import learned_setup

    launch_file = load_launch_file(monkeypatch, share=paths.share_dir())
    setup = learned_setup(tmp_path)
    bags = paths.bags_dir()
    cases = [
        (bags / "assembly_demo", None),
        (bags / "glove_s1", None),
        (bags / "kinesthetic_s1_demo0", None),
        (setup.held_out_bag, setup.controller_file),
    ]
    for bag, controller in cases:
        scene = setup.scene_file if controller else run.default_scene_for(bag)
        argv = ["--bag", str(bag), "--scene", str(scene)]
        if controller:
            argv += ["--controller", str(controller)]
        expected = run.build_children(parse_run(*argv))
        context = {
            "scene_file": str(scene),
            "params_file": "",
            "use_sim_time": "auto",
            "bag": str(bag),
            "rate": "1.0",
            "namespace": "",
            "log_level": "info",
            "remappings": "",
            "controller_file": str(controller or ""),
        }
        *actions, replay = launch_file.launch_setup(context)
        nodes = [a for a in actions if "executable" in a.kwargs]  # not the lifecycle events
        assert [n.kwargs["name"] for n in nodes] == [c.name for c in expected[:-1]], bag
        for node, child in zip(nodes, expected[:-1], strict=True):
            suite_node = next(
                n for n in (*run.SUITE, run.GLOVE_NODE, run.CONTROLLER_NODE) if n.name == child.name
            )
            assert node.kwargs["executable"] == suite_node.executable
            files = [p for p in node.kwargs["parameters"] if isinstance(p, str)]
            assert files == [
                child.command[i + 1] for i, a in enumerate(child.command) if a == "--params-file"
            ]
            # the dictionaries in order (controller_node's ends with autostart: false, the
            # launch drives its lifecycle)
            overrides = {
                k: v for p in node.kwargs["parameters"] if isinstance(p, dict) for k, v in p.items()
            }
            if child.name == "controller_node":
                assert overrides["controller_file"] == str(controller)
                assert overrides["autostart"] is False
                assert f"controller_file:={controller}" in child.command
        launch_wait = replay.kwargs["cmd"][replay.kwargs["cmd"].index("--wait-topics") + 1 :]
        assert launch_wait == _wait_topics(expected), bag  # every one is in these bags
