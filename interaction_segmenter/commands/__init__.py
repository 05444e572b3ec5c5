"""Subcommands of the `interaction-segmenter` command (see cli.py)."""
