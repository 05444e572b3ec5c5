"""Loops compiled by numba, for the few recursions that have no fast numpy form.

`compiled(function)` returns a function that compiles `function` with numba on its first call
and calls the compiled code from then on. The machine code is cached beside the source file
(numba's `cache=True`), so only the first run after an install or a change compiles (about 2-4 s
per function here); later processes load it (about 0.1 s). numba itself is imported only then:
its import takes about 0.4 s, which commands that never run these loops should not pay.

A compiled function may call other compiled functions of its own module (a per-frame step
from the loop over time that drives it offline, a scalar formula from both): they are compiled
into it. Only of its own module: numba's cache checks the caller's source file alone, so a
change to a callee in another file would leave the caller's cached machine code stale.

The functions are plain loops over scalars and arrays, typed like any other function of the
package; numba ignores the annotations. Without fast-math (numba's default) a compiled loop
makes the same IEEE operations in the same order as the Python expression it is written as;
with numpy's error model a division by zero gives inf or nan, as in numpy, instead of raising.
"""

from __future__ import annotations

import functools
import threading
import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

from interaction_segmenter.common.errors import UserFacingError

Function = TypeVar("Function", bound=Callable[..., Any])

_compiling = threading.RLock()  # re-entrant: compiling a function compiles its callees


class _Compiled:
    """The wrapper that `compiled` returns: the Python function, and its machine code once
    it has been asked for."""

    def __init__(self, function: Callable[..., Any]):
        self.py_func = function
        self._machine: Callable[..., Any] | None = None
        functools.update_wrapper(self, function)

    def machine(self) -> Callable[..., Any]:
        """The numba dispatcher (compiled per argument types on the first call of each)."""
        if self._machine is None:
            with _compiling:
                if self._machine is None:
                    self._machine = _jit(self.py_func)
        return self._machine

    def __call__(self, *args: Any) -> Any:
        return self.machine()(*args)


def _jit(function: Callable[..., Any]) -> Callable[..., Any]:
    try:
        import numba
    except ImportError as error:  # e.g. a colcon install without the pip step
        raise UserFacingError(
            f"{function.__name__} needs numba ({error}): pip install numba"
        ) from error
    namespace = function.__globals__
    callees = {
        name: value
        for name in function.__code__.co_names
        if isinstance(value := namespace.get(name), _Compiled)
    }
    if callees:
        for name, callee in callees.items():
            if callee.py_func.__code__.co_filename != function.__code__.co_filename:
                raise TypeError(
                    f"compiled {function.__name__} calls {name} of another file "
                    "(numba's cache would not see it change): move one beside the other"
                )
        # numba resolves globals at compile time: give it the callees' dispatchers.
        namespace = {**namespace, **{name: c.machine() for name, c in callees.items()}}
        clone = types.FunctionType(
            function.__code__, namespace, function.__name__, function.__defaults__
        )
        clone.__qualname__, clone.__module__ = function.__qualname__, function.__module__
        function = clone
    jit = numba.njit(cache=True, nogil=True, error_model="numpy")
    return cast(Callable[..., Any], jit(function))


def compiled(function: Function) -> Function:
    """`function`, compiled by numba on its first call (see the module docstring)."""
    return cast(Function, _Compiled(function))
