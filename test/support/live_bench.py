"""One case of the live benchmark: a bag replayed into the interaction node as `make demo` and
`interaction-segmenter run --scene` start it (shipped config, every output on), from a given
source tree (this one, or a baseline worktree), with or without a CPU-bound process on the
second core. Returns the figures the benchmark prints.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from interaction_segmenter.phases.recorder import PhaseRecorder
from interaction_segmenter.ros.graph import BackgroundSpinner
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
BUSY_LOOP = "import os\nos.sched_setaffinity(0, {os.cpu_count() - 1})\nwhile True:\n    pass\n"


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime + stime


def child_pids(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


@dataclass
class CaseResult:
    health: dict[str, str]  # the node's last /diagnostics report
    published: int  # interaction_phases messages received
    cpu_share: float  # node CPU seconds / replay wall seconds
    wall_s: float

    def value(self, key: str) -> str:
        return self.health.get(key, "-")


def wait_until(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"live benchmark: timed out waiting for {what}")
        time.sleep(0.02)


def run_case(
    tree: Path, bag: Path, scene: Path, topics: list[str], rate: float, busy: bool
) -> CaseResult:
    env = isolated_ros_env(PYTHONPATH=str(tree))
    suite = [VENV_PYTHON, "-m", "interaction_segmenter.cli", "run", "--scene", str(scene)]
    replay = [VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay", str(bag), "--quiet"]
    replay += ["--rate", repr(rate), "--wait-for-subscribers", "60", "--wait-topics", *topics]
    context = joined_context(env)
    recorder = PhaseRecorder("live_bench_recorder", context=context)
    spinner = BackgroundSpinner(recorder, context)
    loader = None
    nodes = subprocess.Popen(
        suite, env=env, cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        wait_until(lambda: recorder.matched() or nodes.poll() is not None, 120, "the node")
        assert nodes.poll() is None, f"the node suite of {tree} exited"
        wait_until(lambda: bool(child_pids(nodes.pid)), 30, "the node's process")
        node_pid = child_pids(nodes.pid)[0]
        if busy:
            loader = subprocess.Popen([VENV_PYTHON, "-c", BUSY_LOOP])
        cpu_start, wall_start = cpu_seconds(node_pid), time.monotonic()
        code = subprocess.call(
            replay, env=env, cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        assert code == 0, f"the replay exited with {code}"
        cpu, wall = cpu_seconds(node_pid) - cpu_start, time.monotonic() - wall_start
        done = time.monotonic()
        wait_until(lambda: recorder.quiet_since(0.5), 120, "the node's output to drain")
        wait_until(lambda: recorder.health_received_after(done + 0.5), 30, "a last report")
        return CaseResult(dict(recorder.health), len(recorder.phases), cpu / wall, wall)
    finally:
        if loader is not None:
            loader.kill()
            loader.wait()
        if nodes.poll() is None:
            nodes.send_signal(signal.SIGINT)
        try:
            nodes.wait(timeout=30)
        except subprocess.TimeoutExpired:
            nodes.kill()
            nodes.wait()
        spinner.stop()
        context.try_shutdown()
