"""Loops compiled by numba, for the few recursions that have no fast numpy form.

`compiled(function)` returns a function that compiles `function` with numba on its first call
and calls the compiled code from then on. The machine code is cached beside the source file
(numba's `cache=True`), so only the first run after an install or a change compiles (about 2-4 s
per function here); later processes load it (about 0.1 s). numba itself is imported only then:
its import takes about 0.4 s, which commands that never run these loops should not pay.

The functions are plain loops over scalars and arrays, typed like any other function of the
package; numba ignores the annotations. Without fast-math (numba's default) a compiled loop
makes the same IEEE operations in the same order as the Python expression it is written as;
with numpy's error model a division by zero gives inf or nan, as in numpy, instead of raising.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import Any, TypeVar, cast

from interaction_segmenter.common.errors import UserFacingError

Function = TypeVar("Function", bound=Callable[..., Any])

_compiling = threading.Lock()


def compiled(function: Function) -> Function:
    """`function`, compiled by numba on its first call (see the module docstring)."""
    machine: list[Callable[..., Any]] = []

    @functools.wraps(function)
    def call(*args: Any) -> Any:
        if not machine:
            with _compiling:
                if not machine:
                    try:
                        import numba
                    except ImportError as error:  # e.g. a colcon install without the pip step
                        raise UserFacingError(
                            f"{function.__name__} needs numba ({error}): pip install numba"
                        ) from error
                    jit = numba.njit(cache=True, nogil=True, error_model="numpy")
                    machine.append(jit(function))
        return machine[0](*args)

    return cast(Function, call)
