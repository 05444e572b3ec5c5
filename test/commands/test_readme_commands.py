"""The README's commands (as `tools/readme_commands.py` extracts and runs them) are commands
this CLI has, with arguments it accepts; the full run, which executes them in a scratch copy of
the repository and checks their outputs, is `tools/readme_commands.py` (a few minutes)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from interaction_segmenter.cli import SUBCOMMANDS, build_parser

TOOL = Path(__file__).resolve().parents[2] / "tools" / "readme_commands.py"


def _tool():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("readme_commands", TOOL)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("readme_commands", module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_every_readme_command_parses_with_the_cli() -> None:
    commands = _tool().readme_commands()
    used = {c.argv[0] for c in commands if not c.argv[0].startswith("-")}
    assert {"analyze", "import", "labels", "learn-controller", "segment", "train-clm"} <= used
    for command in commands:
        if command.argv[0] in ("--help",):
            continue
        assert command.argv[0] in SUBCOMMANDS, command.line
        args = build_parser(command.argv).parse_args(command.argv)  # exits on a bad argument
        assert args.command == command.argv[0]


def test_outputs_named_after_a_command_are_collected() -> None:
    tool = _tool()
    found = tool._outputs(["#  out/c/controller.json   what it is", "#  out/c/a.png, b.png"])
    assert found == ["out/c/controller.json", "out/c/a.png", "out/c/b.png"]
    assert tool._outputs(["#  out/corpus/NAME/...   one folder per bag"]) == []
