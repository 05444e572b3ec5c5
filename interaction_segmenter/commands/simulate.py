"""`interaction-segmenter simulate`: synthetic demonstrations with ground truth (MCAP bags).

    interaction-segmenter simulate --family assembly --seed 3 [--style brisk] [--parts 4] \\
        [--third-hand] --out DIR [--name NAME] [--plot]
    interaction-segmenter simulate --family kinesthetic --seed 1 [--task grating|stations|wiping] \\
        [--demonstrations N] --out DIR
    interaction-segmenter simulate --family glove --seed 2 [--glove-style person_b] --out DIR
    interaction-segmenter simulate --shipped-set --out bags [--plot]

Each demonstration becomes ``DIR/NAME/`` (rosbag2, MCAP), ``DIR/NAME.scene.yaml`` and its
ground truth (``NAME.labels.json`` for assembly, ``NAME.truth.json`` otherwise); kinesthetic
sets write one bag per demonstration (``NAME_demo0`` ...). ``--plot`` adds ``DIR/NAME.png``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.sim import STYLES, AssemblyStyle
from interaction_segmenter.sim.glove import GLOVE_STYLES
from interaction_segmenter.sim.kinesthetic import TASKS as KINESTHETIC_TASKS

FAMILIES = ("assembly", "kinesthetic", "glove")


@dataclass(frozen=True)
class ShippedItem:
    family: str
    seed: int
    name: str
    style: str = "default"
    parts: int | None = None
    third_hand: bool = False
    task: str = "grating"
    demonstrations: int | None = None


# The shipped set in bags/ (all together < 20 MB). `assembly_demo` is the `make demo` bag:
# both hands (at once for ~3 s), 4 parts, a sub-assembly, a hand-over, two displacement
# touches, the finished assembly lifted for a look, 73 s.
SHIPPED_SET = (
    ShippedItem("assembly", 0, "assembly_demo", "demo", 4),
    ShippedItem("assembly", 5, "assembly_s5_brisk", "brisk", 3),
    ShippedItem("assembly", 8, "assembly_s8_hesitant", "hesitant", 3),
    ShippedItem("kinesthetic", 1, "kinesthetic_s1", demonstrations=6),
    ShippedItem("kinesthetic", 2, "kinesthetic_wiping_s2", task="wiping"),
    # Glove (CLM): train on glove_s1 (one person), test on the others (another person).
    ShippedItem("glove", 1, "glove_s1", "person_a"),
    ShippedItem("glove", 11, "glove_s2", "person_b"),
    ShippedItem("glove", 21, "glove_long", "person_b_long"),
)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--family", choices=FAMILIES, help="scenario family")
    parser.add_argument("--seed", type=int, help="random seed (the same seed, the same bag)")
    parser.add_argument(
        "--style",
        default="default",
        choices=sorted([*STYLES, "demo"]),
        help="assembly demonstrator style (default: %(default)s)",
    )
    parser.add_argument(
        "--glove-style",
        default="default",
        choices=sorted(GLOVE_STYLES),
        help="glove: demonstrator style (default: %(default)s)",
    )
    parser.add_argument("--parts", type=int, help="assembly: number of parts, 3-6")
    parser.add_argument(
        "--third-hand",
        action="store_true",
        help="assembly: a helper's hand across the table takes the hand-over",
    )
    parser.add_argument(
        "--task",
        default="grating",
        choices=sorted(KINESTHETIC_TASKS),
        help="kinesthetic task (default: %(default)s)",
    )
    parser.add_argument(
        "--demonstrations",
        type=int,
        help="kinesthetic: number of demonstrations (default: 12, wiping 3)",
    )
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--name", help="base name of the outputs (default: FAMILY_sSEED)")
    parser.add_argument("--plot", action="store_true", help="also draw NAME.png")
    parser.add_argument(
        "--shipped-set",
        action="store_true",
        help="regenerate the whole shipped set (bags/) into --out",
    )


def _assembly_style(name: str) -> AssemblyStyle:
    if name == "demo":
        # The default demonstrator, a little slower and with longer pauses: a calm
        # demonstration that is easy to follow in a replay.
        return replace(
            STYLES["default"],
            reach_speed_m_s=0.22,
            transport_speed_m_s=0.18,
            idle_gap_s=(1.5, 3.5),
            long_idle_probability=0.45,
            touches=(2, 2),
            sub_assembly_probability=1.0,
            handover_probability=1.0,
        )
    return STYLES[name]


def _simulate_one(item: ShippedItem, out: Path, plot: bool, demonstrations: int | None) -> str:
    """Simulate and write one item; returns a one-line summary."""
    from interaction_segmenter.sim import bags, plots

    if item.family == "assembly":
        from interaction_segmenter.sim import simulate_assembly

        try:
            style = _assembly_style(item.style)
            if item.third_hand:
                style = replace(style, third_hand=True)
            sim = simulate_assembly(item.seed, style, item.parts)
        except ValueError as error:
            raise UserFacingError(f"--parts: {error}") from error
        files = bags.write_assembly(sim, out, item.name)
        if plot:
            plots.plot_assembly(sim, out / f"{item.name}.png")
        return (
            f"{files.bag}: {sim.duration:.1f} s, {len(sim.scene.objects)} parts, "
            f"{sum(len(s.stamps) for s in sim.samples.values())} pose messages"
        )
    if item.family == "kinesthetic":
        from interaction_segmenter.sim.kinesthetic import kinesthetic_style as task_style
        from interaction_segmenter.sim.kinesthetic import simulate_kinesthetic

        kinesthetic_style = task_style(item.task)
        demonstrations = demonstrations if demonstrations is not None else item.demonstrations
        if demonstrations is not None:
            if demonstrations < 1:
                raise UserFacingError(f"--demonstrations: must be >= 1, got {demonstrations}")
            kinesthetic_style = replace(kinesthetic_style, n_demonstrations=demonstrations)
        kinesthetic = simulate_kinesthetic(item.seed, kinesthetic_style)
        written = bags.write_kinesthetic(kinesthetic, out, item.name)
        if plot:
            plots.plot_kinesthetic(kinesthetic, out / f"{item.name}.png")
        return f"{out / item.name}_demo*: {len(written)} demonstrations"
    from interaction_segmenter.sim import simulate_glove

    glove = simulate_glove(item.seed, GLOVE_STYLES[item.style])
    files = bags.write_glove(glove, out, item.name)
    if plot:
        plots.plot_glove(glove, out / f"{item.name}.png")
    return f"{files.bag}: {len(glove.frame_labels)} glove frames"


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserFacingError(f"--out {out}: is not a folder")
    if args.shipped_set:
        if args.family or args.seed is not None:
            raise UserFacingError("--shipped-set takes no --family / --seed")
        items = list(SHIPPED_SET)
    else:
        if args.family is None or args.seed is None:
            raise UserFacingError("give --family and --seed (or --shipped-set)")
        if args.family != "assembly":
            for option, value in (
                ("--style", args.style != "default"),
                ("--parts", args.parts is not None),
                ("--third-hand", args.third_hand),
            ):
                if value:
                    raise UserFacingError(f"{option} applies to the assembly family only")
        if args.family != "glove" and args.glove_style != "default":
            raise UserFacingError("--glove-style applies to the glove family only")
        name = args.name or f"{args.family}_s{args.seed}"
        if args.family != "kinesthetic" and args.task != "grating":
            raise UserFacingError("--task applies to the kinesthetic family only")
        style = args.glove_style if args.family == "glove" else args.style
        items = [
            ShippedItem(args.family, args.seed, name, style, args.parts, args.third_hand, args.task)
        ]
    out.mkdir(parents=True, exist_ok=True)
    for number, item in enumerate(items, start=1):
        print(
            f"[{number}/{len(items)}] {item.family} seed {item.seed} -> {item.name} ...",
            file=sys.stderr,
            flush=True,
        )
        summary = _simulate_one(item, out, args.plot, args.demonstrations)
        print(f"[{number}/{len(items)}] wrote {summary}", file=sys.stderr, flush=True)
    return 0
