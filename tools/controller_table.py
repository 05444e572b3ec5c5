"""Must-show tables of the variance-criterion controller selection (docs/control.md).

    .venv/bin/python tools/controller_table.py sim [--seeds 9001 9002] [--extension torque] ...
    .venv/bin/python tools/controller_table.py real --real-dir DIR  # peeling/, fender_wiping/

``sim``: per simulator task (plain and hard), on the given seeds, the method and the change-point
peer (ruptures Binseg, RBF cost, on end-effector speed and |force|, told the true number of
boundaries) on the same demonstrations: boundary error (% of duration), extra boundaries,
reference and per-axis mode accuracy, whether force axes came out softer. ``real``: the peeling
recordings against the authors' labels (boundary agreement both ways within 0.5 s, the peer told
the true count) and the fender-wiping recordings (what comes out).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))  # the scoring lives with the tests (one implementation)

import numpy as np  # noqa: E402
from support.kinesthetic_scoring import demo_input, score_task  # noqa: E402

from interaction_segmenter.control.learn import learn  # noqa: E402
from interaction_segmenter.control.settings import ControlSettings  # noqa: E402
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic  # noqa: E402
from interaction_segmenter.sim.kinesthetic_hard import HARD_TASKS, hard_style  # noqa: E402

PLAIN_TASKS = ("grating", "stations", "wiping")


def style_of(task: str):  # type: ignore[no-untyped-def]
    return hard_style(task) if task in HARD_TASKS else kinesthetic_style(task)


def sim_table(seeds: list[int], tasks: list[str], settings: ControlSettings) -> None:
    print(
        f"settings: extensions={list(settings.extensions)} normalisation={settings.normalisation}"
    )
    print(
        "| task | seed | demos | boundary error, method | Binseg peer | extra boundaries "
        "| reference | modes | force axes softer |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for task in tasks:
        for seed in seeds:
            sim = simulate_kinesthetic(seed, style_of(task))
            learned = learn([demo_input(d) for d in sim.demonstrations], settings)
            s = score_task(learned, sim)
            print(
                f"| {task} | {seed} | {len(sim.demonstrations)} | {s.method_error:.2f} % "
                f"| {s.peer_error:.2f} % | {s.extra_boundaries} | {s.reference_correct:.3f} "
                f"| {s.modes_correct:.3f} | {'yes' if s.force_axes_softer else 'no'} |",
                flush=True,
            )


def agreement(
    estimated: list[float], changes: list[float], tolerance: float = 0.5
) -> tuple[float, float]:
    """(share of label changes with an estimate within `tolerance`, share of estimates with a
    label change within it)."""
    if not estimated or not changes:
        return 0.0, 0.0
    e, c = np.asarray(estimated), np.asarray(changes)
    recall = float(np.mean([np.abs(e - x).min() <= tolerance for x in c]))
    precision = float(np.mean([np.abs(c - x).min() <= tolerance for x in e]))
    return recall, precision


def real_table(real: Path, out_png: Path | None) -> None:
    from interaction_segmenter.control.recording import demo_from_recording
    from interaction_segmenter.io.bag_reader import read_recording
    from interaction_segmenter.io.scene import load_scene

    for task in ("peeling", "fender_wiping"):
        folders = sorted(p for p in (real / task).iterdir() if (p / "bag").exists())
        demos, changes = [], []
        for folder in folders:
            scene = load_scene(folder / "scene.yaml")
            recording, _ = read_recording(str(folder / "bag"), scene, warn=False)
            demos.append(demo_from_recording(recording, folder.name))
            labels = folder / "labels.json"
            if labels.exists():
                segments = json.loads(labels.read_text())["segments"]
                changes.append([float(s["t_start"]) for s in segments[1:]])
        peers: dict[int, tuple[float, float]] = {}  # the peer's agreement, once per demo
        for name, options in VARIANTS:
            learned = learn(demos, replace(ControlSettings(), **options))
            print(
                f"{task}, {name}: reference demonstration "
                f"{folders[learned.reference_source].name}, "
                f"{len(learned.units or [])} repetitions as trials"
            )
            real_rows(learned, folders, changes, peers)
            if changes and out_png is not None and not options:
                plot_against_labels(learned, changes, folders, out_png)


# The default and each of its layers switched off alone (an ablation on the real recordings).
VARIANTS: tuple[tuple[str, dict[str, object]], ...] = (
    ("defaults", {}),
    ("tool_frame off", {"tool_frame": False}),
    ("contact_edges mapped", {"contact_edges": "mapped"}),
    ("repetitions off", {"repetitions": "off"}),
)


def coarse(frames):  # type: ignore[no-untyped-def]
    """Every 5th frame (10 Hz): the RBF cost of Binseg is quadratic in the length; the peer is
    given the same signal (speed, |F|) at a rate its run time allows."""
    return frames.frames(slice(None, None, 5))


def real_rows(learned, folders, changes, peers) -> None:  # type: ignore[no-untyped-def]
    from support.kinesthetic_scoring import binseg_boundaries

    sources = learned.sources or learned.demos
    print(
        "| demo | boundaries | label changes | method: changes found / boundaries on a change "
        "| Binseg rbf told the count | force-controlled share of the time |"
    )
    print("|---|---|---|---|---|---|")
    for i, folder in enumerate(folders):
        segments = learned.demo_segments(i)
        estimated = [s.t_end for s in segments[:-1]]
        duration = segments[-1].t_end - segments[0].t_start
        forced = (
            sum(s.t_end - s.t_start for s in segments if "force" in s.modes.values()) / duration
        )
        if changes:
            mine = agreement(estimated, changes[i])
            if i not in peers:
                estimate = binseg_boundaries(coarse(sources[i]), len(changes[i]))
                peers[i] = agreement(estimate, changes[i])
            peer = peers[i]
            print(
                f"| {folder.name} | {len(estimated)} | {len(changes[i])} "
                f"| {mine[0]:.2f} / {mine[1]:.2f} | {peer[0]:.2f} / {peer[1]:.2f} "
                f"| {forced:.2f} |"
            )
        else:
            print(f"| {folder.name} | {len(estimated)} | - | - | - | {forced:.2f} |")


def plot_against_labels(learned, changes, folders, out_png: Path) -> None:  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(folders), 1, figsize=(14, 3.2 * len(folders)), squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        frames = (learned.sources or learned.demos)[i]
        t = frames.times - frames.times[0]
        ax.plot(t, np.linalg.norm(frames.force, axis=1), color="black", lw=0.8, label="|F| (N)")
        for s in learned.demo_segments(i):
            if "force" in s.modes.values():
                ax.axvspan(
                    s.t_start - frames.times[0],
                    s.t_end - frames.times[0],
                    color="tab:orange",
                    alpha=0.25,
                    lw=0,
                )
        for s in learned.demo_segments(i)[:-1]:
            ax.axvline(s.t_end - frames.times[0], color="tab:blue", lw=1.0)
        for c in changes[i]:
            ax.axvline(c - frames.times[0], color="tab:red", lw=0.8, ls=":", ymax=0.5)
        ax.set_title(
            f"{folders[i].name}: learned boundaries (blue, force-controlled shaded) "
            "vs the authors' label changes (red, dotted)"
        )
        ax.set_xlabel("s")
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80)
    print(f"wrote {out_png}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="what", required=True)
    sim = sub.add_parser("sim")
    sim.add_argument("--seeds", type=int, nargs="+", default=[9001, 9002])
    sim.add_argument("--tasks", nargs="+", default=[*PLAIN_TASKS, *HARD_TASKS])
    sim.add_argument("--extension", action="append", default=[])
    sim.add_argument("--set", action="append", default=[], help="setting=value (floats)")
    real = sub.add_parser("real")
    real.add_argument(
        "--real-dir",
        type=Path,
        required=True,
        help="folder of the real recordings: peeling/demo_N and fender_wiping/demo_N",
    )
    real.add_argument("--plot", type=Path, default=None, help="PNG of peeling vs its labels")
    args = parser.parse_args()
    if args.what == "real":
        real_table(args.real_dir, args.plot)
    if args.what == "sim":
        settings = ControlSettings(extensions=tuple(args.extension))
        for item in args.set:
            name, value = item.split("=")
            current = getattr(settings, name)
            parsed = value in ("1", "true", "True") if isinstance(current, bool) else value
            settings = replace(settings, **{name: type(current)(parsed)})
        sim_table(args.seeds, args.tasks, settings)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
