"""`interaction-segmenter train`: fit the interaction-phase CRF on labelled bags.

    interaction-segmenter train --scene S.yaml --bag BAG --labels L.json
        [--scene ... --bag ... --labels ...] --out MODEL.json

`--scene`, `--bag` and `--labels` repeat together (recordings may have different bodies); a
single `--scene` applies to every bag. Progress (one line per L-BFGS iteration) goes to stderr.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from pathlib import Path

from interaction_segmenter.commands.arguments import add_recording_arguments, recording_triples
from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.phases.model import FEATURE_TRANSFORMS, OBJECT_PHASE_MODES
from interaction_segmenter.phases.stillness import StillnessSettings
from interaction_segmenter.phases.training import TrainingRecording, train_model
from interaction_segmenter.phases.voting import VOTE_RULES

MAX_LAG_S = 10.0  # a longer smoothing lag delays every decision beyond any live use


def configure(parser: argparse.ArgumentParser) -> None:
    add_recording_arguments(parser)
    parser.add_argument("--out", required=True, type=Path, help="model JSON to write")
    parser.add_argument("--force", action="store_true", help="replace an existing --out")
    parser.add_argument(
        "--window",
        action="append",
        type=float,
        metavar="SECONDS",
        help="feature window length; repeat for multi-scale (default 0.1)",
    )
    parser.add_argument(
        "--transform",
        choices=FEATURE_TRANSFORMS,
        default="sqrt",
        help="feature transform after scaling (default sqrt)",
    )
    parser.add_argument("--l2", type=float, default=1e-4, help="L2 penalty (default 1e-4)")
    parser.add_argument(
        "--lag",
        type=float,
        default=1.0,
        metavar="SECONDS",
        help="fixed-lag smoothing of the decisions (default 1.0; 0: plain filtering)",
    )
    parser.add_argument(
        "--threshold",
        type=float,
        default=0.6,
        help="start a phase when its probability exceeds this (default 0.6)",
    )
    parser.add_argument(
        "--release-threshold",
        type=float,
        default=0.2,
        help="end a phase when its probability falls below this (hysteresis, default 0.2; "
        "equal to --threshold: none)",
    )
    parser.add_argument("--decimation", type=int, default=1, help="CRF on every n-th frame")
    parser.add_argument("--vote-rule", choices=VOTE_RULES, default="majority")
    parser.add_argument("--max-iterations", type=int, default=200)
    parser.add_argument(
        "--hand-label-em",
        type=int,
        default=0,
        metavar="ROUNDS",
        help="hand-level labels: refine the latent finger labels by up to this many rounds of "
        "hard EM (default 0: every finger of a labelled hand is in the phase)",
    )
    parser.add_argument(
        "--stillness",
        choices=("on", "off"),
        default="on",
        help="gate finger-object phases on object motion, so that stillness alone keeps no "
        "phase alive (phases.stillness; default on)",
    )
    parser.add_argument(
        "--object-phases",
        choices=OBJECT_PHASE_MODES,
        default="rigid",
        help="object-object phases: the CRF, or rigid attachment (default rigid)",
    )


# A recording shorter than this cannot teach or test transitions (a 1- or 10-message bag
# would otherwise train and score "perfectly").
MIN_RECORDING_S = 2.0


def training_recordings(args: argparse.Namespace) -> list[TrainingRecording]:
    """Read every (scene, bag, labels) triple; errors name the file and field.

    Labels are checked against the scene (pairs it does not have: one warning; none it has:
    an error) and against the recording's time span (outside it: an error).
    """
    from interaction_segmenter.io.bag_reader import read_tracks
    from interaction_segmenter.io.labels import check_label_times, labels_for_scene, load_results
    from interaction_segmenter.io.scene import load_scene

    recordings = []
    for scene_path, bag, label_path in recording_triples(args):
        scene = load_scene(scene_path)
        tracks, _ = read_tracks(bag, scene)
        if tracks.n_frames == 0:
            raise UserFacingError(f"{bag}: no frame could be formed from the scene's pose topics")
        first, last = float(tracks.times[0]), float(tracks.times[-1])
        if last - first < MIN_RECORDING_S:
            raise UserFacingError(
                f"{bag}: only {last - first:.2f} s ({tracks.n_frames} frames) of data; "
                f"a labelled recording needs at least {MIN_RECORDING_S:g} s"
            )
        labels, notes = labels_for_scene(load_results(label_path), scene, str(label_path))
        for note in notes:
            print(f"warning: {note}", file=sys.stderr)
        check_label_times(labels, first, last, str(label_path))
        recordings.append(TrainingRecording(tracks, scene, labels))
        print(f"read {bag}: {tracks.n_frames} frames, {len(scene.bodies)} bodies", file=sys.stderr)
    return recordings


def _finite(name: str, value: float) -> None:
    if not math.isfinite(value):
        raise UserFacingError(f"{name} must be a finite number, got {value}")


def run(args: argparse.Namespace) -> int:
    from interaction_segmenter.io.outputs import check_output_file
    from interaction_segmenter.phases.model_file import save_model

    check_output_file(args.out, args.force)  # before minutes of training, not after
    windows = tuple(args.window or [0.1])
    for window in windows:
        _finite("--window", window)
    for name, value in (
        ("--l2", args.l2),
        ("--lag", args.lag),
        ("--threshold", args.threshold),
        ("--release-threshold", args.release_threshold),
    ):
        _finite(name, value)
    if args.lag > MAX_LAG_S:
        raise UserFacingError(f"--lag must be at most {MAX_LAG_S:g} s, got {args.lag:g}")
    if any(w <= 0 for w in windows) or args.l2 < 0 or args.lag < 0 or args.decimation < 1:
        raise UserFacingError("--window must be > 0, --l2 and --lag >= 0, --decimation >= 1")
    if not 0.0 < args.threshold < 1.0:
        raise UserFacingError("--threshold must be between 0 and 1")
    release = args.release_threshold
    if not 0.0 <= release <= args.threshold:
        raise UserFacingError("--release-threshold must be between 0 and --threshold")
    if args.hand_label_em < 0:
        raise UserFacingError("--hand-label-em must be >= 0")
    if args.lag > 0 and args.decimation != 1:
        raise UserFacingError("--lag needs --decimation 1")
    recordings = training_recordings(args)
    started = time.monotonic()

    def progress(kind: str, iteration: int, objective: float) -> None:
        elapsed = time.monotonic() - started
        if kind.endswith(" EM"):
            print(
                f"  {kind:13s} round {iteration}: {objective:.0f} latent finger labels changed",
                file=sys.stderr,
            )
            return
        print(
            f"  {kind:13s} iteration {iteration:4d}  objective {objective:.6f}  ({elapsed:.1f} s)",
            file=sys.stderr,
        )

    try:
        model = train_model(
            recordings,
            windows_s=windows,
            decimation=args.decimation,
            l2=args.l2,
            feature_transform=args.transform,
            vote_rule=args.vote_rule,
            max_iterations=args.max_iterations,
            progress=progress,
            em_iterations=args.hand_label_em,
        )
    except ValueError as error:
        raise UserFacingError(str(error)) from None
    for kind, count in model.metadata["labelled_frames"].items():
        latent = count["latent_in_phase"]
        note = f" ({latent} from hand-level labels)" if latent else ""
        print(
            f"{kind}: {count['in_phase']} of {count['frames']} pair-frames labelled in a phase"
            f"{note}",
            file=sys.stderr,
        )
    command = ["interaction-segmenter", "train"]
    scenes = args.scene if len(args.scene) > 1 else args.scene[:1]
    for index, (bag, labels) in enumerate(zip(args.bag, args.labels, strict=True)):
        if index < len(scenes):
            command += ["--scene", str(scenes[index])]
        command += ["--bag", str(bag), "--labels", str(labels)]
    for window in windows:
        command += ["--window", f"{window:g}"]
    command += ["--transform", args.transform, "--l2", f"{args.l2:g}", "--lag", f"{args.lag:g}"]
    command += ["--threshold", f"{args.threshold:g}", "--release-threshold", f"{release:g}"]
    command += ["--object-phases", args.object_phases, "--stillness", args.stillness]
    if args.hand_label_em:
        command += ["--hand-label-em", str(args.hand_label_em)]
    command += ["--out", str(args.out)]
    metadata = dict(model.metadata)
    metadata["command"] = shlex.join(command)
    import dataclasses

    model = dataclasses.replace(
        model,
        smoothing_lag_s=float(args.lag),
        threshold=float(args.threshold),
        release_threshold=float(release),
        object_phases=args.object_phases,
        stillness=StillnessSettings() if args.stillness == "on" else None,
        metadata=metadata,
    )
    save_model(model, args.out)
    print(f"wrote {args.out} ({time.monotonic() - started:.1f} s)")
    return 0
