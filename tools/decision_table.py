"""The ablation of the phase decision rules (docs/crf.md, "Decisions"): every rule with the
same shipped CRF weights, on the shipped assembly bags and on held-out simulator seeds of
every style (none of them used to train the model or to choose a setting).

    .venv/bin/python tools/decision_table.py [--seeds 91 92] [--styles default brisk ...]
        [--no-bags]

Styles: those of `sim.assembly` and `real_patterns` (`sim.real_patterns`: hands resting on
released parts, placements held on, brushes of a carried part by a free hand).

"Viterbi" is the MAP label sequence of each pair, "exact marginals" each frame's posterior of
the whole recording (both then the fingers' majority vote); "live" rules decide with the lag,
as the live tracker does. Prints a Markdown table per data group: hand-object and
object-object transition precision /
recall under the paper's block rule and with matches at most 1 s apart, the timing std of the
matched transitions (<= 1 s), the object-object phases found per true one (fragments), and
the constraints found with their worst error. Every rule is scored on the same span (the
last second of a recording, undecided live, is left out for all).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.common.types import PoseTracks, Results, Scene
from interaction_segmenter.io.bag_reader import read_tracks
from interaction_segmenter.io.labels import labels_for_scene, load_results
from interaction_segmenter.io.scene import load_scene
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.phases.settings import decoder_preset
from interaction_segmenter.phases.stillness import StillnessSettings
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly
from interaction_segmenter.sim.real_patterns import simulate_real_patterns

BAGS = ("assembly_demo", "assembly_s5_brisk", "assembly_s8_hesitant")
UNDECIDED_S = 1.0  # the end of a recording left out of every score
REAL_PATTERNS_STYLE = "real_patterns"  # sim.real_patterns
STILLNESS = StillnessSettings()  # the still-hand gate's settings of the threshold pipeline


@dataclass(frozen=True)
class Rule:
    name: str
    model: Callable[[InteractionModel], InteractionModel]
    exact: bool = True  # offline exact decision; False: as live (the model's lag)


def _replace(**changes: object) -> Callable[[InteractionModel], InteractionModel]:
    return lambda model: dataclasses.replace(model, **changes)  # type: ignore[arg-type]


def _shipped_layers(model: InteractionModel, **changes: object) -> InteractionModel:
    """The layers of the shipped threshold pipeline (lag 1 s, hysteresis 0.6 / 0.1, stillness
    gate, rigid objects) whatever the model file now says."""
    layers = {
        "decoder": "threshold",
        "threshold": 0.6,
        "release_threshold": 0.1,
        "smoothing_lag_s": 1.0,
        "object_phases": "rigid",
    }
    layers.update(changes)
    return dataclasses.replace(model, **layers)  # type: ignore[arg-type]


def _decoded(decoder: str, objects: str, gate: bool, lag_s: float = 1.0):
    """A rule of the shipped weights decided by `decoder` with no hysteresis."""
    return lambda m: dataclasses.replace(
        m,
        decoder=decoder,
        object_phases=objects,
        stillness=STILLNESS if gate else None,
        smoothing_lag_s=lag_s,
        vote_rule="majority",
    )


def rules(shipped: InteractionModel) -> list[Rule]:
    paper = decoder_preset(shipped, "paper")
    return [
        Rule(
            "threshold (lag 1 s, hysteresis 0.6/0.1) + stillness gate, rigid objects",
            lambda m: _shipped_layers(m, stillness=STILLNESS),
        ),
        Rule(
            "threshold (lag 1 s, hysteresis 0.6/0.1), rigid objects",
            lambda m: _shipped_layers(m, stillness=None),
        ),
        Rule(
            "filtered p > 0.5 (no lag), CRF objects",
            lambda m: _shipped_layers(
                m,
                threshold=0.5,
                release_threshold=0.5,
                smoothing_lag_s=0.0,
                stillness=None,
                object_phases="crf",
            ),
        ),
        Rule("Viterbi, CRF objects (paper preset)", lambda m: paper),
        Rule("Viterbi, rigid objects", _decoded("viterbi", "rigid", gate=False)),
        Rule("Viterbi + stillness gate, rigid objects", _decoded("viterbi", "rigid", gate=True)),
        Rule("exact marginals p > 0.5, CRF objects", _decoded("marginal", "crf", gate=False)),
        Rule("exact marginals p > 0.5, rigid objects", _decoded("marginal", "rigid", gate=False)),
        Rule(
            "exact marginals p > 0.5 + stillness gate, rigid objects",
            _decoded("marginal", "rigid", gate=True),
        ),
        Rule(
            "live: fixed-lag Viterbi (1 s), CRF objects (paper preset)",
            lambda m: dataclasses.replace(paper, smoothing_lag_s=1.0),
            exact=False,
        ),
        Rule(
            "live: fixed-lag Viterbi (1 s) + stillness gate, rigid objects",
            _decoded("viterbi", "rigid", gate=True),
            exact=False,
        ),
        Rule(
            "live: fixed-lag marginals (1 s) p > 0.5 + stillness gate, rigid objects",
            _decoded("marginal", "rigid", gate=True),
            exact=False,
        ),
    ]


@dataclass
class Tally:
    """One rule's scores summed over a group of recordings."""

    hand: dict[str, TransitionScore] = field(default_factory=dict)  # matching rule -> score
    objects: dict[str, TransitionScore] = field(default_factory=dict)
    true_attachments: int = 0
    found_attachments: int = 0  # detected object-object phases
    worst_fragments: int = 0  # most detected phases overlapping one true attachment
    constraints_true: int = 0
    constraints_found: int = 0
    constraints_extra: int = 0  # found for pairs never attached
    worst_mm: float = 0.0
    worst_deg: float = 0.0


MATCHING = {"block": None, "<=1s": 1.0}


def add_recording(tally: Tally, results: Results, labels: Results, scene: Scene, span) -> None:
    for rule, offset in MATCHING.items():
        pairs, constraints = evaluate_results(results, labels, scene, span, max_offset_s=offset)
        for pair in pairs:
            target = tally.hand if pair.kind == "hand" else tally.objects
            if pair.kind in ("hand", "object"):
                target[rule] = target.get(rule, TransitionScore()) + pair.score
    tally.constraints_true += len(constraints)
    for c in constraints:
        if c.found:
            tally.constraints_found += 1
            tally.worst_mm = max(tally.worst_mm, c.translation_error * 1000)
            tally.worst_deg = max(tally.worst_deg, math.degrees(c.rotation_error))
    labelled = {frozenset((c.parent, c.child)) for c in labels.constraints}
    tally.constraints_extra += sum(
        frozenset((c.parent, c.child)) not in labelled for c in results.constraints
    )
    found = {frozenset((p.a, p.b)): p.intervals for p in results.phases if p.a in scene.objects}
    for true in labels.phases:
        if true.a not in scene.objects:
            continue
        detected = found.get(frozenset((true.a, true.b)), [])
        for start, end in true.intervals:
            overlapping = sum(a < end and b > start for a, b in detected)
            tally.worst_fragments = max(tally.worst_fragments, overlapping)
            tally.true_attachments += 1
    for intervals in found.values():
        tally.found_attachments += len(intervals)


def recordings_of_bags(bags_dir: Path) -> list[tuple[str, PoseTracks, Scene, Results]]:
    out = []
    for name in BAGS:
        scene = load_scene(bags_dir / f"{name}.scene.yaml")
        tracks, _ = read_tracks(bags_dir / name, scene)
        labels, _ = labels_for_scene(load_results(bags_dir / f"{name}.labels.json"), scene, name)
        out.append((name, tracks, scene, labels))
    return out


def simulated(seeds: list[int], style: str) -> list[tuple[str, PoseTracks, Scene, Results]]:
    out = []
    for seed in seeds:
        if style == REAL_PATTERNS_STYLE:
            sim = simulate_real_patterns(seed)
        else:
            sim = simulate_assembly(seed, STYLES[style])
        tracks = tracks_from_samples(sim.scene.bodies, sim.samples, FrameClock(sim.scene.rate_hz))
        out.append((f"{style} {seed}", tracks, sim.scene, sim.labels))
    return out


def _pr(score: TransitionScore | None) -> str:
    if score is None:
        return "n/a"
    return f"{score.precision:.3f} / {score.recall:.3f}"


def table(name: str, recordings, shipped: InteractionModel) -> list[str]:
    lines = [
        f"\n### {name}\n",
        "| decision rule | hand-object P / R (block) | P / R (<= 1 s) | timing std (ms) | "
        "object-object P / R (block) | P / R (<= 1 s) | timing std (ms) | object phases "
        "found / true (most per true) | constraints found / true (+ spurious), worst error |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for rule in rules(shipped):
        model = rule.model(shipped)
        tally = Tally()
        for _label, tracks, scene, labels in recordings:
            results, _ = analyze_tracks(tracks, scene, model, exact=rule.exact)
            span = (float(tracks.times[0]), float(tracks.times[-1]) - UNDECIDED_S)
            add_recording(tally, results, labels, scene, span)
        hand, objects = tally.hand, tally.objects
        lines.append(
            f"| {rule.name} | {_pr(hand.get('block'))} | {_pr(hand.get('<=1s'))} | "
            f"{hand['<=1s'].timing_std_ms:.0f} | {_pr(objects.get('block'))} | "
            f"{_pr(objects.get('<=1s'))} | "
            f"{objects['<=1s'].timing_std_ms if '<=1s' in objects else float('nan'):.0f} | "
            f"{tally.found_attachments} / {tally.true_attachments} ({tally.worst_fragments}) | "
            f"{tally.constraints_found} / {tally.constraints_true} (+{tally.constraints_extra}), "
            f"{tally.worst_mm:.2f} mm / {tally.worst_deg:.2f} deg |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[91, 92])
    styles = [*sorted(STYLES), REAL_PATTERNS_STYLE]
    parser.add_argument("--styles", nargs="+", default=styles, choices=styles)
    parser.add_argument("--no-bags", action="store_true", help="only the simulator seeds")
    args = parser.parse_args()
    shipped = load_model(default_model_path())
    groups = []
    if not args.no_bags:
        bags_dir = Path(__file__).resolve().parents[1] / "bags"
        groups.append(("shipped bags (" + ", ".join(BAGS) + ")", recordings_of_bags(bags_dir)))
    for style in args.styles:
        seeds = " ".join(str(s) for s in args.seeds)
        groups.append((f"{style} seeds {seeds} (held out)", simulated(args.seeds, style)))
    for name, recordings in groups:
        print("\n".join(table(name, recordings, shipped)), flush=True)


if __name__ == "__main__":
    main()
