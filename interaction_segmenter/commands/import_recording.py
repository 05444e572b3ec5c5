"""`interaction-segmenter import`: a C3D, Motive CSV or Vicon CSV take as a bag and a scene;
with ``--glove``, a data glove's CSV too (its JointState stream, for `segment`)."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Mapping
from pathlib import Path

import yaml

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.types import BodySamples, Scene, StreamSamples
from interaction_segmenter.io.bag_writer import write_bag
from interaction_segmenter.io.glove_csv import read_glove_csv
from interaction_segmenter.io.mocap_files import read_mocap
from interaction_segmenter.io.mocap_import import ImportOptions, to_bodies
from interaction_segmenter.io.outputs import (
    build_dir_atomic,
    check_output_dir,
    write_text_atomic,
)
from interaction_segmenter.io.scene import parse_scene, scene_to_dict


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="C3D, Motive CSV or Vicon CSV export")
    parser.add_argument(
        "--out",
        required=True,
        type=Path,
        help="the bag folder to write; its scene goes beside it as OUT.scene.yaml",
    )
    parser.add_argument(
        "--format", default="auto", choices=("auto", "c3d", "motive", "vicon"), help="file format"
    )
    parser.add_argument(
        "--map",
        action="append",
        default=[],
        metavar="NAME=body",
        help="call the file's body or marker NAME `body` (repeatable)",
    )
    parser.add_argument(
        "--rigid",
        action="append",
        default=[],
        metavar="body=M1,M2,M3",
        help="a rigid body made of three or more of the file's markers (repeatable)",
    )
    parser.add_argument(
        "--hand",
        action="append",
        default=[],
        metavar="hand=f1,f2,f3",
        help="a hand and its finger bodies, for the scene (repeatable); the rest are objects",
    )
    parser.add_argument(
        "--up",
        default="auto",
        choices=("auto", "y", "z"),
        help="the file's up axis (auto: Motive Y, Vicon Z, C3D its POINT:Y_SCREEN, else Z)",
    )
    parser.add_argument(
        "--start-time",
        type=float,
        default=0.0,
        help="stamp of the first frame in s (default 0: bag times are times into the take)",
    )
    parser.add_argument(
        "--glove",
        type=Path,
        help="a data glove's CSV (time,<joint>,...; time in s since the take's first frame): "
        "written as sensor_msgs/JointState, for `segment`",
    )
    parser.add_argument(
        "--glove-body", help="with --glove: the imported body that wears the glove (required)"
    )
    parser.add_argument(
        "--glove-topic",
        default="/glove/joint_states",
        help="with --glove: the JointState topic (default /glove/joint_states)",
    )
    parser.add_argument("--force", action="store_true", help="replace an existing bag and scene")


def _pairs(values: list[str], option: str) -> dict[str, str]:
    pairs: dict[str, str] = {}
    for value in values:
        name, sep, target = value.partition("=")
        if not sep or not name.strip() or not target.strip():
            raise UserFacingError(f"{option} {value!r}: expected NAME=VALUE")
        if name.strip() in pairs:
            raise UserFacingError(f"{option}: {name.strip()!r} given twice")
        pairs[name.strip()] = target.strip()
    return pairs


def _lists(values: list[str], option: str) -> dict[str, tuple[str, ...]]:
    return {
        name: tuple(v.strip() for v in members.split(",") if v.strip())
        for name, members in _pairs(values, option).items()
    }


def skeleton_text(imported_scene: dict, point_bodies: tuple[str, ...], report: list[str]) -> str:
    """The scene as YAML, headed by comments saying how the take was converted."""
    lines = [
        "# Scene written by `interaction-segmenter import`: check it, then name the hands",
        "# (hands: {right_hand: [thumb, index, middle]}) and keep the objects.",
        *(f"# {line}" for line in report),
    ]
    if point_bodies:
        lines.append(
            "# single markers (markers: point; position only, their orientation is never used): "
            + ", ".join(point_bodies)
        )
    body = yaml.safe_dump(imported_scene, sort_keys=False, default_flow_style=None)
    return "\n".join(lines) + "\n" + body


def with_glove(
    scene: Scene,
    bodies: Mapping[str, BodySamples],
    args: argparse.Namespace,
    start_time: float,
) -> tuple[Scene, dict[str, StreamSamples], str]:
    """The scene with the glove stream (the body wearing it tracked, not an object), the
    stream on the bag's clock, and a report line."""
    body = args.glove_body
    if not body:
        raise UserFacingError("--glove needs --glove-body BODY: the imported body wearing it")
    if body not in scene.objects or body not in bodies:
        raise UserFacingError(
            f"--glove-body {body!r}: not an imported body other than a finger "
            f"(bodies: {', '.join(scene.objects)})"
        )
    glove = read_glove_csv(args.glove)
    stamps = glove.stamps + start_time
    scene = dataclasses.replace(
        scene,
        objects=tuple(o for o in scene.objects if o != body),
        glove_body=body,
        joint_state_topic=args.glove_topic,
    )
    line = (
        f"glove {args.glove}: {len(stamps)} samples of {len(glove.names)} joints over "
        f"{stamps[-1] - stamps[0]:.2f} s on {args.glove_topic}, worn by {body}"
    )
    return scene, {args.glove_topic: StreamSamples(stamps, glove.values, glove.names)}, line


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    scene_path = out.parent / f"{out.name}.scene.yaml"
    check_output_dir(out, args.force)
    if scene_path.exists() and not args.force:
        raise UserFacingError(f"{scene_path}: exists; --force replaces it")
    options = ImportOptions(
        up=args.up,
        rename=_pairs(args.map, "--map"),
        rigid=_lists(args.rigid, "--rigid"),
        hands=_lists(args.hand, "--hand"),
        start_time=args.start_time,
    )
    take = read_mocap(args.file, args.format)
    imported = to_bodies(take, options)
    scene, report = imported.scene, list(imported.report)
    streams: dict[str, StreamSamples] = {}
    if args.glove is not None:
        scene, streams, line = with_glove(scene, imported.bodies, args, options.start_time)
        report.append(line)
    elif args.glove_body:
        raise UserFacingError("--glove-body is for --glove")
    data = scene_to_dict(scene)
    parse_scene(data, str(scene_path))  # never write a scene we could not read back
    seen = {name: samples for name, samples in imported.bodies.items() if len(samples.stamps)}
    # cli holds the lock on --out while the command runs
    build_dir_atomic(
        out,
        lambda folder: write_bag(
            folder, scene, seen, streams, overwrite=False, transport_delay=False
        ),
    )
    write_text_atomic(scene_path, skeleton_text(data, imported.point_bodies, report))
    for line in report:
        print(line)
    print(f"wrote {out} ({sum(len(s.stamps) for s in seen.values())} poses) and {scene_path}")
    return 0
