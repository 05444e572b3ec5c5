"""Run the README's commands as written, in a scratch copy of the repository, and check that
each one exits 0 and writes what the README says it writes.

    .venv/bin/python tools/readme_commands.py            # run them all (a few minutes)
    .venv/bin/python tools/readme_commands.py --list     # only show what would run

Which commands: the lines of the README's ``bash`` blocks that start with
``.venv/bin/interaction-segmenter`` (continuation lines joined), except the live ones (`run`,
`replay`, `echo`, `topics`, `foxglove`: they need a DDS graph or run until stopped; their
tests cover them). ``make``, ``colcon``, ``ros2`` and ``pip`` lines are for other set-ups.

Inputs the README assumes a user has are made first, in the scratch copy: ``corpus/`` (two
shipped assembly bags with scenes and labels beside them, the layout `simulate` writes) and
``take.csv`` (a Motive CSV export, format 1.24 layout, of ``bags/assembly_s5_brisk`` whose
``base_plate`` is called "Base Plate", as a Motive asset name would be), and ``glove_take.csv``
with ``glove.csv`` (the hand and objects of ``bags/glove_s2`` as a Motive CSV, its glove
joint angles as a CSV: `support.mocap_exports.write_glove_take`).

Checks: exit status 0, its ``--out`` exists afterwards, and so does every ``out/...`` path
named in the comment lines after the command (``#  out/demo/results.json ...``; later names of
a comma list are in the same folder).
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PREFIX = ".venv/bin/interaction-segmenter"
LIVE = {"run", "replay", "echo", "topics", "foxglove"}


@dataclass
class ReadmeCommand:
    line: int
    argv: list[str]  # after the program name
    outputs: list[str] = field(default_factory=list)


def _outputs(comments: list[str]) -> list[str]:
    found: list[str] = []
    for comment in comments:
        match = re.search(r"(out/[^\s,]+)((?:,\s*[\w./]+\.\w+)*)", comment)
        if not match or "NAME" in match.group(1) or "..." in match.group(1):
            continue
        first = match.group(1).rstrip("/")
        found.append(first)
        folder = first.rsplit("/", 1)[0]
        for name in (n.strip() for n in match.group(2).split(",")):
            if name:
                found.append(name if name.startswith("out/") else f"{folder}/{name}")
    return found


def readme_commands(readme: Path = REPO / "README.md") -> list[ReadmeCommand]:
    commands: list[ReadmeCommand] = []
    in_block = False
    current: ReadmeCommand | None = None
    pending = ""
    comments: list[str] = []
    for number, raw in enumerate(readme.read_text(encoding="utf-8").splitlines(), start=1):
        line = raw.strip()
        if line.startswith("```"):
            if in_block and current is not None:
                current.outputs = _outputs(comments)
            in_block, current, comments, pending = line == "```bash", None, [], ""
            continue
        if not in_block:
            continue
        if pending or line.startswith(PREFIX):
            text = pending + " " + line if pending else line
            if text.endswith("\\"):
                pending = text[:-1].strip()
                continue
            pending = ""
            if current is not None:
                current.outputs = _outputs(comments)
            words = shlex.split(text, comments=True)
            current = ReadmeCommand(number, words[1:])
            comments = []
            if current.argv and current.argv[0] not in LIVE:
                commands.append(current)
            else:
                current = None
        elif line.startswith("#") and current is not None:
            comments.append(line)
        elif line and current is not None:
            current.outputs = _outputs(comments)
            current, comments = None, []
    return commands


def _prepare(root: Path) -> None:
    """The inputs the README's commands assume (see the module docstring)."""
    for name in ("bags", "config"):
        shutil.copytree(REPO / name, root / name, symlinks=True)
    (root / ".venv").symlink_to((REPO / ".venv").resolve())
    corpus = root / "corpus"
    corpus.mkdir()
    for name in ("assembly_s5_brisk", "assembly_s8_hesitant"):
        shutil.copytree(REPO / "bags" / name, corpus / name)
        for suffix in (".scene.yaml", ".labels.json"):
            shutil.copy(REPO / "bags" / f"{name}{suffix}", corpus / f"{name}{suffix}")
    sys.path.insert(0, str(REPO / "test"))
    sys.path.insert(0, str(REPO))
    from support.mocap_exports import write_glove_take, write_motive_csv

    from interaction_segmenter.io.bag_reader import read_tracks
    from interaction_segmenter.io.scene import load_scene

    bag = REPO / "bags" / "assembly_s5_brisk"
    tracks, _ = read_tracks(bag, load_scene(REPO / "bags" / "assembly_s5_brisk.scene.yaml"))
    names = ["Base Plate" if b == "base_plate" else b for b in tracks.bodies]
    write_motive_csv(
        root / "take.csv",
        names,
        tracks.times,
        tracks.positions,
        tracks.quaternions,
        tracks.valid,
        rate_hz=120.0,
        version="1.24",
    )
    glove = REPO / "bags" / "glove_s2"
    write_glove_take(
        glove, glove.with_suffix(".scene.yaml"), root / "glove_take.csv", root / "glove.csv"
    )


def run_all(root: Path, commands: list[ReadmeCommand]) -> int:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    failures = 0
    for command in commands:
        started = time.monotonic()
        result = subprocess.run(
            [PREFIX, *command.argv], cwd=root, env=env, capture_output=True, text=True
        )
        named = command.argv[command.argv.index("--out") + 1] if "--out" in command.argv else None
        expected = [*command.outputs, *([named] if named else [])]
        missing = [path for path in expected if not (root / path).exists()]
        ok = result.returncode == 0 and not missing
        failures += not ok
        status = "ok  " if ok else "FAIL"
        print(
            f"{status} README.md:{command.line}  interaction-segmenter {shlex.join(command.argv)}"
            f"  ({time.monotonic() - started:.0f} s; exit {result.returncode}; "
            f"{len(expected) - len(missing)}/{len(expected)} outputs there)",
            flush=True,
        )
        if not ok:
            print("   missing: " + ", ".join(missing) if missing else "", end="")
            print("\n   " + "\n   ".join(result.stderr.strip().splitlines()[-5:]))
    print(f"{len(commands) - failures} passed, {failures} failed")
    return 1 if failures else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="show the commands, run nothing")
    parser.add_argument("--keep", type=Path, help="work in this folder and keep it")
    args = parser.parse_args()
    commands = readme_commands()
    if args.list:
        for command in commands:
            print(f"README.md:{command.line}  {shlex.join(command.argv)}  -> {command.outputs}")
        return 0
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=False)
        _prepare(args.keep)
        return run_all(args.keep, commands)
    with tempfile.TemporaryDirectory(prefix="readme_commands.") as scratch:
        _prepare(Path(scratch))
        return run_all(Path(scratch), commands)


if __name__ == "__main__":
    sys.exit(main())
