"""Shared pytest set-up: makes `test/support` importable as `support`, and ends every run with
the peak memory of the pytest process and of its finished children (CI machines are small)."""

from __future__ import annotations

import resource
import sys
from pathlib import Path
from typing import Any

TEST_DIR = Path(__file__).resolve().parent
if str(TEST_DIR) not in sys.path:
    sys.path.insert(0, str(TEST_DIR))


def peak_rss_mib() -> tuple[float, float]:
    """Peak resident memory in MiB: this process, and the largest child it waited for."""
    # Linux reports ru_maxrss in KiB.
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return own, children


def pytest_terminal_summary(terminalreporter: Any) -> None:
    own, children = peak_rss_mib()
    terminalreporter.write_line(
        f"peak RSS: pytest process {own:.0f} MiB, largest finished child {children:.0f} MiB"
    )
