"""Errors shared by every layer (kept out of cli.py so io/ and core/ never import the CLI)."""

from __future__ import annotations


class UserFacingError(Exception):
    """An error whose message is meant for the user (bad file, bad option): no traceback."""
