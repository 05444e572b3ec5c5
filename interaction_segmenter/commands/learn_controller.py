"""`interaction-segmenter learn-controller`: controller selection and stiffness from kinesthetic
demonstrations (the variance criterion, method 3).

    interaction-segmenter learn-controller --scene S.yaml --bag D1 --bag D2 ... --out DIR

Writes into DIR:
  controller.json   what controller_node runs (format in control/model_file.py)
  segments.json     per --bag (as given) its segments on its own bag clock
  aligned.png       aligned demonstrations with variance envelopes per reference frame
  criteria.png      C = Var*_win - Var*_trial of position and force per axis and frame
  segmentation.png  reference frame and per-axis variable of interest, psi1 / psi2, theta
  stiffness.png     the stiffness profile per axis and per segment
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.control.demo import DemoInputError
from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.model_file import (
    model_from_learned,
    save_controller,
    segments_file,
)
from interaction_segmenter.control.recording import demo_from_recording
from interaction_segmenter.control.settings import EXTENSIONS, ControlSettings
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.outputs import check_output_dir, write_text_atomic
from interaction_segmenter.io.scene import load_scene


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene",
        action="append",
        required=True,
        type=Path,
        help="scene YAML (once for all bags, or once per bag)",
    )
    parser.add_argument(
        "--bag", action="append", required=True, help="demonstration bag (repeat, >= 2)"
    )
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument(
        "--normalisation",
        choices=("separate", "shared"),
        default=None,
        help="variance normalisation: separate (default; each variance min-max normalised on "
        "its own, the paper's) or shared (one scale per parameter)",
    )
    parser.add_argument(
        "--extension",
        action="append",
        choices=EXTENSIONS,
        default=None,
        help="extra candidates: torque (rotational axes: orientation vs torque), velocity (a "
        "third mode per axis)",
    )
    parser.add_argument("--rate", type=float, help="resampling rate in Hz (default 50)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--force", action="store_true", help="write into a non-empty --out")


def run(args: argparse.Namespace) -> int:
    bags: list[str] = args.bag
    scenes: list[Path] = args.scene
    if len(bags) < 2:
        raise UserFacingError("give at least two --bag (demonstrations to compare)")
    if len(scenes) not in (1, len(bags)):
        raise UserFacingError(f"{len(scenes)} --scene for {len(bags)} --bag: one, or one per bag")
    if len(set(bags)) != len(bags):
        raise UserFacingError("the same --bag is given twice")
    out = check_output_dir(args.out, args.force)
    settings = ControlSettings()
    try:
        if args.normalisation:
            settings = replace(settings, normalisation=args.normalisation)
        if args.extension:
            settings = replace(settings, extensions=tuple(dict.fromkeys(args.extension)))
        if args.rate is not None:
            settings = replace(settings, rate_hz=args.rate)
    except ValueError as error:
        raise UserFacingError(str(error)) from None

    demos = []
    per_bag_scenes = scenes * len(bags) if len(scenes) == 1 else scenes
    for bag, scene_path in tqdm(
        list(zip(bags, per_bag_scenes, strict=True)), desc="reading", unit="bag", file=sys.stderr
    ):
        scene = load_scene(scene_path)
        recording, report = read_recording(bag, scene, warn=False)
        for warning in report.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        demos.append(demo_from_recording(recording, bag))

    steps = tqdm(total=len(demos) + 4, desc="learning", file=sys.stderr)

    def progress(message: str) -> None:
        steps.set_postfix_str(message[-40:])
        steps.update(1)

    try:
        learned = learn(demos, settings, progress)
    except DemoInputError as error:
        raise UserFacingError(str(error)) from None
    finally:
        steps.close()
    for demo in learned.demos:
        for reason, count in demo.dropped.items():
            print(f"warning: {demo.name}: {count} samples dropped ({reason})", file=sys.stderr)

    out.mkdir(parents=True, exist_ok=True)
    reference_scene = load_scene(per_bag_scenes[learned.reference_demo])
    model = model_from_learned(learned, bags[learned.reference_demo], reference_scene)
    save_controller(model, out / "controller.json")
    per_demo = {bag: learned.demo_segments(i) for i, bag in enumerate(bags)}
    write_text_atomic(out / "segments.json", json.dumps(segments_file(per_demo), indent=1) + "\n")
    written = [out / "controller.json", out / "segments.json"]
    if not args.no_plots:
        from interaction_segmenter.control.plots import plot_all

        written.extend(plot_all(learned, out))
    print(f"reference demonstration: {bags[learned.reference_demo]}")
    print(
        f"{'segment':>7} {'t_start':>8} {'t_end':>8} {'reference':>10}  x y z   stiffness x/y/z N/m"
    )
    for i, s in enumerate(learned.segmentation.segments):
        modes = " ".join(s.modes[a][0].upper() for a in "xyz")
        stiffness = "/".join(f"{s.stiffness[a]:.0f}" for a in "xyz")
        print(f"{i:>7} {s.t_start:8.2f} {s.t_end:8.2f} {s.reference:>10}  {modes}   {stiffness}")
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
