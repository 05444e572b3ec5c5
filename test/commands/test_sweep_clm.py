"""sweep-clm on a tiny grid: every output is written and the numbers are consistent."""

from __future__ import annotations

import json
from pathlib import Path

from interaction_segmenter.cli import main


def test_sweep_writes_points_tables_and_figure(tmp_path: Path) -> None:
    assert (
        main(["sweep-clm", "--out", str(tmp_path), "--runs", "1", "--ks", "40", "--lambdas", "2"])
        == 0
    )
    data = json.loads((tmp_path / "sweep.json").read_text())
    points = data["points"]
    assert len(points) == 1 * 1 * 2 * 2  # runs x K x kinds x lambdas
    for p in points:
        assert 0 < p["lam_position"] < 1 and 0.3 <= p["new_accuracy"] <= 1.0
    assert {p["kind"] for p in points} == {"binary", "continuous"}
    assert len(data["tables"]) == 1
    assert "Table II" in (tmp_path / "tables.md").read_text()
    assert (tmp_path / "fig5.png").stat().st_size > 10_000


def test_bad_grid_is_an_error(tmp_path: Path) -> None:
    assert main(["sweep-clm", "--out", str(tmp_path), "--ks", "a,b"]) == 2
