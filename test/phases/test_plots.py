"""Analysis plots: long traces are binned by their maxima; the figures are written, one row each."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from interaction_segmenter.common.types import ConstraintEstimate
from interaction_segmenter.phases.plots import (
    MAX_POINTS,
    ROW_INCHES,
    _downsample_max,
    plot_assembly,
    plot_phases,
)

DPI = 110


def test_downsampling_keeps_every_peak_and_the_tail() -> None:
    n = 3 * MAX_POINTS + 7
    times = np.arange(n) / 120.0
    values = np.zeros((n, 2))
    values[1234, 0] = 0.8  # one-frame peaks: in the middle, and the very last frame
    values[n - 1, 1] = 0.6
    binned_times, binned = _downsample_max(times, values)
    assert len(binned_times) == len(binned) <= MAX_POINTS
    assert binned_times[0] == 0.0 and np.all(np.diff(binned_times) > 0)
    assert binned[:, 0].max() == 0.8 and binned[-1, 1] == 0.6
    short_times, short = _downsample_max(times[:100], values[:100])
    assert np.array_equal(short_times, times[:100]) and np.array_equal(short, values[:100])


def test_phases_figure_has_one_row_per_shown_pair(tmp_path: Path) -> None:
    times = 1_700_000_000.0 + np.arange(20_000) / 120.0  # longer than MAX_POINTS
    probabilities = np.zeros((len(times), 3))
    probabilities[5000:6000, 0] = 0.9
    probabilities[:, 1] = 0.01  # never near a phase: left out
    probabilities[15000, 2] = 0.5  # one frame is enough to be shown
    fingers = [("right_thumb", "part_00"), ("right_index", "part_00"), ("left_thumb", "part_01")]
    start = float(times[0])
    detected = {("right_hand", "part_00"): [(start + 40.0, start + 52.0)]}
    labels = {
        ("right_hand", "part_00"): [(start + 41.0, start + 50.0)],
        ("left_hand", "part_01"): [(start + 120.0, start + 130.0)],
    }
    path = tmp_path / "phases.png"
    plot_phases(path, times, fingers, probabilities, detected, labels)
    n_rows = 2 + 2  # two probability rows, two hand rows
    with Image.open(path) as image:
        assert image.size == (12 * DPI, round((ROW_INCHES * n_rows + 1.2) * DPI))


def test_phases_figure_without_rows_or_frames(tmp_path: Path) -> None:
    path = tmp_path / "phases.png"
    plot_phases(path, np.zeros(0), [], np.zeros((0, 0)), {})
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_assembly_figure(tmp_path: Path) -> None:
    times = np.arange(600) / 60.0
    constraint = ConstraintEstimate(
        "part_00", "part_01", np.array([0.01, 0.0, 0.02]), np.array([0.0, 0.0, 0.0, 1.0])
    )
    pairs = [("part_00", "part_01"), ("part_00", "part_02")]
    path = tmp_path / "assembly.png"
    plot_assembly(
        path,
        times,
        pairs,
        {pairs[0]: [(2.0, 9.5)]},
        [constraint],
        ["part_00", "part_01"],
        {pairs[0]: [(2.2, 9.0)], pairs[1]: []},
    )
    assert path.stat().st_size > 10_000
