"""Work beside the main line in a forked process that writes into shared arrays.

Offline analysis splits its pairs over the machine's cores. A forked child starts in
milliseconds with the parent's arrays already in place (copy-on-write), where a spawned
worker would import numpy again and be sent the whole recording; its outputs go straight into
arrays in anonymous shared memory, so nothing large is pickled. Only small results (and
errors) come back through a pipe. Where the platform has no fork, the work runs in this
process when its result is asked for: the outcome is the same, only slower.
"""

from __future__ import annotations

import mmap
import os
import pickle
import signal
import threading
import traceback
from collections.abc import Callable
from types import TracebackType
from typing import Any, Generic, TypeVar, cast

import numpy as np

T = TypeVar("T")


def can_fork() -> bool:
    """Fork is there, and this process runs one thread: a child forked from a threaded
    process may inherit a lock another thread held (Python deprecates that), so work is then
    done here instead."""
    return hasattr(os, "fork") and threading.active_count() == 1


def shared_zeros(shape: tuple[int, ...], dtype: Any = np.float64) -> np.ndarray:
    """A zeroed array in anonymous shared memory: what a forked child writes into it, the
    parent sees (and the other way round)."""
    count = int(np.prod(shape, dtype=np.int64))
    itemsize = np.dtype(dtype).itemsize
    buffer = mmap.mmap(-1, max(1, count * itemsize))  # MAP_SHARED | MAP_ANONYMOUS: zeroed
    return np.frombuffer(buffer, dtype=dtype, count=count).reshape(shape)


class Beside(Generic[T]):
    """`work()` run in a forked child from construction on (`fork=True` and fork available),
    or here when `result()` is first called. Use as a context manager: leaving the block
    without the result stops the child (an error of the main line must not leave it behind).
    """

    def __init__(self, work: Callable[[], T], fork: bool = True):
        self._work = work
        self._pid = 0
        self._pipe = -1
        self._outcome: tuple[bool, Any] | None = None  # (ok, value or error), once known
        self.forked = False
        if fork and can_fork():
            read, write = os.pipe()
            pid = os.fork()
            if pid == 0:  # the child: never returns into the caller's code
                os.close(read)
                _run_child(work, write)
            os.close(write)
            self._pid, self._pipe = pid, read
            self.forked = True

    def result(self) -> T:
        """The work's return value; the child's error is raised here, as it was raised there
        (and again at every later call: the work is never run twice)."""
        if self._outcome is None:
            if self.forked:
                self._outcome = self._wait()
            else:
                try:
                    self._outcome = (True, self._work())
                except BaseException as error:
                    self._outcome = (False, error)
        ok, value = self._outcome
        if not ok:
            raise cast(BaseException, value)
        return cast(T, value)

    def _wait(self) -> tuple[bool, Any]:
        # Read to the end before reaping: a result larger than the pipe's buffer would
        # otherwise keep the child from exiting.
        with os.fdopen(self._pipe, "rb") as pipe:
            payload = pipe.read()
        self._pipe = -1
        _, status = os.waitpid(self._pid, 0)
        self._pid = 0
        if not payload:
            return False, RuntimeError(
                f"a worker process ended without a result (wait status {status}); "
                "was it killed, e.g. by the out-of-memory killer?"
            )
        outcome: tuple[bool, Any] = pickle.loads(payload)
        return outcome

    def __enter__(self) -> Beside[T]:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        if self._pid:
            os.kill(self._pid, signal.SIGKILL)
            os.waitpid(self._pid, 0)
            self._pid = 0
        if self._pipe >= 0:
            os.close(self._pipe)
            self._pipe = -1


def _run_child(work: Callable[[], Any], pipe: int) -> None:
    """Run `work`, send (ok, value or error) to the parent and leave with os._exit: no
    atexit handler, buffered output or test-runner code of the parent runs twice."""
    status = 0
    try:
        try:
            payload = pickle.dumps((True, work()))
        except BaseException as error:  # every error goes to the parent
            status = 1
            error.add_note("in the worker process:\n" + traceback.format_exc())
            try:
                payload = pickle.dumps((False, error))
            except Exception:  # an error that does not pickle
                payload = pickle.dumps((False, RuntimeError(repr(error))))
        view = memoryview(payload)
        while view:
            view = view[os.write(pipe, view) :]
    finally:
        os._exit(status)
