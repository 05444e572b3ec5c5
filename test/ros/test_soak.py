"""The soak's short form in `make test`: the three live nodes at once, each fed a looped bag
with its faults (test/bench/soak.py, `make soak` runs it for 15 minutes), for half a minute:
no node dies, no callback error, and every sample received is accounted for by cause."""

from __future__ import annotations

from pathlib import Path

import pytest
from bench.soak import run_soak

# Three nodes, their numba caches cold on a fresh clone, on a loaded machine: more than the
# suite's 300 s per test may pass (about 100-140 s at load 6-10).
pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]


def test_three_nodes_survive_the_faults_and_account_for_every_sample(tmp_path: Path) -> None:
    lines: list[str] = []
    results = run_soak(0.5, tmp_path, kill_player=False, say=lines.append, bodies=8, seconds=20)
    for name, result in results.items():
        accounting = result["accounting"]
        assert result["alive"], (name, result["died"])
        assert result["callback_errors"] == 0, name
        assert accounting["received"] > 0, (name, result["values"])
        assert accounting["unaccounted"] == 0, (name, accounting)
        # The faults were met and counted as their causes, not as accepted samples.
        assert sum(v for k, v in accounting["parts"].items() if k not in ACCEPTED) > 0, name


ACCEPTED = {"samples_accepted", "poses", "wrenches", "tactile", "held"}
