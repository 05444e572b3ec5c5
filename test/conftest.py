"""Shared pytest set-up: makes `test/support` importable as `support`, and ends every run with
the peak memory of the pytest process and of its finished children (CI machines are small)."""

from __future__ import annotations

import resource
import sys
from pathlib import Path
from typing import Any

import pytest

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


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Work units for `pytest -n 2 --dist loadgroup` (make test): every module with a test that
    joins a DDS graph runs in one lane, one test after the other (so no DDS test shares the
    machine with another); every other module stays whole on one worker. Whole modules, so
    that a module fixture is computed once."""
    dds_modules = {item.nodeid.split("::")[0] for item in items if item.get_closest_marker("ros")}
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            module = item.nodeid.split("::")[0]
            item.add_marker(pytest.mark.xdist_group("dds" if module in dds_modules else module))
