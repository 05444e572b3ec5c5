"""`interaction-segmenter run`: start the node suite, each node in its own process.

This does what `launch/interaction_segmenter.launch.py` does on a full ROS install (the launch
wheels are not available everywhere): every node of `SUITE` runs as
``python -m <module> --ros-args -r __node:=<name> --params-file <config/...> ...``, plus a
replay of `--bag` (with ``use_sim_time:=true`` for the nodes). Child output is prefixed with
the child's name.

Stopping: Ctrl-C or SIGTERM sends SIGINT to every child, then SIGTERM to those still running
after `--stop-timeout`, then SIGKILL after another `--stop-timeout`; a second Ctrl-C skips to
the next step. When a node exits on its own (or the replay fails) the others are stopped the
same way and the exit code names the child that ended.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import IO, TextIO

from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import Scene

EXIT_OK = 0
EXIT_CHILD_BASE = 10  # exit code 10 + i: child i (in start order) ended and the suite stopped
REPLAY_NAME = "replay"
REPLAY_WAIT_S = 30.0  # how long the replay waits for the nodes to subscribe before it plays
PR_SET_PDEATHSIG = 1  # linux/prctl.h


@dataclass(frozen=True)
class SuiteNode:
    """One node of the suite; the launch file starts the same nodes."""

    name: str  # ROS node name (-r __node:=name); prefixes the node's output
    module: str  # Python module with main(), run as `python -m module`
    executable: str  # console script the launch file starts (setup.py console_scripts)
    config: str | Path  # parameter file: a file name under the shipped config/, or a path
    # What the node subscribes to (the replay waits only for those topics): "poses" (the pose
    # topics of the pair bodies, or tf_topic), "glove" (the glove and its hand's and objects'
    # poses) or "controller" (end effector, the controller's objects, wrench, tactile).
    inputs: str = "poses"

    def params_file(self) -> Path:
        config = Path(self.config)
        return config if config.is_absolute() else paths.config_path(str(config))


# Started by --controller (with -p controller_file:=...), beside the suite.
CONTROLLER_NODE = SuiteNode(
    name="controller_node",
    module="interaction_segmenter.control.node",
    executable="controller_node",
    config="controller_node.yaml",
    inputs="controller",
)

# The node suite. The launch file takes its nodes from `suite_for` too (a test compares the
# two for every kind of scene).
SUITE: tuple[SuiteNode, ...] = (
    SuiteNode(
        name="interaction_node",
        module="interaction_segmenter.phases.node",
        executable="interaction_node",
        config="interaction_node.yaml",
    ),
)


# Started besides SUITE when the scene has a data glove (joint_state_topic): the CLM action
# node (issue 9), by `suite_for`.
GLOVE_NODE = SuiteNode(
    name="action_node",
    module="interaction_segmenter.actions.node",
    executable="action_node",
    config="action_node.yaml",
    inputs="glove",
)


@dataclass(frozen=True)
class ChildSpec:
    name: str
    command: tuple[str, ...]
    is_replay: bool = False  # a replay that ends with 0 has finished, it did not fail


EPILOG = f"""\
Without --bag the nodes listen to the live topics of the scene (e.g. from a mocap driver).
With --bag the bag is replayed (as `interaction-segmenter replay`) once the nodes subscribe,
and the nodes run with use_sim_time:=true; the scene defaults to the one next to the bag
(NAME.scene.yaml beside it, or scene.yaml inside its folder or beside it).
--params-file is given to every node after its shipped config/ file, so it overrides only
the parameters it sets (sections are keyed by node name: {", ".join(n.name for n in SUITE)}).

exit codes: 0 stopped by Ctrl-C / SIGTERM (or after the replay with --stop-after-replay);
2 bad option or file; {EXIT_CHILD_BASE}+i the i-th child listed at start (0 = first) ended on
its own, and the others were stopped.
"""


def configure(parser: argparse.ArgumentParser) -> None:
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--scene", type=Path, help="scene YAML (default: the one by the bag)")
    parser.add_argument("--bag", type=Path, help="replay this bag into the nodes")
    parser.add_argument("--rate", type=float, help="replay speed factor (default 1)")
    parser.add_argument("--loop", action="store_true", help="replay the bag until stopped")
    parser.add_argument(
        "--params-file", type=Path, help="ROS parameter YAML overriding the shipped config"
    )
    parser.add_argument(
        "--controller",
        type=Path,
        help="controller.json (learn-controller): start controller_node with it; the "
        "interaction node then runs only when the scene has hands",
    )
    parser.add_argument(
        "--stop-after-replay",
        action="store_true",
        help="stop the suite when the replay has finished (default: nodes keep running)",
    )
    parser.add_argument(
        "--stop-timeout",
        type=float,
        default=10.0,
        metavar="SECONDS",
        help="how long children get after SIGINT, and again after SIGTERM (default 10)",
    )
    parser.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=8765,
        metavar="PORT",
        help="also serve the graph to Foxglove on ws://127.0.0.1:PORT (default 8765)",
    )


def suite_for(
    scene: Scene | None, controller: Path | None, suite: Sequence[SuiteNode] = SUITE
) -> list[SuiteNode]:
    """The nodes started for `scene`: the suite, the action node when the scene has a glove,
    the controller node with a controller file (and then the interaction node only when the
    scene has hands). `run` and the launch file both start these."""
    nodes = list(suite)
    if scene is not None and scene.joint_state_topic and suite is SUITE:
        nodes.append(GLOVE_NODE)
    if controller is not None:
        if scene is not None and not scene.hands:
            nodes = [node for node in nodes if node.name != "interaction_node"]
        nodes.append(CONTROLLER_NODE)
    return nodes


def subscribed_topics(node: SuiteNode, scene: Scene, controller: Path | None = None) -> list[str]:
    """The topics `node` subscribes to for `scene` (as its node.py does)."""
    if node.inputs == "poses":
        if scene.tf_topic:
            return [scene.tf_topic]
        return [scene.topic_of(body) for body in scene.bodies]
    if node.inputs == "glove":
        from interaction_segmenter.actions.recording import glove_bodies

        glove = glove_bodies(scene)
        bodies = [glove.hand, *glove.objects]
        return [glove.joint_state_topic, *(scene.topic_of(body) for body in bodies)]
    if node.inputs == "controller":
        from interaction_segmenter.control.model_file import load_controller

        objects = load_controller(controller).features.objects if controller else ()
        bodies = [b for b in (scene.end_effector, *objects) if b]
        streams = [t for t in (scene.wrench_topic, scene.tactile_topic) if t]
        return [*(scene.topic_of(body) for body in bodies), *streams]
    raise ValueError(f"{node.name}: unknown inputs {node.inputs!r}")


def scene_topics(
    scene: Scene, nodes: Sequence[SuiteNode] = SUITE, controller: Path | None = None
) -> list[str]:
    """The topics that `nodes` subscribe to for `scene`, each once, in order."""
    topics = (t for node in nodes for t in subscribed_topics(node, scene, controller))
    return list(dict.fromkeys(topics))


def default_scene_for(bag: Path) -> Path:
    """The scene file next to a bag (`io.scene.scene_next_to`)."""
    from interaction_segmenter.io.scene import scene_next_to

    return scene_next_to(bag)


def _bag_topics(bag: Path) -> list[str]:
    from interaction_segmenter.io.bag_source import describe_bag, open_bag

    reader = open_bag(bag)
    try:
        return [topic.name for topic in describe_bag(reader, bag).topics]
    finally:
        reader.close()


def node_command(
    node: SuiteNode, scene: Path | None, params_file: Path | None, use_sim_time: bool
) -> tuple[str, ...]:
    command = [sys.executable, "-m", node.module, "--ros-args", "-r", f"__node:={node.name}"]
    command += ["--params-file", str(node.params_file())]
    if params_file is not None:
        command += ["--params-file", str(params_file)]
    if scene is not None:
        command += ["-p", f"scene_file:={scene}"]
    if use_sim_time:
        command += ["-p", "use_sim_time:=true"]
    return tuple(command)


FOXGLOVE_NAME = "foxglove"


def replay_command(
    bag: Path, rate: float, loop: bool, wait_topics: Sequence[str]
) -> tuple[str, ...]:
    command = [sys.executable, "-m", "interaction_segmenter.cli", "replay", str(bag)]
    command += ["--rate", repr(rate), "--wait-for-subscribers", repr(REPLAY_WAIT_S)]
    if wait_topics:
        command += ["--wait-topics", *wait_topics]
    if loop:
        command.append("--loop")
    return tuple(command)


def build_children(args: argparse.Namespace, suite: Sequence[SuiteNode] = SUITE) -> list[ChildSpec]:
    """The processes `run` starts for `args`; every input file is checked first."""
    from interaction_segmenter.io.scene import load_scene

    rate = 1.0 if args.rate is None else args.rate
    if not rate > 0:
        raise UserFacingError(f"--rate must be > 0, got {rate}")
    if not args.stop_timeout > 0:
        raise UserFacingError(f"--stop-timeout must be > 0, got {args.stop_timeout}")
    bag = args.bag.resolve() if args.bag is not None else None
    if bag is None:
        given = {
            "--rate": args.rate is not None,
            "--loop": args.loop,
            "--stop-after-replay": args.stop_after_replay,
        }
        replay_only = [option for option, used in given.items() if used]
        if replay_only:
            raise UserFacingError(f"{', '.join(replay_only)} only apply with --bag")
    scene_file = args.scene
    if scene_file is None and bag is not None:
        scene_file = default_scene_for(bag)
    scene = None
    if scene_file is not None:
        scene_file = scene_file.resolve()
        if not scene_file.is_file():
            raise UserFacingError(f"{scene_file}: no such scene file")
        scene = load_scene(scene_file)
    params_file = args.params_file.resolve() if args.params_file is not None else None
    if params_file is not None and not params_file.is_file():
        raise UserFacingError(f"{params_file}: no such parameter file")
    controller = getattr(args, "controller", None)
    if controller is not None:
        controller = controller.resolve()
        if not controller.is_file():
            raise UserFacingError(f"{controller}: no such controller file")
        if scene is None:
            raise UserFacingError("--controller needs a scene (--scene, or the one by --bag)")
    nodes = suite_for(scene, controller, suite)
    for node in nodes:
        if not node.params_file().is_file():
            raise UserFacingError(f"{node.params_file()}: the config of {node.name} is missing")
    children = []
    for node in nodes:
        command = node_command(node, scene_file, params_file, bag is not None)
        if node is CONTROLLER_NODE:
            command = (*command, "-p", f"controller_file:={controller}")
        children.append(ChildSpec(node.name, command))
    port = getattr(args, "foxglove", None)
    if port is not None:
        if not 0 <= port <= 65535:
            raise UserFacingError(f"--foxglove {port}: a port from 0 to 65535")
        command = (sys.executable, "-m", "interaction_segmenter.cli", "foxglove", "--port")
        children.append(ChildSpec(FOXGLOVE_NAME, (*command, str(port))))
    if bag is not None:
        recorded = _bag_topics(bag)
        # Only the topics a started node subscribes to: the replay waits for their subscribers.
        wanted = scene_topics(scene, nodes, controller) if scene is not None else []
        listened = [topic for topic in wanted if topic in recorded]
        if scene is not None and not listened:
            raise UserFacingError(
                f"{bag}: the bag has none of the scene's topics ({', '.join(wanted)}); "
                f"its topics: {', '.join(recorded) or '(none)'}"
            )
        children.append(
            ChildSpec(REPLAY_NAME, replay_command(bag, rate, args.loop, listened), True)
        )
    return children


# -- supervision -----------------------------------------------------------------------------


def _death_signal_setter() -> Callable[[], None] | None:
    """A pre-exec hook that makes the child get SIGTERM when the supervisor dies (Linux).

    Our children lead their own process groups, so without it a supervisor killed with
    SIGKILL would leave them running. libc is loaded here, in the parent, not after fork.
    """
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None

    def set_death_signal() -> None:
        prctl(PR_SET_PDEATHSIG, signal.SIGTERM)

    return set_death_signal


@dataclass
class _Child:
    spec: ChildSpec
    index: int
    process: subprocess.Popen[bytes]
    pumps: list[threading.Thread] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.spec.name


class Supervisor:
    """Starts the children, relays their output and stops them all (see the module doc)."""

    def __init__(
        self,
        children: Sequence[ChildSpec],
        stop_timeout_s: float = 10.0,
        stop_after_replay: bool = False,
        out: TextIO = sys.stdout,
        err: TextIO = sys.stderr,
    ) -> None:
        self.specs = list(children)
        self.stop_timeout_s = stop_timeout_s
        self.stop_after_replay = stop_after_replay
        self.out = out
        self.err = err
        self._write_lock = threading.Lock()
        self._wake = threading.Event()
        self._signals: list[int] = []
        self.children: list[_Child] = []

    def say(self, text: str) -> None:
        with self._write_lock:
            self.err.write(f"run: {text}\n")
            self.err.flush()

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self._signals.append(signum)
        self._wake.set()

    def _pump(self, name: str, pipe: IO[bytes], stream: TextIO) -> None:
        for line in iter(pipe.readline, b""):
            text = line.decode("utf-8", errors="replace").rstrip("\n")
            with self._write_lock:
                stream.write(f"[{name}] {text}\n")
                stream.flush()
        pipe.close()

    def _start(self) -> None:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        pre_exec = _death_signal_setter()
        # Every child is started before any output thread exists (fork with threads is unsafe
        # for preexec_fn). Each child leads its own process group: a terminal Ctrl-C reaches
        # only us, and we stop the children in order.
        for index, spec in enumerate(self.specs):
            try:
                process = subprocess.Popen(
                    spec.command,
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    env=env,
                    start_new_session=True,
                    preexec_fn=pre_exec,
                )
            except OSError as error:
                self._stop_all()  # the ones already started
                raise UserFacingError(
                    f"cannot start {spec.name} ({spec.command[0]}): {error}"
                ) from error
            self.children.append(_Child(spec, index, process))
            self.say(f"started {spec.name} (child {index}, pid {process.pid})")
        for child in self.children:
            assert child.process.stdout is not None and child.process.stderr is not None
            for pipe, stream in (
                (child.process.stdout, self.out),
                (child.process.stderr, self.err),
            ):
                pump = threading.Thread(
                    target=self._pump, args=(child.name, pipe, stream), daemon=True
                )
                pump.start()
                child.pumps.append(pump)

    def _running(self) -> list[_Child]:
        return [c for c in self.children if c.process.poll() is None]

    def _signal(self, child: _Child, signum: int) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(child.process.pid, signum)

    def _stop_all(self) -> None:
        """SIGINT, then SIGTERM, then SIGKILL: each step waits stop_timeout_s (or a new signal)."""
        steps = ((signal.SIGINT, self.stop_timeout_s), (signal.SIGTERM, self.stop_timeout_s))
        for signum, timeout in steps:
            running = self._running()
            if not running:
                return
            if signum != signal.SIGINT:
                names = ", ".join(c.name for c in running)
                self.say(f"still running after {self.stop_timeout_s:g} s: {names}; sending SIGTERM")
            for child in running:
                self._signal(child, signum)
            seen_signals = len(self._signals)
            deadline = time.monotonic() + timeout
            while self._running() and time.monotonic() < deadline:
                if len(self._signals) > seen_signals:  # asked again: skip to the next step
                    break
                self._wake.clear()
                self._wake.wait(0.05)
        running = self._running()
        if running:
            self.say(f"killing {', '.join(c.name for c in running)} (SIGKILL)")
            for child in running:
                self._signal(child, signal.SIGKILL)
                child.process.wait()

    def _describe_exit(self, child: _Child) -> str:
        code = child.process.returncode
        if code is not None and code < 0:
            return f"{child.name} ended by {signal.Signals(-code).name}"
        return f"{child.name} exited with code {code}"

    def run(self) -> int:
        previous = {
            sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)
        }
        try:
            self._start()
            code = self._watch()
            self._stop_all()
            for child in self.children:
                for pump in child.pumps:
                    pump.join(timeout=2)
            for child in self.children:
                self.say(self._describe_exit(child))
            return code
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _watch(self) -> int:
        """Wait for a signal or for a child to end; returns the exit code of the suite."""
        replay_done = False
        while True:
            if self._signals:
                self.say(f"{signal.Signals(self._signals[0]).name}: stopping every child")
                return EXIT_OK
            for child in self.children:
                code = child.process.poll()
                if code is None:
                    continue
                if child.spec.is_replay and code == 0:
                    if replay_done:
                        continue
                    replay_done = True
                    if self.stop_after_replay:
                        self.say("replay finished; stopping the nodes")
                        self._wake.wait(1.0)  # let the nodes handle the last messages
                        return EXIT_OK
                    self.say("replay finished; the nodes keep running (Ctrl-C stops them)")
                    continue
                self.say(f"{self._describe_exit(child)}; stopping the others")
                return EXIT_CHILD_BASE + child.index
            self._wake.clear()
            self._wake.wait(0.1)


def run(args: argparse.Namespace, suite: Sequence[SuiteNode] = SUITE) -> int:
    children = build_children(args, suite)
    if args.bag is not None:
        # A replay into the suite is a graph of its own: keep other replays and nodes on this
        # machine out of it (live, the suite stays on the caller's domain, with the drivers).
        from interaction_segmenter.ros.graph import isolated_env

        env, note = isolated_env(dict(os.environ))
        os.environ.update(env)
        print(f"run: {note}", file=sys.stderr)
    supervisor = Supervisor(children, args.stop_timeout, args.stop_after_replay)
    return supervisor.run()
