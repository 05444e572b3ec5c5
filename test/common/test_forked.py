"""Work beside the main line in a forked child (common.forked)."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from interaction_segmenter.common.forked import Beside, can_fork, shared_zeros

pytestmark = pytest.mark.process


def test_the_work_runs_in_another_process_and_writes_into_shared_arrays() -> None:
    out = shared_zeros((3, 4))
    flags = shared_zeros((3,), bool)

    def work() -> int:
        out[1] = np.arange(4.0)
        flags[2] = True
        return os.getpid()

    with Beside(work) as task:
        assert task.forked
        child = task.result()
    assert child != os.getpid()
    np.testing.assert_array_equal(out, [[0, 0, 0, 0], [0, 1, 2, 3], [0, 0, 0, 0]])
    np.testing.assert_array_equal(flags, [False, False, True])
    assert task.result() == child  # asked again: the same value, no second wait


def test_a_result_larger_than_the_pipe_buffer_comes_back_whole() -> None:
    with Beside(lambda: b"x" * (8 << 20)) as task:
        assert task.result() == b"x" * (8 << 20)


def test_the_childs_error_is_raised_in_the_parent_with_its_traceback() -> None:
    def work() -> None:
        raise KeyError("no such pair")

    with Beside(work) as task, pytest.raises(KeyError, match="no such pair") as error:
        task.result()
    assert any("in the worker process" in note for note in error.value.__notes__)


def test_a_child_killed_without_a_result_is_an_error_not_a_hang() -> None:
    def work() -> None:
        os.kill(os.getpid(), signal.SIGKILL)

    with Beside(work) as task, pytest.raises(RuntimeError, match="ended without a result"):
        task.result()


def test_leaving_the_block_early_stops_the_child() -> None:
    started = time.perf_counter()
    with (
        pytest.raises(ValueError, match="main line failed"),
        Beside(lambda: time.sleep(60)) as task,
    ):
        child = task._pid
        raise ValueError("main line failed")
    assert time.perf_counter() - started < 10
    with pytest.raises(ChildProcessError):
        os.waitpid(child, os.WNOHANG)  # reaped already: no zombie left behind


def test_without_fork_the_work_runs_here_when_its_result_is_asked_for() -> None:
    calls: list[int] = []
    with Beside(lambda: calls.append(os.getpid()) or 7, fork=False) as task:
        assert not task.forked and calls == []
        assert task.result() == 7
    assert calls == [os.getpid()]


def test_a_process_running_other_threads_does_not_fork() -> None:
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert not can_fork()
        with Beside(os.getpid) as task:
            assert not task.forked and task.result() == os.getpid()
    finally:
        stop.set()
        thread.join()
    assert can_fork()


def test_a_failed_work_is_not_run_again() -> None:
    calls: list[int] = []

    def work() -> None:
        calls.append(1)
        raise ValueError("once")

    for fork in (True, False):
        with Beside(work, fork=fork) as task:
            for _ in range(2):
                with pytest.raises(ValueError, match="once"):
                    task.result()
    assert calls == [1]  # the forked run appended in the child's memory, not here
