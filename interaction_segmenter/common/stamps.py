"""The one conversion between float seconds and ROS time (sec, nanosec) / nanoseconds.

Every reader, writer, message encoder and node converts through these, so a stamp survives a
round trip (bag -> arrays -> message) the same way everywhere. Nanoseconds are rounded to the
nearest integer; ``nanosec`` is always in [0, 1e9), also for negative times.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

NS_PER_S = 1_000_000_000


def stamp_seconds(sec: ArrayLike, nanosec: ArrayLike) -> NDArray[np.float64]:
    """builtin_interfaces/Time (sec, nanosec) -> float64 seconds (arrays or scalars)."""
    return np.asarray(sec, dtype=np.float64) + np.asarray(nanosec, dtype=np.float64) * 1e-9


def seconds_to_nanoseconds(seconds: ArrayLike) -> NDArray[np.int64]:
    """Float seconds -> integer nanoseconds (rounded), e.g. a bag's log time."""
    return np.round(np.asarray(seconds, dtype=np.float64) * 1e9).astype(np.int64)


def split_nanoseconds(total_ns: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Integer nanoseconds -> (sec, nanosec) with nanosec in [0, 1e9)."""
    sec, nanosec = np.divmod(np.asarray(total_ns, dtype=np.int64), NS_PER_S)
    return sec, nanosec


def seconds_to_stamp(seconds: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Float seconds -> (sec, nanosec) as builtin_interfaces/Time holds them."""
    return split_nanoseconds(seconds_to_nanoseconds(seconds))


def scalar_stamp(seconds: float) -> tuple[int, int]:
    """One float second value -> (sec, nanosec) as Python ints (for a message's header)."""
    sec, nanosec = seconds_to_stamp(seconds)
    return int(sec), int(nanosec)
