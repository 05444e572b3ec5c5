"""Motion-capture exports read and converted: Motive CSV (both header layouts), Vicon CSV, C3D
written by another library (ezc3d), units, Y-up to Z-up, gaps, rigid bodies from markers, and
the bounds checked before anything is allocated. Truth: closed-form poses written into the
files by hand (or by the other library)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support.mocap_exports import write_c3d_markers, write_motive_csv

from interaction_segmenter.common.errors import FileFormatError, UserFacingError
from interaction_segmenter.io.mocap_files import detect_format, read_mocap
from interaction_segmenter.io.mocap_import import (
    ImportOptions,
    body_name,
    rigid_from_markers,
    to_bodies,
)

RATE = 100.0


def _truth(n: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two bodies, Z-up world: one turning about z at 1 rad/s on a circle, one still."""
    times = np.arange(n) / RATE
    angle = times * 1.0
    positions = np.zeros((2, n, 3))
    positions[0] = np.stack([0.3 * np.cos(angle), 0.3 * np.sin(angle), 0.1 + times], axis=1)
    positions[1] = [0.5, -0.2, 0.05]
    quaternions = np.zeros((2, n, 4))
    quaternions[0] = np.stack(
        [np.zeros(n), np.zeros(n), np.sin(angle / 2), np.cos(angle / 2)], axis=1
    )
    quaternions[1] = [0.0, 0.0, 0.0, 1.0]
    valid = np.ones((2, n), dtype=bool)
    valid[0, 10:14] = False  # a gap of 4 frames
    return times, positions, quaternions, valid


def _same_rotation(q: np.ndarray, truth: np.ndarray) -> None:
    np.testing.assert_allclose(np.abs(np.sum(q * truth, axis=1)), 1.0, atol=1e-7)


@pytest.mark.parametrize(("version", "units"), [("1.23", "Millimeters"), ("1.24", "Meters")])
def test_motive_csv_rigid_bodies_come_back_in_metres_z_up(
    tmp_path: Path, version: str, units: str
) -> None:
    times, positions, quaternions, valid = _truth()
    path = tmp_path / "take.csv"
    write_motive_csv(
        path, ["Tool", "Cup"], times, positions, quaternions, valid,
        rate_hz=RATE, units=units, version=version,
    )  # fmt: skip
    assert detect_format(path) == "motive"
    take = read_mocap(path)
    assert (
        take.up_axis == "y"
        and take.rate_hz == RATE
        and set(take.rigid_positions) == {"Tool", "Cup"}
    )
    assert "2 Rigid Body Marker left out" in take.notes
    imported = to_bodies(take, ImportOptions(rename={"Tool": "knife"}, start_time=5.0))
    knife = imported.bodies["knife"]
    assert len(knife.stamps) == 46  # the 4-frame gap sends nothing
    keep = valid[0]
    np.testing.assert_allclose(knife.stamps, 5.0 + times[keep], atol=1e-6)
    np.testing.assert_allclose(knife.positions, positions[0][keep], atol=2e-6)
    _same_rotation(knife.quaternions, quaternions[0][keep])
    assert imported.scene.objects == ("knife", "Cup") and not imported.point_bodies
    assert any("4 frames missing in 1 gaps" in line for line in imported.report)


def test_single_markers_are_position_only_and_unlabelled_ones_are_left_out(tmp_path: Path) -> None:
    times, positions, quaternions, valid = _truth(20)
    tip = positions[0].copy()
    tip[3] = np.nan
    path = tmp_path / "take.csv"
    write_motive_csv(
        path, ["Cup"], times, positions[1:], quaternions[1:], valid[1:], rate_hz=RATE,
        markers={"Hand:Thumb": tip, "Unlabeled 1021": tip},
    )  # fmt: skip
    imported = to_bodies(read_mocap(path), ImportOptions())
    assert imported.point_bodies == ("Hand_Thumb",)
    thumb = imported.bodies["Hand_Thumb"]
    assert len(thumb.stamps) == 19
    np.testing.assert_allclose(thumb.positions, np.delete(tip, 3, axis=0), atol=2e-6)
    np.testing.assert_array_equal(thumb.quaternions, np.tile([0, 0, 0, 1.0], (19, 1)))
    assert "1 unlabelled markers left out" in imported.report


def test_vicon_csv_segments_and_trajectories(tmp_path: Path) -> None:
    # The Nexus layout: section name, rate, names, axes, units, rows; RX RY RZ helical in deg.
    rows = []
    for frame in range(1, 11):
        theta = 0.1 * frame  # about z, rad
        rows.append(
            f"{frame},0,0,0,{math.degrees(theta):.9f},{100 + frame},200,300,"
            f"{frame * 1.5},2,{'' if frame == 4 else 3}"
        )
    text = (
        "Segments\n100\n,,Subject:Hand,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ,X,Y,Z\n"
        ",,deg,deg,deg,mm,mm,mm\n"
        + "\n".join(row.rsplit(",", 3)[0] for row in rows)
        + "\n\nTrajectories\n100\n,,Subject:Tip,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n"
        + "\n".join(",".join(row.split(",")[:2] + row.split(",")[8:]) for row in rows)
        + "\n"
    )
    path = tmp_path / "take.csv"
    path.write_text(text)
    assert detect_format(path) == "vicon"
    imported = to_bodies(read_mocap(path), ImportOptions())
    hand, tip = imported.bodies["Subject_Hand"], imported.bodies["Subject_Tip"]
    assert imported.up_axis == "z" and len(hand.stamps) == 10 and len(tip.stamps) == 9
    theta = 0.1 * np.arange(1, 11)
    truth = np.stack([0 * theta, 0 * theta, np.sin(theta / 2), np.cos(theta / 2)], axis=1)
    _same_rotation(hand.quaternions, truth)
    np.testing.assert_allclose(hand.positions[:, 0], (100 + np.arange(1, 11)) / 1000)
    np.testing.assert_allclose(hand.stamps, np.arange(10) / 100)
    np.testing.assert_allclose(tip.positions[0], [0.0015, 0.002, 0.003])


def test_c3d_written_by_another_library_gives_markers_and_rigid_bodies(tmp_path: Path) -> None:
    n = 60
    times = np.arange(n) / RATE
    rotations = Rotation.from_rotvec(np.outer(times, [0.3, -0.5, 1.2]))
    origin = np.stack([0.2 + times, 0.1 * np.sin(times), 0.5 + 0 * times], axis=1)
    offsets = np.array([[0.03, 0.0, 0.0], [0.0, 0.04, 0.0], [-0.03, -0.04, 0.02]])
    offsets -= offsets.mean(axis=0)
    cluster = np.stack([origin + rotations.apply(o) for o in offsets], axis=1)  # (T, 3, 3)
    cluster[7, 1] = np.nan  # one marker lost for a frame: the rigid body is not seen there
    path = tmp_path / "take.c3d"
    write_c3d_markers(path, ["ring1", "ring2", "ring3", "tip"], np.concatenate(
        [cluster, origin[:, None, :]], axis=1), RATE)  # fmt: skip
    assert detect_format(path) == "c3d"
    take = read_mocap(path)
    assert take.rate_hz == RATE and take.metres_per_unit == 0.001
    options = ImportOptions(rigid={"ring": ("ring1", "ring2", "ring3")})
    imported = to_bodies(take, options)
    ring = imported.bodies["ring"]
    keep = np.ones(n, dtype=bool)
    keep[7] = False
    assert set(imported.bodies) == {"ring", "tip"} and imported.point_bodies == ("tip",)
    np.testing.assert_allclose(ring.positions, origin[keep], atol=1e-5)  # float32 mm in the file
    relative = rotations[keep] * rotations[0].inv()  # identity at the first complete frame
    angle = (Rotation.from_quat(ring.quaternions) * relative.inv()).magnitude()
    assert angle.max() < 1e-3
    np.testing.assert_allclose(imported.bodies["tip"].positions, origin, atol=1e-5)


def test_kabsch_against_brute_force_on_a_noisy_cluster() -> None:
    rng = np.random.default_rng(3)
    reference = rng.normal(size=(5, 3))
    truth = Rotation.random(random_state=4)
    markers = truth.apply(reference)[None] + rng.normal(scale=0.01, size=(1, 5, 3))
    _, q = rigid_from_markers(np.concatenate([reference[None], markers]))
    found = Rotation.from_quat(q[1])

    def cost(rotation: Rotation) -> float:
        centred = markers[0] - markers[0].mean(axis=0)
        return float(np.sum((rotation.apply(reference - reference.mean(axis=0)) - centred) ** 2))

    samples = Rotation.random(20000, random_state=5)
    assert cost(found) <= min(cost(s) for s in samples)
    assert (found * truth.inv()).magnitude() < 0.05


def test_bad_files_are_one_line_errors_before_allocating(tmp_path: Path) -> None:
    motive = tmp_path / "a.csv"
    motive.write_text("Format Version,1.23,Export Frame Rate,1e9\n\n,,Marker\n,,m\n,,Position\n"
                      "Frame,Time (Seconds),X\n0,0,1\n")  # fmt: skip
    with pytest.raises(FileFormatError, match="1e\\+09 Hz is not between"):
        read_mocap(motive)
    motive.write_text("Format Version,1.23,Export Frame Rate,100\n\n,,Marker,Marker,Marker\n"
                      ",,m,m,m\n,,Position,Position,Position\nFrame,Time (Seconds),X,Y,Z\n"
                      "0,0.01,1,2,3\n1,0.00,1,2,3\n")  # fmt: skip
    with pytest.raises(FileFormatError, match=r"frame 1 at 0\.000000 s does not follow"):
        read_mocap(motive)
    header = bytearray(1024)
    header[0], header[1] = 2, 0x50
    header[2:4] = (4000).to_bytes(2, "little")  # 4000 points
    header[6:8], header[8:10] = (1).to_bytes(2, "little"), (60000).to_bytes(2, "little")
    c3d_file = tmp_path / "big.c3d"
    c3d_file.write_bytes(bytes(header))
    with pytest.raises(FileFormatError, match="more than 5e\\+07 values"):
        read_mocap(c3d_file)
    (tmp_path / "x.txt").write_text("hello\n")
    with pytest.raises(FileFormatError, match="not a C3D, Motive CSV or Vicon CSV"):
        read_mocap(tmp_path / "x.txt")
    with pytest.raises(UserFacingError, match="--map names nope"):
        to_bodies(read_mocap(_tiny_motive(tmp_path)), ImportOptions(rename={"nope": "a"}))


def _tiny_motive(tmp_path: Path) -> Path:
    times, positions, quaternions, valid = _truth(5)
    path = tmp_path / "tiny.csv"
    write_motive_csv(path, ["A", "B"], times, positions, quaternions, valid, rate_hz=RATE)
    return path


def test_body_names_become_ros_name_tokens() -> None:
    assert body_name("Hand:Thumb") == "Hand_Thumb"
    assert body_name("3 cup") == "_3_cup"


def test_a_corrupted_c3d_is_an_error_or_a_take_never_a_crash(tmp_path: Path) -> None:
    # ezc3d crashed the process (segmentation fault) on some of these; the reader used now
    # raises, and the import turns that into one line.
    n = 40
    points = np.stack([np.linspace(0, 1, n), np.zeros(n), np.ones(n)], axis=1)[:, None, :]
    clean = tmp_path / "clean.c3d"
    write_c3d_markers(clean, ["a", "b", "c"], np.repeat(points, 3, axis=1), RATE)
    data = clean.read_bytes()
    rng = np.random.default_rng(1)
    outcomes = {"read": 0, "refused": 0}
    for k in range(60):
        damaged = bytearray(data[: int(rng.integers(512, len(data)))])
        for _ in range(int(rng.integers(1, 20))):
            damaged[int(rng.integers(0, len(damaged)))] = int(rng.integers(0, 256))
        path = tmp_path / f"d{k}.c3d"
        path.write_bytes(bytes(damaged))
        try:
            read_mocap(path, "c3d")
            outcomes["read"] += 1
        except FileFormatError:
            outcomes["refused"] += 1
    assert outcomes["refused"] > 0
