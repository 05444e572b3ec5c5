"""Motion-capture exports written the way other programs write them, from known poses.

* `write_motive_csv`: OptiTrack Motive's CSV export, format version 1.23 / 1.24 header layout
  as Motive writes it (first line of key,value pairs, a blank line, the Type / Name / ID /
  property / axis rows; 1.24 labels its rows in column 2 and adds a Parent row for bones),
  rigid bodies with Rotation X Y Z W, Position X Y Z and Mean Marker Error, Y-up, in the unit
  asked; a gap is an empty cell.
* `write_c3d_markers`: a C3D written with ezc3d's writer (another library than the `c3d`
  package the import reads with): markers in mm, a gap is an invalid point (residual -1).
* `write_glove_take`: a glove recording as a lab holds it: the tracked bodies as a Motive CSV
  and the glove's joint angles as a CSV written with the csv module (as a spreadsheet would).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

Y_UP_FROM_Z_UP = Rotation.from_euler("x", -90, degrees=True)
UNIT_SCALE = {"Meters": 1.0, "Centimeters": 100.0, "Millimeters": 1000.0}


def write_motive_csv(
    path: Path,
    names: list[str],
    times: np.ndarray,
    positions: np.ndarray,  # (B, T, 3) metres, Z-up world
    quaternions: np.ndarray,  # (B, T, 4) x y z w
    valid: np.ndarray,  # (B, T)
    *,
    rate_hz: float,
    units: str = "Millimeters",
    version: str = "1.23",
    markers: dict[str, np.ndarray] | None = None,  # name -> (T, 3) metres, NaN = gap
) -> None:
    scale = UNIT_SCALE[units]
    n = len(times)
    meta = [
        "Format Version", version, "Take Name", "Take 2026-12-18 02.10.11 PM",
        "Take Notes", "", "Capture Frame Rate", f"{rate_hz:.6f}",
        "Export Frame Rate", f"{rate_hz:.6f}", "Capture Start Time",
        "2026-12-18 02.10.11.432 PM", "Capture Start Frame", "1000",
        "Total Frames in Take", str(n), "Total Exported Frames", str(n),
        "Rotation Type", "Quaternion", "Length Units", units, "Coordinate Space", "Global",
    ]  # fmt: skip
    kinds, labels, ids, props, axes = [], [], [], [], []
    for b, name in enumerate(names):
        kinds += ["Rigid Body"] * 8
        labels += [name] * 8
        ids += [str(b + 1)] * 8
        props += ["Rotation"] * 4 + ["Position"] * 3 + ["Mean Marker Error"]
        axes += ["X", "Y", "Z", "W", "X", "Y", "Z", ""]
        # Motive lists the rigid body's own markers after it; the import leaves them out.
        kinds += ["Rigid Body Marker"] * 4
        labels += [f"{name}:Marker1"] * 4
        ids += [f"{b + 1}01"] * 4
        props += ["Position"] * 3 + ["Marker Quality"]
        axes += ["X", "Y", "Z", ""]
    for name in markers or {}:
        kinds += ["Marker"] * 3
        labels += [name] * 3
        ids += ["0"] * 3
        props += ["Position"] * 3
        axes += ["X", "Y", "Z"]
    y_up_p = [Y_UP_FROM_Z_UP.apply(positions[b]) * scale for b in range(len(names))]
    safe = np.where(valid[..., None], quaternions, [0.0, 0.0, 0.0, 1.0])  # gaps hold zeros
    y_up_q = [(Y_UP_FROM_Z_UP * Rotation.from_quat(safe[b])).as_quat() for b in range(len(names))]
    marker_rows = {
        name: Y_UP_FROM_Z_UP.apply(np.nan_to_num(p)) * scale for name, p in (markers or {}).items()
    }
    if version == "1.23":
        header = [
            ",".join(["", "", *kinds]),
            ",".join(["", "", *labels]),
            ",".join(["", "", *ids]),
            ",".join(["", "", *props]),
        ]
    else:
        header = [
            ",".join(["", "Type", *kinds]),
            ",".join(["", "Name", *labels]),
            ",".join(["", "ID", *ids]),
            ",".join(["", "", *props]),
        ]
    lines = [",".join(meta), "", *header, ",".join(["Frame", "Time (Seconds)", *axes])]
    for t in range(n):
        cells = [str(t), f"{times[t] - times[0]:.6f}"]
        for b in range(len(names)):
            if valid[b, t]:
                q, p = y_up_q[b][t], y_up_p[b][t]
                cells += [f"{v:.9f}" for v in q] + [f"{v:.9f}" for v in p] + ["0.000120"]
                cells += [f"{v:.6f}" for v in p] + ["1.0"]
            else:
                cells += [""] * 12
        for name, rows in marker_rows.items():
            seen = np.isfinite(markers[name][t]).all()  # type: ignore[index]
            cells += [f"{v:.6f}" for v in rows[t]] if seen else ["", "", ""]
        lines.append(",".join(cells))
    path.write_text("\r\n".join(lines) + "\r\n", encoding="utf-8")


def write_c3d_markers(path: Path, labels: list[str], points_m: np.ndarray, rate_hz: float) -> None:
    """`points_m` (T, P, 3) metres, NaN = gap, written in mm with ezc3d (a C++ library; the
    import reads C3D with the pure-Python `c3d` package)."""
    import ezc3d

    c3d_file = ezc3d.c3d()
    c3d_file["parameters"]["POINT"]["RATE"]["value"] = [float(rate_hz)]
    c3d_file["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c3d_file["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    data = np.ones((4, points_m.shape[1], points_m.shape[0]))
    data[:3] = np.transpose(points_m * 1000.0, (2, 1, 0))  # NaN: ezc3d marks the point invalid
    c3d_file["data"]["points"] = data
    c3d_file.write(str(path))


def write_glove_take(bag: Path, scene_file: Path, take_csv: Path, glove_csv: Path) -> float:
    """The poses of a glove bag's hand and objects as a Motive CSV (1.24) and its JointState
    stream as a glove CSV (time since the take's first frame); returns that first frame's
    stamp (the `--start-time` that keeps the bag's clock)."""
    import csv
    import dataclasses

    from interaction_segmenter.io.bag_reader import read_recording, read_tracks
    from interaction_segmenter.io.scene import load_scene

    scene = load_scene(scene_file)
    tracked = dataclasses.replace(
        scene,
        objects=(str(scene.glove_body), *scene.objects),
        glove_body=None,
        joint_state_topic=None,
    )
    tracks, _ = read_tracks(bag, tracked)
    write_motive_csv(
        take_csv,
        list(tracks.bodies),
        tracks.times,
        tracks.positions,
        tracks.quaternions,
        tracks.valid,
        rate_hz=scene.rate_hz,
        version="1.24",
    )
    recording, _ = read_recording(bag, scene, warn=False)
    glove = recording.streams[str(scene.joint_state_topic)]
    start = float(tracks.times[0])
    with glove_csv.open("w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(["time", *glove.names])
        for stamp, row in zip(glove.stamps, glove.values, strict=True):
            writer.writerow([repr(float(stamp) - start), *(repr(float(v)) for v in row)])
    return start
