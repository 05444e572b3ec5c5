"""Outputs are complete or absent, and unusable --out locations are refused before any work."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import pytest

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.io.outputs import (
    build_dir_atomic,
    check_output_dir,
    check_output_file,
    write_text_atomic,
)


def test_a_failed_write_leaves_the_previous_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "model.json"
    write_text_atomic(target, "old\n")

    class DiskFullError(OSError):
        pass

    def full(self: Path, text: str, encoding: str) -> int:
        self.open("w").write(text[:3])  # part of it reaches the disk, then the disk is full
        raise DiskFullError(errno.ENOSPC, "No space left on device")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Path, "write_text", full)
        with pytest.raises(DiskFullError):
            write_text_atomic(target, "new and much longer\n")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.json"]


def test_a_failed_folder_build_leaves_nothing(tmp_path: Path) -> None:
    def build(folder: Path) -> None:
        folder.mkdir()
        (folder / "part.mcap").write_bytes(b"half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        build_dir_atomic(tmp_path / "results.mcap", build)
    assert list(tmp_path.iterdir()) == []
    build_dir_atomic(tmp_path / "results.mcap", lambda f: (f.mkdir(), (f / "a").write_text("x")))
    assert (tmp_path / "results.mcap" / "a").read_text() == "x"
    assert [p.name for p in tmp_path.iterdir()] == ["results.mcap"]


def test_output_files_are_checked_before_the_work(tmp_path: Path) -> None:
    existing = tmp_path / "model.json"
    existing.write_text("{}")
    with pytest.raises(UserFacingError, match="exists; --force replaces it"):
        check_output_file(existing, force=False)
    assert check_output_file(existing, force=True) == existing
    with pytest.raises(UserFacingError, match="is a folder"):
        check_output_file(tmp_path, force=True)
    with pytest.raises(UserFacingError, match="is a file, not a folder"):
        check_output_file(existing / "under" / "m.json", force=False)
    assert check_output_file(tmp_path / "new" / "deeper" / "m.json", force=False)


def test_output_folders_are_checked_before_the_work(tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(UserFacingError, match="is a file, not a folder"):
        check_output_dir(a_file, force=True)
    with pytest.raises(UserFacingError, match="is a file, not a folder"):
        check_output_dir(a_file / "out", force=False)
    full = tmp_path / "full"
    full.mkdir()
    (full / "results.json").write_text("{}")
    with pytest.raises(UserFacingError, match="not empty; --force"):
        check_output_dir(full, force=False)
    assert check_output_dir(full, force=True) == full
    assert check_output_dir(tmp_path / "fresh", force=False)


def test_a_folder_without_write_permission_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Tests run as root, which may write anywhere: ask the permission check itself.
    locked = tmp_path / "locked"
    locked.mkdir()
    monkeypatch.setattr(os, "access", lambda path, mode: Path(path) != locked)
    with pytest.raises(UserFacingError, match="no permission to write in"):
        check_output_dir(locked / "out", force=False)
    with pytest.raises(UserFacingError, match="no permission to write in"):
        check_output_file(locked / "m.json", force=False)


def test_written_files_get_the_permissions_of_a_plain_open(tmp_path: Path) -> None:
    """Not mkstemp's 0600: a lab's group must be able to read the results."""
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    written = tmp_path / "results.json"
    write_text_atomic(written, "{}")
    assert stat.S_IMODE(written.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)
