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


def field_error(source: str, field_path: str, message: str) -> FileFormatError:
    """`source: field_path: message` (the field path is left out when empty)."""
    where = f"{source}: {field_path}: " if field_path else f"{source}: "
    return FileFormatError(where + message)


def read_text_file(path: str | Path) -> str:
    """A UTF-8 text file, or a FileFormatError naming it."""
    source = str(path)
    try:
        return Path(path).read_text(encoding="utf-8")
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


def issue_warnings(notes: Iterable[str], stacklevel: int = 3) -> None:
    """Issue each note as a `FileFormatWarning` (readers collect them, then warn once each)."""
    for note in notes:
        warnings.warn(note, FileFormatWarning, stacklevel=stacklevel)
