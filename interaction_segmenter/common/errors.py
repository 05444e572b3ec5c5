"""Errors and warnings every room shares.

`UserFacingError`: a mistake of the user's (bad argument, unusable input file); the CLI prints
its message as one line and exits 2, without a traceback.

`FileFormatError` is raised for any input file we cannot use; its message always starts with the
file and, where it applies, the field path (``scene.yaml: hands.right_hand: expected a list of
body names``). It derives from `UserFacingError` and from `ValueError` for library callers.

`FileFormatWarning` is issued (python `warnings`) for things we tolerate but the user should
know about, e.g. unknown keys in a scene file shared with other tools.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any


class UserFacingError(Exception):
    """An error whose message is meant for the user (no traceback)."""


class FileFormatError(UserFacingError, ValueError):
    """An input file is malformed; the message names the file and the field."""


class FileFormatWarning(UserWarning):
    """An input file holds something we ignore (unknown key, dropped sample, ...)."""


def printable(text: str, limit: int = 80) -> str:
    """`text` for a one-line message: control characters escaped, cut after `limit`."""
    shown = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    return shown if len(shown) <= limit else f"{shown[:limit]}... ({len(shown)} chars)"


def field_error(source: str, field_path: str, message: str) -> FileFormatError:
    """`source: field_path: message` on one line (the field path is left out when empty)."""
    where = f"{source}: {printable(field_path)}: " if field_path else f"{source}: "
    return FileFormatError(where + printable(message, limit=400))


MAX_TEXT_FILE_BYTES = 64 * 1024 * 1024  # scenes, labels, models: far below this


def read_text_file(path: str | Path, max_bytes: int = MAX_TEXT_FILE_BYTES) -> str:
    """A UTF-8 text file, or a FileFormatError naming it. Only regular files are read, and at
    most `max_bytes` (a FIFO would block, /dev/zero would fill the memory)."""
    source = str(path)
    try:
        file = Path(path)
        if file.exists() and not file.is_file():
            raise FileFormatError(f"{source}: not a regular file")
        with file.open("rb") as stream:
            data = stream.read(max_bytes + 1)
        if len(data) > max_bytes:
            raise FileFormatError(f"{source}: larger than {max_bytes // 2**20} MiB")
        return data.decode("utf-8")
    except OSError as error:
        raise FileFormatError(f"{source}: cannot read: {error.strerror or error}") from error
    except UnicodeDecodeError as error:
        raise FileFormatError(f"{source}: not UTF-8 text ({error.reason})") from error


def load_json_file(path: str | Path) -> Any:
    """Parse a JSON file; errors name the file, line and column. Builds plain data only."""
    text = read_text_file(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise FileFormatError(
            f"{path}: malformed JSON: line {error.lineno}, column {error.colno}: {error.msg}"
        ) from error
    except RecursionError:
        raise FileFormatError(f"{path}: JSON nested too deeply (more than ~1000 levels)") from None


def issue_warnings(notes: Iterable[str], stacklevel: int = 3) -> None:
    """Issue each note as a `FileFormatWarning` (readers collect them, then warn once each)."""
    for note in notes:
        warnings.warn(note, FileFormatWarning, stacklevel=stacklevel)
