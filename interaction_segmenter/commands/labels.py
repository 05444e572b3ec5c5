"""`interaction-segmenter labels`: ELAN (.eaf) / CSV labels to the suite's JSON and back."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from interaction_segmenter.common.errors import UserFacingError, load_json_file
from interaction_segmenter.io.label_exchange import (
    ACTIONS_TIER,
    KINDS,
    Annotation,
    annotations_of,
    guess_kind,
    labels_of,
    read_annotations,
    write_annotations,
)
from interaction_segmenter.io.labels import format_results_json
from interaction_segmenter.io.outputs import check_output_file, write_text_atomic


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", type=Path, help=".eaf, .csv or a JSON label / segments file")
    parser.add_argument("--out", required=True, type=Path, help="the .json, .eaf or .csv to write")
    parser.add_argument(
        "--kind",
        choices=KINDS,
        help="what an .eaf / .csv holds (default: from its tiers: 'a – b' tiers are phases, "
        "one 'actions' tier actions)",
    )
    parser.add_argument(
        "--tier", help="actions: the ELAN / CSV tier that holds them (its annotations only)"
    )
    parser.add_argument(
        "--offset",
        type=float,
        default=0.0,
        help="bag time of the ELAN / CSV time 0, in s (added on reading, subtracted on writing)",
    )
    parser.add_argument("--force", action="store_true", help="replace an existing --out")


def _is_json(path: Path) -> bool:
    return path.suffix.lower() == ".json"


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    check_output_file(out, args.force)
    if _is_json(args.input):
        kind, tiers = annotations_of(load_json_file(args.input), str(args.input))
    else:
        tiers = read_annotations(args.input, args.offset)
        if args.tier is not None:
            if args.tier not in tiers:
                raise UserFacingError(f"--tier {args.tier!r}: not in {args.input} ({list(tiers)})")
            tiers = {
                ACTIONS_TIER: [
                    Annotation(ACTIONS_TIER, a.t_start, a.t_end, a.value) for a in tiers[args.tier]
                ]
            }
        found = args.kind or guess_kind(tiers) or ("actions" if args.tier else None)
        if found is None:
            raise UserFacingError(
                f"{args.input}: cannot tell what its tiers hold: give --kind and, for actions, "
                "--tier"
            )
        kind = found
        if kind == "phases":
            dropped = [
                a.value for items in tiers.values() for a in items if a.value not in ("", "phase")
            ]
            if dropped:
                print(
                    f"note: {len(dropped)} annotation values (e.g. {dropped[0]!r}) are not kept: "
                    "a phase file holds the intervals only"
                )
    if _is_json(out):
        data = labels_of(kind, tiers, str(args.input))
        text = format_results_json(data) if kind == "phases" else json.dumps(data, indent=1)
        write_text_atomic(out, text.rstrip("\n") + "\n")
    else:
        write_annotations(out, tiers, args.offset)
    count = sum(len(items) for items in tiers.values())
    print(f"{kind}: {count} annotations in {len(tiers)} tiers -> {out}")
    return 0
