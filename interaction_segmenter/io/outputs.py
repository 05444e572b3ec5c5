"""Outputs that are never half-written, and output locations checked before the work.

Every file the suite writes goes to a temporary name in the same folder first and is renamed
into place when complete (`os.replace` is atomic on one file system), so a full disk, a crash
or Ctrl-C leaves the previous file or nothing, never a truncated one. Folders (a bag) are
built under a temporary name and renamed the same way.

`check_output_file` / `check_output_dir` run before any work: an `--out` that cannot be
written (a file where a folder is needed, a folder under a file, no write permission, an
existing output without `--force`) is a one-line `UserFacingError` at once, not a traceback
after minutes of analysis.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from interaction_segmenter.common.errors import UserFacingError


def _writable_parent(path: Path, what: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    existing = parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise UserFacingError(f"{what} {path}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UserFacingError(f"{what} {path}: no permission to write in {existing}")


def check_output_file(path: str | Path, force: bool, what: str = "--out") -> Path:
    """`path` may be written: its folder can be made and written, and an existing file is only
    replaced with `force` (a folder is never replaced)."""
    out = Path(path)
    if out.is_dir():
        raise UserFacingError(f"{what} {out}: is a folder; give a file name")
    if out.exists() and not force:
        raise UserFacingError(f"{what} {out}: exists; --force replaces it")
    _writable_parent(out, what)
    return out


def check_output_dir(path: str | Path, force: bool, what: str = "--out") -> Path:
    """`path` may be used as an output folder: not a file, creatable and writable, and, when
    it exists and is not empty, only with `force`."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UserFacingError(f"{what} {out}: is a file, not a folder")
    if out.is_dir():
        if any(out.iterdir()) and not force:
            raise UserFacingError(f"{what} {out}: exists and is not empty; --force writes into it")
        if not os.access(out, os.W_OK | os.X_OK):
            raise UserFacingError(f"{what} {out}: no permission to write in it")
    else:
        _writable_parent(out, what)
    return out


def _process_umask() -> int:
    # os.umask can only be read by setting it; done once, at import, before any thread.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# Output files get the permissions a plain open() would give them (mkstemp makes them 0600,
# which would keep results from the rest of a lab's group).
_FILE_MODE = 0o666 & ~_process_umask()


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary file name beside `path`; renamed to `path` when the block ends normally,
    removed when it raises."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.fchmod(handle, _FILE_MODE)
    os.close(handle)
    try:
        yield Path(temporary)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)


def build_dir_atomic(path: str | Path, build: Callable[[Path], object]) -> None:
    """`build(folder)` fills a fresh temporary folder (it must not exist yet, as rosbags'
    Writer wants); on success the folder replaces `path`."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    workspace = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    staging = workspace / target.name  # created by `build` with the process umask
    try:
        build(staging)
        if target.exists():
            shutil.rmtree(target) if target.is_dir() else target.unlink()
        os.replace(staging, target)
    finally:
        shutil.rmtree(workspace, ignore_errors=True)


@contextmanager
def out_lock(path: str | Path, what: str = "--out") -> Iterator[None]:
    """Hold an exclusive lock on output `path` while a command writes it: a second command
    on the same `--out` is refused at once instead of the last writer silently winning. The
    lock is a file in the temporary folder named by a hash of the real path (the same
    whether or not `path` exists yet, and nothing is left in the user's folders); the kernel
    releases it when the process ends, so a crashed command never leaves a stale lock."""
    import fcntl  # POSIX only, like the rest of the suite's file handling
    import hashlib

    target = os.path.realpath(path)
    folder = Path(tempfile.gettempdir()) / "interaction-segmenter-locks"
    try:
        folder.mkdir(exist_ok=True)
        if folder.stat().st_uid == os.getuid():
            os.chmod(folder, 0o1777)  # shared by every user's commands, like /tmp itself
        name = hashlib.sha256(target.encode("utf-8", "surrogateescape")).hexdigest()[:32]
        handle = open(folder / f"{name}.lock", "a+b")  # noqa: SIM115 (closed below)
    except OSError:
        yield  # no usable temporary folder: run unlocked rather than not at all
        return
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UserFacingError(
                f"{what} {path}: another interaction-segmenter command is writing it"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@contextmanager
def staged_outputs(out: str | Path) -> Iterator[Path]:
    """A fresh folder beside `out` for all of a command's outputs. When the block ends
    normally, each entry of the folder replaces the one of that name in `out` (a rename on
    the same file system: it cannot fail for a full disk); files of `out` the command does
    not write are kept. When the block raises (a full disk, no permission, Ctrl-C), `out` is
    left exactly as it was and the folder is removed: never new results.json beside old
    plots, or results.json without its results.mcap."""
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.staged.", dir=target.parent))
    os.chmod(staging, 0o777 & ~_process_umask())
    try:
        yield staging
        target.mkdir(exist_ok=True)
        for entry in sorted(staging.iterdir()):
            destination = target / entry.name
            if destination.is_dir() and not destination.is_symlink():
                shutil.rmtree(destination)  # an older results.mcap folder
            os.replace(entry, destination)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
