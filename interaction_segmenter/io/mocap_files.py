"""Motion-capture exports read as they are: C3D, OptiTrack Motive CSV, Vicon CSV.

API
---
``read_mocap(path, fmt="auto") -> MocapTake``
    The take as the file holds it (its own units and axes): per frame a time in seconds since
    the take's first frame, rigid bodies (position and unit quaternion x y z w) and single
    markers (position), NaN where a body or marker is not seen (a gap). Errors are one-line
    `FileFormatError`s naming the file; sizes are checked before anything is allocated.
``detect_format(path) -> str``
    ``c3d``, ``motive`` or ``vicon``, from the file's first bytes.

What each format gives (and what we read of it)
------------------------------------------------
* **C3D** (Vicon, Qualisys, OptiTrack, Cortex exports; read with the `c3d` package): the
  POINT group's markers at POINT:RATE in POINT:UNITS; a point whose residual is negative is a
  gap. The up axis comes from POINT:Y_SCREEN (``+Y`` or ``+Z``) when the file says it. The
  ROTATION group (rigid bodies, C3D 2019+) is not read: make rigid bodies of markers
  (`io.mocap_import`, ``--rigid``).
* **Motive CSV** (OptiTrack; format versions 1.2x): the first line is ``key,value`` pairs
  (``Export Frame Rate``, ``Rotation Type``, ``Length Units``); after a blank line the rows
  Type / Name / ID / (Parent) / property / axis name every column. ``Rigid Body`` and ``Bone``
  columns give Rotation X Y Z W and Position X Y Z; ``Marker`` columns give Position X Y Z;
  their own markers (``Rigid Body Marker``, ``Bone Marker``) and unlabelled markers are left
  out (and counted). Motive's world is Y-up.
* **Vicon CSV** (Nexus / Tracker export): sections ``Trajectories`` (markers, X Y Z) and
  ``Segments`` / ``Objects`` (RX RY RZ TX TY TZ), each as: its name, the rate, a row of names,
  a row of axes, a row of units, data rows, a blank line. RX RY RZ are read as the helical
  (rotation-vector) angle Nexus exports; other sections (Devices, Joints, Model Outputs) are
  skipped and named. Vicon's world is Z-up.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.common.types import FloatArray

MAX_FILE_BYTES = 4 * 2**30  # a 10-minute take of 100 bodies at 240 Hz is ~1 GiB of CSV
MAX_FRAMES = 10_000_000
MAX_CHANNELS = 5000  # markers + rigid bodies in one take
MIN_RATE_HZ, MAX_RATE_HZ = 1.0, 10_000.0

# Metres per unit, for the unit names the three formats use.
LENGTH_UNITS = {
    "m": 1.0,
    "meters": 1.0,
    "metres": 1.0,
    "cm": 0.01,
    "centimeters": 0.01,
    "centimetres": 0.01,
    "mm": 0.001,
    "millimeters": 0.001,
    "millimetres": 0.001,
}


@dataclass
class MocapTake:
    """One take in the file's own units and axes (see the module docstring)."""

    source: str
    format: str
    rate_hz: float
    times: FloatArray  # (T,) seconds since the first frame, increasing
    metres_per_unit: float
    up_axis: str | None  # "y", "z", or None when the file does not say
    rigid_positions: dict[str, FloatArray] = field(default_factory=dict)  # (T, 3), NaN = gap
    rigid_quaternions: dict[str, FloatArray] = field(default_factory=dict)  # (T, 4) x y z w
    markers: dict[str, FloatArray] = field(default_factory=dict)  # (T, 3), NaN = gap
    notes: list[str] = field(default_factory=list)


def _error(path: Path, message: str) -> FileFormatError:
    return FileFormatError(f"{path}: {message}")


def _check_file(path: Path) -> None:
    try:
        if not path.is_file():
            raise _error(path, "not a file" if path.exists() else "no such file")
        size = path.stat().st_size
    except OSError as error:
        raise _error(path, f"cannot read: {error.strerror or error}") from error
    if size > MAX_FILE_BYTES:
        raise _error(path, f"{size / 2**30:.1f} GiB: larger than {MAX_FILE_BYTES // 2**30} GiB")


def _rate(path: Path, value: object, what: str) -> float:
    try:
        rate = float(str(value).strip().rstrip(","))
    except ValueError as error:
        raise _error(path, f"{what}: not a number: {value!r}") from error
    if not math.isfinite(rate) or not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise _error(path, f"{what}: {rate:g} Hz is not between {MIN_RATE_HZ:g} and 10000 Hz")
    return rate


def _metres(path: Path, unit: str, what: str) -> float:
    key = unit.strip().lower()
    if key not in LENGTH_UNITS:
        raise _error(path, f"{what}: unknown length unit {unit!r} (m, cm or mm)")
    return LENGTH_UNITS[key]


def detect_format(path: str | Path) -> str:
    file = Path(path)
    _check_file(file)
    with file.open("rb") as stream:
        head = stream.read(512)
    if len(head) >= 2 and head[1] == 0x50:  # C3D: byte 2 of the header block is 0x50
        return "c3d"
    first = head.decode("utf-8", errors="replace").lstrip("\ufeff").splitlines()
    line = first[0].strip() if first else ""
    if line.startswith("Format Version"):
        return "motive"
    if line.split(",")[0].strip() in ("Trajectories", "Segments", "Objects", "Devices", "Joints"):
        return "vicon"
    raise _error(file, "not a C3D, Motive CSV or Vicon CSV file (unknown first line)")


def read_mocap(path: str | Path, fmt: str = "auto") -> MocapTake:
    file = Path(path)
    chosen = detect_format(file) if fmt == "auto" else fmt
    _check_file(file)
    readers = {"c3d": _read_c3d, "motive": _read_motive, "vicon": _read_vicon}
    if chosen not in readers:
        raise _error(file, f"unknown format {chosen!r} (c3d, motive, vicon)")
    return readers[chosen](file)


# --- C3D -------------------------------------------------------------------------------------


MAX_C3D_VALUES = 50_000_000  # points x frames (+ analog samples): 1.2 GB of float64 x y z


def _c3d_header_counts(path: Path) -> tuple[int, int, int]:
    """Points, frames and analog samples per frame from the 512-byte header block, read
    before the reader allocates anything (the parameter block's processor type says the byte
    order)."""
    with path.open("rb") as stream:
        header = stream.read(512)
        if len(header) < 512:
            raise _error(path, "shorter than a C3D header (512 bytes)")
        stream.seek(max(header[0] - 1, 0) * 512)
        parameter_start = stream.read(4)
    big_endian = len(parameter_start) == 4 and parameter_start[3] == 86  # MIPS / SGI
    order = ">" if big_endian else "<"
    n_points, analog, first, last = np.frombuffer(header[2:10], dtype=f"{order}u2").astype(int)
    return int(n_points), int(last) - int(first) + 1, int(analog)


def _c3d_string(reader: Any, name: str) -> str | None:
    parameter = reader.get(name)
    if parameter is None:
        return None
    value = parameter.string_value
    return str(value[0] if isinstance(value, list | tuple) and value else value).strip()


def _read_c3d(path: Path) -> MocapTake:
    # The pure-Python c3d reader: ezc3d reads 2.4x faster (40 markers x 30000 frames: 1.1 s
    # against 2.7 s) but crashed the process (segmentation fault) on corrupted files in our
    # fuzzing, and a damaged export must be a one-line error.
    import warnings

    import c3d

    n_points, n_frames, analog_per_frame = _c3d_header_counts(path)
    if not 0 < n_points <= MAX_CHANNELS:
        raise _error(path, f"header: {n_points} points (1 to {MAX_CHANNELS})")
    if n_frames <= 0 or (n_points + analog_per_frame) * n_frames > MAX_C3D_VALUES:
        raise _error(
            path,
            f"header: {n_frames} frames of {n_points} points and {analog_per_frame} analog "
            f"samples: more than {MAX_C3D_VALUES:.0e} values",
        )
    try:
        with path.open("rb") as handle, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "no analog data" and the like: not our concern
            reader = c3d.Reader(handle)
            rate = _rate(path, reader.point_rate, "POINT:RATE")
            unit = _c3d_string(reader, "POINT:UNITS") or "mm"
            labels = [str(label).strip() for label in reader.point_labels]
            y_screen = (_c3d_string(reader, "POINT:Y_SCREEN") or "").upper()
            points = np.full((n_frames, n_points, 3), np.nan)
            count = 0
            for index, (_, frame, _) in enumerate(reader.read_frames()):
                if index >= n_frames or frame.shape[0] != n_points:
                    raise _error(path, f"frame {index}: not the {n_points} points the header says")
                seen = frame[:, 3] >= 0  # a negative residual: the point is not seen
                points[index, seen] = frame[seen, :3]
                count = index + 1
    except FileFormatError:
        raise
    except Exception as error:  # the reader raises assorted errors on a damaged file
        raise _error(path, f"not a readable C3D file ({type(error).__name__}: {error})") from error
    if count == 0:
        raise _error(path, "no frames")
    take = MocapTake(
        source=str(path),
        format="c3d",
        rate_hz=rate,
        times=np.arange(count, dtype=np.float64) / rate,
        metres_per_unit=_metres(path, unit, "POINT:UNITS"),
        up_axis={"+Y": "y", "+Z": "z"}.get(y_screen),
    )
    for index in range(n_points):
        name = labels[index] if index < len(labels) and labels[index] else f"point_{index}"
        if name in take.markers:
            raise _error(path, f"POINT:LABELS: {name!r} appears twice")
        take.markers[name] = np.ascontiguousarray(points[:count, index])
    return take


# --- CSV helpers -----------------------------------------------------------------------------


def _csv_rows(path: Path) -> list[list[str]]:
    try:
        text = path.read_text(encoding="utf-8-sig", errors="strict")
    except UnicodeDecodeError as error:
        raise _error(path, f"not UTF-8 text ({error.reason})") from error
    except OSError as error:
        raise _error(path, f"cannot read: {error.strerror or error}") from error
    try:
        return list(csv.reader(io.StringIO(text)))
    except csv.Error as error:  # e.g. a cell over the csv module's 128 KiB field limit
        raise _error(path, f"not a readable CSV file ({error})") from error


def _numbers(path: Path, rows: list[list[str]], first_line: int, width: int) -> FloatArray:
    """Data rows as floats, NaN for an empty cell (a gap); a short row is padded with gaps."""
    if len(rows) > MAX_FRAMES:
        raise _error(path, f"{len(rows)} data rows: more than {MAX_FRAMES}")
    values = np.full((len(rows), width), np.nan)
    for r, row in enumerate(rows):
        if len(row) > width + 1 and any(cell.strip() for cell in row[width:]):
            raise _error(path, f"line {first_line + r}: {len(row)} cells, the header has {width}")
        for c, cell in enumerate(row[:width]):
            cell = cell.strip()
            if cell:
                try:
                    values[r, c] = float(cell)
                except ValueError as error:
                    raise _error(
                        path, f"line {first_line + r}, column {c + 1}: not a number: {cell[:40]!r}"
                    ) from error
    return values


def _increasing_times(path: Path, times: FloatArray, what: str) -> FloatArray:
    if len(times) == 0:
        raise _error(path, "no data rows")
    if not np.isfinite(times).all():
        raise _error(path, f"{what}: a frame without a time")
    backwards = np.flatnonzero(np.diff(times) <= 0)
    if backwards.size:
        i = int(backwards[0])
        raise _error(
            path, f"{what}: frame {i + 1} at {times[i + 1]:.6f} s does not follow {times[i]:.6f} s"
        )
    return times - times[0]


def _columns(path: Path, axes: dict[str, int], keys: tuple[str, ...], what: str) -> list[int]:
    missing = [key for key in keys if key not in axes]
    if missing:
        raise _error(path, f"{what}: no {', '.join(missing)} column")
    return [axes[key] for key in keys]


def _cell(row: list[str], column: int) -> str:
    return row[column].strip() if column < len(row) else ""


# --- Motive ----------------------------------------------------------------------------------

SKIPPED_MOTIVE_TYPES = ("Rigid Body Marker", "Bone Marker")


def _read_motive(path: Path) -> MocapTake:
    rows = _csv_rows(path)
    meta_row = rows[0] if rows else []
    meta = {meta_row[i].strip(): meta_row[i + 1].strip() for i in range(0, len(meta_row) - 1, 2)}
    axis_line = next((i for i, row in enumerate(rows[:20]) if row and row[0] == "Frame"), None)
    if axis_line is None:
        raise _error(path, "no 'Frame,Time (Seconds),...' row in the first 20 lines")
    header = [row for row in rows[1:axis_line] if any(cell.strip() for cell in row)]
    axis_row = rows[axis_line]
    width = len(axis_row)
    if width > 8 * MAX_CHANNELS:
        raise _error(path, f"{width} columns: more than {8 * MAX_CHANNELS}")
    labelled = {row[1].strip() if row[0] == "" else row[0].strip(): row for row in header}
    # Format 1.21-1.23 exports leave the labels out: Type, Name, ID, property in this order.
    if "Type" not in labelled:
        names: tuple[str, ...] = ("Type", "Name", "ID", "")
        names = names if len(header) == 4 else ("Type", "Name", "")
        if len(header) != len(names):
            raise _error(path, f"{len(header)} header rows between the first line and 'Frame'")
        labelled = dict(zip(names, header, strict=True))
    kinds, labels, props = (labelled.get(k, []) for k in ("Type", "Name", ""))
    if not kinds or not labels or not props:
        raise _error(path, "header: the Type, Name and property rows are needed")
    rotation_type = meta.get("Rotation Type", "Quaternion")
    if rotation_type != "Quaternion":
        raise _error(path, f"Rotation Type {rotation_type}: export with Rotation Type Quaternion")
    rate = _rate(path, meta.get("Export Frame Rate") or meta.get("Capture Frame Rate"), "rate")
    values = _numbers(path, rows[axis_line + 1 :], axis_line + 2, width)
    if "Time (Seconds)" not in axis_row:
        raise _error(path, "no 'Time (Seconds)' column")
    time_column = axis_row.index("Time (Seconds)")
    take = MocapTake(
        source=str(path),
        format="motive",
        rate_hz=rate,
        times=_increasing_times(path, values[:, time_column], "Time (Seconds)"),
        metres_per_unit=_metres(path, meta.get("Length Units", "Meters"), "Length Units"),
        up_axis="y",
    )
    columns: dict[tuple[str, str], dict[str, int]] = {}
    for c in range(time_column + 1, width):
        kind, name = _cell(kinds, c), _cell(labels, c)
        prop, axis = _cell(props, c), _cell(axis_row, c)
        if kind and name and prop in ("Rotation", "Position") and axis:
            columns.setdefault((kind, name), {})[f"{prop[0]}{axis}"] = c
    skipped: dict[str, int] = {}
    for (kind, name), axes in columns.items():
        if kind in SKIPPED_MOTIVE_TYPES or name.startswith("Unlabeled"):
            label = "unlabelled markers" if name.startswith("Unlabeled") else kind
            skipped[label] = skipped.get(label, 0) + 1
            continue
        position = _columns(path, axes, ("PX", "PY", "PZ"), f"{kind} {name!r}: Position")
        if kind in ("Rigid Body", "Bone"):
            rotation = _columns(path, axes, ("RX", "RY", "RZ", "RW"), f"{kind} {name!r}: Rotation")
            take.rigid_positions[name] = values[:, position]
            take.rigid_quaternions[name] = values[:, rotation]
        elif kind == "Marker":
            take.markers[name] = values[:, position]
        else:
            skipped[kind] = skipped.get(kind, 0) + 1
    for label, count in skipped.items():
        take.notes.append(f"{count} {label} left out")
    if meta.get("Coordinate Space", "Global") != "Global":
        take.notes.append(f"Coordinate Space {meta['Coordinate Space']}: not the world frame")
    return take


# --- Vicon -----------------------------------------------------------------------------------

VICON_SECTIONS = {"Trajectories": "markers", "Segments": "rigid", "Objects": "rigid"}


def _read_vicon(path: Path) -> MocapTake:
    rows = _csv_rows(path)
    sections: dict[str, tuple[float, list[list[str]], int]] = {}
    i = 0
    while i < len(rows):
        if not rows[i] or not rows[i][0].strip():
            i += 1
            continue
        name = rows[i][0].strip()
        if i + 4 >= len(rows):
            raise _error(path, f"line {i + 1}: section {name!r} ends inside its header")
        rate = _rate(path, rows[i + 1][0] if rows[i + 1] else "", f"{name}: rate")
        end = i + 5
        while end < len(rows) and rows[end] and any(cell.strip() for cell in rows[end]):
            end += 1
        sections[name] = (rate, rows[i + 2 : end], i + 3)
        i = end
    wanted = {n: s for n, s in sections.items() if n in VICON_SECTIONS}
    if not wanted:
        raise _error(path, f"no Trajectories, Segments or Objects section ({', '.join(sections)})")
    rates = {s[0] for s in wanted.values()}
    if len(rates) > 1:
        raise _error(path, f"sections at different rates: {sorted(rates)}")
    take: MocapTake | None = None
    for section, (rate, block, first_line) in wanted.items():
        names_row, axes_row, units_row, data = block[0], block[1], block[2], block[3:]
        width = len(axes_row)
        if width > 8 * MAX_CHANNELS:
            raise _error(path, f"{section}: {width} columns: more than {8 * MAX_CHANNELS}")
        values = _numbers(path, data, first_line + 3, width)
        if len(values) == 0 or width < 3:
            raise _error(path, f"{section}: no data rows")
        frames = values[:, 0]
        times = _increasing_times(path, (frames - frames[0]) / rate, f"{section}: Frame")
        if take is None:
            take = MocapTake(str(path), "vicon", rate, times, 1.0, "z")
        elif len(times) != len(take.times) or not np.allclose(times, take.times):
            raise _error(path, f"{section}: other frames than the section before it")
        groups: dict[str, dict[str, int]] = {}
        current = ""
        for c in range(2, width):
            label = names_row[c].strip() if c < len(names_row) else ""
            current = label or current
            if current:
                groups.setdefault(current, {})[axes_row[c].strip().upper()] = c
        for name, axes in groups.items():
            if VICON_SECTIONS[section] == "markers":
                cols = _columns(path, axes, ("X", "Y", "Z"), f"{section} {name!r}")
                scale = _metres(path, _cell(units_row, cols[0]), f"{section} {name!r} unit")
                take.markers[name] = values[:, cols] * scale
                continue
            rot = _columns(path, axes, ("RX", "RY", "RZ"), f"{section} {name!r}")
            trans = _columns(path, axes, ("TX", "TY", "TZ"), f"{section} {name!r}")
            scale = _metres(path, _cell(units_row, trans[0]), f"{section} {name!r} unit")
            angle_unit = _cell(units_row, rot[0]).lower()
            if angle_unit not in ("deg", "rad"):
                raise _error(path, f"{section} {name!r}: angle unit {angle_unit!r} (deg or rad)")
            vectors = values[:, rot] * (math.pi / 180.0 if angle_unit == "deg" else 1.0)
            seen = np.isfinite(vectors).all(axis=1)
            quaternions = np.full((len(vectors), 4), np.nan)
            if seen.any():
                quaternions[seen] = Rotation.from_rotvec(vectors[seen]).as_quat()
            take.rigid_positions[name] = values[:, trans] * scale
            take.rigid_quaternions[name] = quaternions
    assert take is not None
    for name in sections:
        if name not in VICON_SECTIONS:
            take.notes.append(f"section {name!r} skipped")
    return take
