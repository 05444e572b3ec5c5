"""`common.compiled`: the numba-compiled loop gives what the Python function gives."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from interaction_segmenter.common.compiled import compiled
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.phases.feature_kernel import unit_rows


def _running_mean(values: np.ndarray, out: np.ndarray) -> float:
    total = 0.0
    for i in range(values.size):
        total += values[i]
        out[i] = total / (i + 1)
    return total


_compiled_running_mean = compiled(_running_mean)


def test_the_compiled_loop_makes_the_same_operations_as_python() -> None:
    values = np.random.default_rng(3).normal(size=1000)
    expected, got = np.empty(1000), np.empty(1000)
    total = _running_mean(values, expected)
    assert _compiled_running_mean(values, got) == total  # the same sums in the same order
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(got, np.cumsum(values) / np.arange(1, 1001))
    assert _compiled_running_mean.__name__ == "_running_mean"


def test_without_numba_the_first_call_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` raises ImportError
    with pytest.raises(UserFacingError, match=r"_running_mean needs numba .*pip install numba"):
        compiled(_running_mean)(np.zeros(3), np.zeros(3))


def _square(value: float) -> float:
    return value * value


_compiled_square = compiled(_square)


def _sum_of_squares(values: np.ndarray) -> float:
    total = 0.0
    for i in range(values.size):
        total += _compiled_square(values[i])  # a compiled callee of this file
    return total


def test_a_compiled_function_calls_the_compiled_functions_of_its_file() -> None:
    values = np.random.default_rng(5).normal(size=100)
    expected = 0.0
    for value in values:
        expected += value * value
    assert compiled(_sum_of_squares)(values) == expected


def _calls_another_file(quaternions: np.ndarray, out: np.ndarray) -> bool:
    return bool(unit_rows(quaternions, out))


def test_a_compiled_callee_of_another_file_is_refused() -> None:
    with pytest.raises(TypeError, match="unit_rows of another file"):
        compiled(_calls_another_file)(np.ones((1, 4)), np.empty((1, 4)))
