"""A data glove's joint angles as a CSV file (what glove software and spreadsheets export),
for `import --glove`: a motion-capture export holds no glove stream, and `segment` needs one.

Format: a header row ``time,<joint name>,<joint name>,...`` (the first column's name may be
``time``, ``t`` or ``time_s``; joint names become the JointState's names), then one row per
glove sample: the time in seconds since the take's first mocap frame (the clock of the
imported bag, before ``--start-time``), and the joint angles (radians or the glove's unit: the
CLM's features are scaled per sequence). Rows must be in time order; an empty cell or a
non-number is an error naming its row and column. Lines starting with ``#`` are comments.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from interaction_segmenter.common.errors import FileFormatError, read_text_file
from interaction_segmenter.common.types import StreamSamples

MAX_BYTES = 512 * 2**20
MAX_JOINTS = 1000
TIME_COLUMNS = ("time", "t", "time_s")


def read_glove_csv(path: str | Path) -> StreamSamples:
    """The glove samples of a CSV file (see the module docstring); a `FileFormatError` of one
    line naming the file, row and column otherwise."""
    source = str(path)
    text = read_text_file(path, MAX_BYTES)
    rows = [row for row in csv.reader(io.StringIO(text)) if row and not row[0].startswith("#")]
    if not rows:
        raise FileFormatError(f"{source}: empty (expected a header row time,<joint>,...)")
    header = [cell.strip() for cell in rows[0]]
    if header[0].lower() not in TIME_COLUMNS:
        raise FileFormatError(
            f"{source}: row 1: the first column must be the time in s "
            f"({' or '.join(TIME_COLUMNS)}), got {header[0][:40]!r}"
        )
    names = tuple(header[1:])
    if not names or len(names) > MAX_JOINTS or not all(names):
        raise FileFormatError(
            f"{source}: row 1: expected 1 to {MAX_JOINTS} named joint columns after the time"
        )
    if len(set(names)) != len(names):
        raise FileFormatError(f"{source}: row 1: a joint name appears twice")
    values = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise FileFormatError(
                f"{source}: row {r + 2}: {len(row)} cells, the header has {len(header)}"
            )
        for c, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise FileFormatError(
                    f"{source}: row {r + 2}, column {header[c][:40]!r}: expected a finite number, "
                    f"got {cell[:40]!r}"
                )
            values[r, c] = value
    if len(values) == 0:
        raise FileFormatError(f"{source}: no samples after the header")
    late = np.flatnonzero(np.diff(values[:, 0]) <= 0)
    if late.size:
        raise FileFormatError(
            f"{source}: row {int(late[0]) + 3}: time {values[late[0] + 1, 0]:g} s is not after "
            f"the row before ({values[late[0], 0]:g} s)"
        )
    return StreamSamples(values[:, 0].copy(), values[:, 1:].copy(), names)
