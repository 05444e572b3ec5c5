"""The `interaction-segmenter` command.

Each subcommand lives in `interaction_segmenter.commands.<module>` and provides
`configure(parser)` and `run(args) -> int`. Modules are imported only when their
subcommand runs, so `--help` stays fast and does not load rclpy.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from interaction_segmenter.common.errors import UserFacingError

__all__ = ["SUBCOMMANDS", "UserFacingError", "main", "register"]


# name -> (module under interaction_segmenter.commands, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {}


def register(name: str, module: str, summary: str) -> None:
    SUBCOMMANDS[name] = (module, summary)


register("simulate", "simulate", "synthetic demonstrations with ground truth (MCAP bags)")
register("train", "train", "train the interaction-phase CRF on labelled bags")
register("evaluate", "evaluate", "score a model's phases and constraints against labels")
register("analyze", "analyze", "offline analysis of a bag: results.json, results.mcap, plots")
register("replay", "replay", "publish a bag on the live ROS graph (with /clock)")
register("run", "run", "start the node suite (and a replay when --bag is given)")
register("train-clm", "train_clm", "learn CLM action interactions from labelled glove bags")
register(
    "segment", "segment", "split a glove recording into actions (CLM): segments.json/.mcap/.png"
)
register("sweep-clm", "sweep_clm", "the CLM paper's experiments: lambda x K sweep, CLM vs FFNN")
register(
    "learn-controller",
    "learn_controller",
    "controller selection and stiffness from kinesthetic demonstrations (variance criterion)",
)
register(
    "import",
    "import_recording",
    "a C3D, Motive CSV or Vicon CSV take as a bag and a scene skeleton",
)
register("labels", "labels", "labels between ELAN (.eaf) / CSV and the suite's JSON files")
register("echo", "echo", "print the messages of a live topic as YAML (like ros2 topic echo)")
register("topics", "topics", "list the live graph's topics with types and endpoints")
register("foxglove", "foxglove", "serve the live graph to Foxglove over its WebSocket protocol")
register("info", "info", "show versions, paths and the ROS middleware this install uses")


def build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="interaction-segmenter",
        description="Interaction phases, constraints, action segments and stiffness "
        "from manipulation demonstrations (ROS 2 Jazzy).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, summary) in SUBCOMMANDS.items():
        sub_parser = sub.add_parser(name, help=summary, description=summary)
        if name == chosen:
            commands = importlib.import_module(f"interaction_segmenter.commands.{module}")
            commands.configure(sub_parser)
            sub_parser.set_defaults(_run=commands.run)
    return parser


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    line: str | None = None,
) -> str:
    """Warnings for users: one line, without the internal file and line they came from."""
    return f"warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    warnings.formatwarning = _one_line_warning
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        with _out_locked(args):
            return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except UserFacingError as error:
        print(f"interaction-segmenter {args.command}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        # A full disk, a read-only file system, no permission: the environment, not a bug of
        # ours. The outputs are written under temporary names (io/outputs.py), so the
        # previous ones are still whole.
        print(f"interaction-segmenter {args.command}: error: {_os_error(error)}", file=sys.stderr)
        return 2


def _os_error(error: OSError) -> str:
    where = f"{error.filename}: " if error.filename else ""
    return f"{where}{error.strerror or error} (the previous outputs are left as they were)"


def _out_locked(args: argparse.Namespace) -> contextlib.AbstractContextManager[None]:
    """Every command writing an `--out` holds a lock on it (io/outputs.py `out_lock`): a
    second command on the same `--out` is refused instead of the last writer winning."""
    out = getattr(args, "out", None)
    if not isinstance(out, Path):
        return contextlib.nullcontext()
    from interaction_segmenter.io.outputs import out_lock

    return out_lock(out)


if __name__ == "__main__":
    sys.exit(main())
