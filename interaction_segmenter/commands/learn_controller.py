"""`interaction-segmenter learn-controller`: controller selection and stiffness from kinesthetic
demonstrations (the variance criterion, method 3).

    interaction-segmenter learn-controller [--scene S.yaml] --bag D1 --bag D2 ... --out DIR

Without --scene, each bag's scene is the one next to it (NAME.scene.yaml), as for `analyze`.

Writes into DIR:
  controller.json   what controller_node runs (format in control/model_file.py), with a
                    SEDS field per reaching segment and the mean reference path
                    (control/reaching.py)
  segments.json     per --bag (as given) its segments on its own bag clock, and metadata
                    (schema_version, t0 per bag, the reference demonstration)
  controller.mcap   one MCAP file for Foxglove: per bag (topics prefixed /NAME/) its end-
                    effector and object poses and wrench as recorded, and the stiffness of
                    its segments (CartesianStiffness on /NAME/stiffness at each segment start)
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

import numpy as np
from tqdm import tqdm

from interaction_segmenter.commands.arguments import add_allow_damaged
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import Scene
from interaction_segmenter.control.demo import DemoInputError
from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.model_file import (
    model_from_learned,
    save_controller,
    segments_file,
)
from interaction_segmenter.control.reaching import fit_reaching, reference_path
from interaction_segmenter.control.recording import demo_from_recording
from interaction_segmenter.control.segmentation import Segment
from interaction_segmenter.control.settings import EXTENSIONS, ControlSettings
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.labels import results_metadata
from interaction_segmenter.io.outputs import check_output_dir, staged_outputs, write_text_atomic
from interaction_segmenter.io.scene import load_scene, scene_next_to
from interaction_segmenter.io.timeline_file import Extra, bag_prefix, write_timeline
from interaction_segmenter.io.typestore import project_typestore


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scene",
        action="append",
        type=Path,
        help="scene YAML (once for all bags, or once per bag; default: NAME.scene.yaml beside "
        "each bag)",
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
        "third mode per axis, per segment), tactile (the tactile sum may decide a press for force)",
    )
    parser.add_argument(
        "--force-prior",
        action="store_true",
        help="the old task prior: force is a candidate only above 1.5 N along an axis the tool "
        "moves slower than 0.03 m/s along (off by default; docs/control.md measures it)",
    )
    parser.add_argument("--rate", type=float, help="resampling rate in Hz (default 50)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--force", action="store_true", help="write into a non-empty --out")
    add_allow_damaged(parser)


def run(args: argparse.Namespace) -> int:
    bags: list[str] = args.bag
    scenes: list[Path] = args.scene or [scene_next_to(Path(bag)) for bag in args.bag]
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
        if args.force_prior:
            settings = replace(settings, force_prior=True)
        if args.rate is not None:
            settings = replace(settings, rate_hz=args.rate)
    except ValueError as error:
        raise UserFacingError(str(error)) from None

    demos = []
    per_bag_scenes = scenes * len(bags) if len(scenes) == 1 else scenes
    for bag, scene_path in tqdm(
        list(zip(bags, per_bag_scenes, strict=True)),
        desc="reading",
        unit="bag",
        file=sys.stderr,
        disable=None,  # drawn on a terminal only: no carriage returns in a redirected log
    ):
        scene = load_scene(scene_path)
        recording, report = read_recording(bag, scene, warn=False, allow_damaged=args.allow_damaged)
        for warning in report.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        demos.append(demo_from_recording(recording, bag))

    steps = tqdm(total=len(demos) + 4, desc="learning", file=sys.stderr, disable=None)

    def progress(message: str) -> None:
        steps.set_postfix_str(message[-40:])
        steps.update(1)

    try:
        learned = learn(demos, settings, progress)
    except DemoInputError as error:
        raise UserFacingError(str(error)) from None
    finally:
        steps.close()
    for demo in learned.sources or learned.demos:
        for reason, count in demo.dropped.items():
            print(f"warning: {demo.name}: {count} samples dropped ({reason})", file=sys.stderr)

    reference_scene = load_scene(per_bag_scenes[learned.reference_source])
    reaching = fit_reaching(learned, settings.seed)
    model = model_from_learned(
        learned, bags[learned.reference_source], reference_scene, reaching, reference_path(learned)
    )
    per_demo = {bag: learned.demo_segments(i) for i, bag in enumerate(bags)}
    segments = segments_file(per_demo)
    t0 = float(learned.times[0])
    segments["metadata"] = {
        **results_metadata(t0, reference_demo=bags[learned.reference_source]),
        "units": {"time": "s on each bag's header clock", "stiffness": "N/m"},
        "t0_per_bag": {
            bag: float((learned.sources or learned.demos)[i].times[0]) for i, bag in enumerate(bags)
        },
    }
    # All outputs are written into a staging folder and moved into --out together: a full
    # disk leaves the previous ones whole.
    with staged_outputs(out) as staging:
        save_controller(model, staging / "controller.json")
        write_text_atomic(staging / "segments.json", json.dumps(segments, indent=1) + "\n")
        written = [staging / "controller.json", staging / "segments.json"]
        scenes_of = dict(zip(bags, per_bag_scenes, strict=True))
        write_timeline(
            staging / "controller.mcap",
            [(Path(bag), _input_topics(load_scene(scenes_of[bag]))) for bag in bags],
            _stiffness_messages(per_demo, model.damping_ratio),
            allow_damaged=args.allow_damaged,
        )
        written.append(staging / "controller.mcap")
        if not args.no_plots:
            from interaction_segmenter.control.plots import plot_all

            written.extend(plot_all(learned, staging))
    print(f"reference demonstration: {bags[learned.reference_source]}")
    if learned.units:
        print(
            f"repetitive: {len(learned.units)} repetitions (one contact each) of {len(bags)} "
            "demonstrations are the trials; the segments below are one repetition's"
        )
    print(f"times in s since t0 = {t0:.3f} s (its first sample, on its bag clock)")
    print(
        f"{'segment':>7} {'t_start':>8} {'t_end':>8} {'reference':>10}  x y z   stiffness x/y/z N/m"
    )
    for i, s in enumerate(learned.segmentation.segments):
        modes = " ".join(s.modes[a][0].upper() for a in "xyz")
        stiffness = "/".join(f"{s.stiffness[a]:.0f}" for a in "xyz")
        print(
            f"{i:>7} {s.t_start - t0:8.2f} {s.t_end - t0:8.2f} {s.reference:>10}  {modes}   "
            f"{stiffness}"
        )
    print("wrote " + ", ".join(str(out / p.name) for p in written))
    return 0


STIFFNESS = "interaction_segmenter_msgs/msg/CartesianStiffness"
AXES6 = ("x", "y", "z", "rx", "ry", "rz")


def _input_topics(scene: Scene) -> list[str]:
    streams = (scene.wrench_topic, scene.tactile_topic, scene.tf_topic)
    return [*(scene.topic_of(b) for b in scene.tracked_bodies), *(t for t in streams if t)]


def _stiffness_messages(per_demo: dict[str, list[Segment]], damping_ratio: float) -> list[Extra]:
    """Each bag's segments as the setpoints controller_node would publish at their starts."""
    store = project_typestore()
    types = store.types
    out: list[Extra] = []
    for bag, segments in per_demo.items():
        topic = f"{bag_prefix(Path(bag)) if len(per_demo) > 1 else ''}/stiffness"
        for index, segment in enumerate(segments):
            ns = round(segment.t_start * 1e9)
            header = types["std_msgs/msg/Header"](
                stamp=types["builtin_interfaces/msg/Time"](
                    sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
                ),
                frame_id=segment.reference,
            )
            message = types[STIFFNESS](
                header=header,
                stiffness=np.array([float(segment.stiffness.get(a, 0.0)) for a in AXES6]),
                damping_ratio=float(damping_ratio),
                reference_object=segment.reference,
                axis_mode=np.array(
                    [1 if segment.modes.get(a) == "force" else 0 for a in AXES6], dtype=np.uint8
                ),
                segment_index=index,
            )
            out.append((topic, STIFFNESS, ns, bytes(store.serialize_cdr(message, STIFFNESS))))
    return out
