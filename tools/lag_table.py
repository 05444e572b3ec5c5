"""Accuracy of the shipped model against the smoothing lag, with the detection latency each
lag costs (docs/crf.md, "Two speeds of truth"). Held-out simulator seeds of another style.

    .venv/bin/python tools/lag_table.py [--seeds 31 32] [--style hesitant]
        [--decoder threshold|marginal|viterbi]

With --decoder marginal or viterbi the rows are the live decision at each lag (as the tracker
makes it) and a last row `exact` the offline decision with the whole recording.

    .venv/bin/python tools/lag_table.py --exact-vs-lag

prints, per shipped bag, how many hand- and object-object transitions of the exact offline
decision (whole recording) are not within 1 s of the live one at the model's lag, for the
'marginal' decoder and the paper preset.

    .venv/bin/python tools/lag_table.py --objects [--seeds 91 92] [--style realistic]

prints the object-object pairs decided by their CRF's MAP sequence (`viterbi`, object phases
`crf`) at the lags OBJECT_LAGS and exact, on the shipped assembly bags and the seeds, block
rule, without the last OBJECT_LAGS[-1] seconds of each recording (undecided at the longest).

Prints a Markdown table: per lag, hand- and finger-object transition precision, recall and
timing std, transitions matched at most 1 s apart. The detection latency of a confirmed event
is the lag itself (its provisional event comes at once, with lag 0's accuracy).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.io.bag_reader import read_tracks
from interaction_segmenter.io.labels import labels_for_scene, load_results
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.model import DECODERS
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.scoring import (
    TransitionScore,
    evaluate_results,
    score_transitions,
)
from interaction_segmenter.phases.settings import decoder_preset
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly

LAGS = (0.0, 0.25, 0.5, 1.0)
OBJECT_LAGS = (1.0, 5.0, 10.0, 30.0)
BAGS = ("assembly_demo", "assembly_s5_brisk", "assembly_s8_hesitant")


def exact_against_lag(bags, shipped) -> None:
    """Transitions of the exact decision not within 1 s of the one at the model's lag."""
    models = {
        "marginal": dataclasses.replace(shipped, decoder="marginal"),
        "paper preset (viterbi)": decoder_preset(shipped, "paper"),
    }
    print("| decoder | bag | hand-object: differing / live | object-object: differing / live |")
    print("|---|---|---|---|")
    for label, model in models.items():
        for name, (tracks, scene, _labels) in zip(BAGS, bags, strict=True):
            exact, _ = analyze_tracks(tracks, scene, model, exact=True)
            live, _ = analyze_tracks(tracks, scene, model, exact=False)
            span = (float(tracks.times[0]), float(tracks.times[-1]) - model.smoothing_lag_s)
            found = {(p.a, p.b): p.intervals for p in exact.phases}
            cells = []
            for members in (scene.hands, scene.objects):
                differing = total = 0
                for phase in live.phases:
                    if phase.a not in members:
                        continue
                    s = score_transitions(
                        phase.intervals, found.get((phase.a, phase.b), []), span, 0.05, 1.0
                    )
                    differing += s.false_positives + s.false_negatives
                    total += s.true_positives + s.false_negatives
                cells.append(f"{differing} / {total}")
            print(f"| {label} | {name} | {cells[0]} | {cells[1]} |")


def object_rows(recordings, shipped) -> None:
    """Object-object precision / recall of the CRF's MAP decision against the lag."""
    print("| lag (s) | data | TP | FP | FN | precision | recall | object phases / true |")
    print("|---|---|---|---|---|---|---|---|")
    paper = decoder_preset(shipped, "paper")
    for lag in [*OBJECT_LAGS, "exact"]:
        lag_s = OBJECT_LAGS[0] if lag == "exact" else lag
        model = dataclasses.replace(paper, smoothing_lag_s=lag_s)
        for name, group in recordings.items():
            total, found, true = TransitionScore(), 0, 0
            for tracks, scene, labels in group:
                results, _ = analyze_tracks(tracks, scene, model, exact=lag == "exact")
                span = (float(tracks.times[0]), float(tracks.times[-1]) - OBJECT_LAGS[-1])
                pairs, _ = evaluate_results(results, labels, scene, span)
                total = sum((p.score for p in pairs if p.kind == "object"), total)
                found += sum(len(p.intervals) for p in results.phases if p.a in scene.objects)
                true += sum(len(p.intervals) for p in labels.phases if p.a in scene.objects)
            label = lag if lag == "exact" else format(lag, "g")
            print(
                f"| {label} | {name} | {total.true_positives} | {total.false_positives} | "
                f"{total.false_negatives} | {total.precision:.3f} | {total.recall:.3f} | "
                f"{found} / {true} |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[31, 32])
    parser.add_argument("--style", default="hesitant", choices=sorted(STYLES))
    parser.add_argument("--decoder", choices=DECODERS, default=None, help="default: the model's")
    parser.add_argument("--objects", action="store_true", help="object pairs (see above)")
    parser.add_argument("--exact-vs-lag", action="store_true", help="see above")
    args = parser.parse_args()
    shipped = load_model(default_model_path())
    if args.objects or args.exact_vs_lag:
        bags_dir = Path(__file__).resolve().parents[1] / "bags"
        bags = []
        for name in BAGS:
            scene = load_scene(bags_dir / f"{name}.scene.yaml")
            tracks, _ = read_tracks(bags_dir / name, scene)
            labels, _ = labels_for_scene(
                load_results(bags_dir / f"{name}.labels.json"), scene, name
            )
            bags.append((tracks, scene, labels))
        if args.exact_vs_lag:
            exact_against_lag(bags, shipped)
            return
        sims = []
        for seed in args.seeds:
            sim = simulate_assembly(seed, STYLES[args.style])
            clock = FrameClock(sim.scene.rate_hz)
            tracks = tracks_from_samples(sim.scene.bodies, sim.samples, clock)
            sims.append((tracks, sim.scene, sim.labels))
        object_rows({"shipped bags": bags, f"{args.style} seeds": sims}, shipped)
        return
    if args.decoder is not None:
        shipped = dataclasses.replace(shipped, decoder=args.decoder)
    exact_row = shipped.decoder != "threshold"
    demos = []
    for seed in args.seeds:
        sim = simulate_assembly(seed, STYLES[args.style])
        clock = FrameClock(sim.scene.rate_hz)
        demos.append((tracks_from_samples(sim.scene.bodies, sim.samples, clock), sim))
    print("| lag (s) | kind | TP | FP | FN | precision | recall | timing std (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    for lag in [*LAGS, *(["exact"] if exact_row else [])]:
        lag_s = 1.0 if lag == "exact" else float(lag)
        model = dataclasses.replace(shipped, smoothing_lag_s=lag_s)
        totals: dict[str, TransitionScore] = {}
        for tracks, sim in demos:
            results, _ = analyze_tracks(tracks, sim.scene, model, exact=lag == "exact")
            span = (float(tracks.times[0]), float(tracks.times[-1]) - lag_s)
            pairs, _ = evaluate_results(results, sim.labels, sim.scene, span, max_offset_s=1.0)
            for pair in pairs:
                totals[pair.kind] = totals.get(pair.kind, TransitionScore()) + pair.score
        for kind in ("hand", "finger"):
            s = totals[kind]
            label = lag if lag == "exact" else format(lag, "g")
            print(
                f"| {label} | {kind}-object | {s.true_positives} | {s.false_positives} | "
                f"{s.false_negatives} | {s.precision:.3f} | {s.recall:.3f} | "
                f"{s.timing_std_ms:.0f} |"
            )


if __name__ == "__main__":
    main()
