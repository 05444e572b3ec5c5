"""Held-out evaluation over glove styles (issue 23, must show 1) and over the training size.

`heldout_run` (run r): per object count a training sequence of a training style, scored on
new sequences of every test style (seeds never used to choose a default: 6000 + 100 i + r),
CLM and FFNN in the same run on the same features (the FFNN: its own labels; the CLM: after
the optimal permutation). `training_size_run`: the CLM trained on the first n of five
sequences of different people (styles in turn), scored on new people.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.baselines import ffnn_labels, train_ffnn
from interaction_segmenter.actions.evaluation import Labelled, clm_accuracy
from interaction_segmenter.actions.features import n_objects_of
from interaction_segmenter.actions.layers import label_accuracy

# (training style, test styles): one group per object count.
HELD_OUT_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "person_a",
        ("person_b", "glove_other_slow", "person_d_fast", "person_b_long", "person_d_fast_long"),
    ),
    ("person_c_3obj", ("person_c_3obj",)),
    ("person_e_4obj", ("person_e_4obj",)),
)
TRAINING_PEOPLE = ("person_a", "person_b", "person_d_fast", "person_a", "person_b")
NEW_PEOPLE = ("glove_other_slow", "person_b_long")

Sequences = Callable[[int, str], Labelled]


@dataclass(frozen=True)
class StyleScore:
    run: int
    train_style: str
    style: str
    seed: int
    frames: int
    clm: float
    ffnn: float
    clm_train: float
    ffnn_train: float
    ablations: dict[str, float] = field(default_factory=dict)  # CLM variants, same sequences


# Each layer of ours switched off alone, and all of them (the CLM as published + our solver).
ABLATIONS: dict[str, dict[str, object]] = {
    "no per-sequence units": {"per_sequence": False},
    "no anchors": {"anchor_weight": 0.0},
    "joint weight 1": {"joint_weight": 1.0},
    "none of the three": {"per_sequence": False, "anchor_weight": 0.0, "joint_weight": 1.0},
    "no distance columns": {"distance_weight": 0.0},
    "balanced pairs (option)": {"balanced_pairs": True},
}


def _ffnn(model: clm.ClmModel, train: Sequence[Labelled], seed: int) -> Callable[[Labelled], float]:
    """The FFNN on the model's scaled features (each sequence in its own units)."""
    inputs = np.concatenate([model.scaling.apply(f) for f, _ in train])
    labels = [label for _, lab in train for label in clm.frame_labels(lab)]
    network = train_ffnn(inputs, labels, seed)

    def accuracy(data: Labelled) -> float:
        predicted = ffnn_labels(network, model.scaling.apply(data[0]))
        return label_accuracy(predicted, clm.frame_labels(data[1]))

    return accuracy


def training_sequence(sequences: Sequences, seed: int, style: str) -> Labelled:
    """The sequence of ``seed``, or of seed + 10 000, + 20 000, ... until one shows every action.

    A training sequence must demonstrate every action: no supervised method can learn a label
    it never saw (the CLM would have a layer too few, the FFNN a class too few). With three or
    four objects the simulator's target length cuts off the last pick of about 1 in 20
    sequences; those are skipped as training sequences (new sequences are kept as they are).
    """
    for attempt in range(100):
        data = sequences(seed + 10_000 * attempt, style)
        wanted = 1 + n_objects_of(data[0].values.shape[1])  # every object and "empty"
        if len(set(clm.frame_labels(data[1]))) == wanted:
            return data
    raise ValueError(f"no sequence of style {style} near seed {seed} shows every action")


def heldout_run(
    run: int,
    sequences: Sequences,
    settings: clm.ClmSettings,
    groups: Sequence[tuple[str, Sequence[str]]] = HELD_OUT_GROUPS,
    ablations: bool = False,
    ablation_names: Sequence[str] | None = None,
) -> list[StyleScore]:
    """``ablations``: also the CLM variants of `ABLATIONS` (``ablation_names``: these only)."""
    scores: list[StyleScore] = []
    for g, (train_style, styles) in enumerate(groups):
        train = training_sequence(sequences, 5000 + 100 * g + run, train_style)
        model = clm.train([train], replace(settings, seed=run))
        variants = {}
        chosen = {
            name: change
            for name, change in ABLATIONS.items()
            if ablation_names is None or name in ablation_names
        }
        for name, change in chosen.items() if ablations else ():
            changed = replace(settings, seed=run, **change)  # type: ignore[arg-type]
            if set(change) == {"anchor_weight"}:  # same prototypes: only the dynamics change
                variants[name] = replace(model, anchor_weight=changed.anchor_weight)
            else:
                variants[name] = clm.train([train], changed)
        ffnn = _ffnn(model, [train], run)
        clm_train, ffnn_train = clm_accuracy(model, *train), ffnn(train)
        for style in styles:
            seed = 6000 + 100 * len(scores) + run  # a block of 100 seeds per test style
            new = sequences(seed, style)
            scores.append(
                StyleScore(
                    run,
                    train_style,
                    style,
                    seed,
                    new[0].n_frames,
                    clm_accuracy(model, *new),
                    ffnn(new),
                    clm_train,
                    ffnn_train,
                    {name: clm_accuracy(v, *new) for name, v in variants.items()},
                )
            )
    return scores


@dataclass(frozen=True)
class SizeScore:
    run: int
    n_sequences: int
    clm: float  # mean over the new people
    ffnn: float


def training_size_run(
    run: int, sequences: Sequences, settings: clm.ClmSettings, sizes: Sequence[int]
) -> list[SizeScore]:
    people = [sequences(7000 + 10 * run + i, s) for i, s in enumerate(TRAINING_PEOPLE)]
    new = [sequences(8000 + 10 * run + i, s) for i, s in enumerate(NEW_PEOPLE)]
    out = []
    for n in sizes:
        train = people[:n]
        model = clm.train(train, replace(settings, seed=run))
        ffnn = _ffnn(model, train, run)
        out.append(
            SizeScore(
                run,
                n,
                float(np.mean([clm_accuracy(model, *s) for s in new])),
                float(np.mean([ffnn(s) for s in new])),
            )
        )
    return out


def _cell(values: Sequence[float]) -> str:
    return f"{np.mean(values):.3f} ± {np.std(values):.3f}"


def heldout_table(scores: Sequence[StyleScore], command: str) -> str:
    """Per test style: CLM and FFNN mean ± sd, worst run, runs where the CLM is at least as
    good; the last line pools every new sequence."""
    runs = len({s.run for s in scores})
    lines = [
        f"Made by `{command}`: {runs} runs; per object count one training sequence per run, "
        "new sequences of every style on seeds no default was chosen on; accuracy per frame "
        "(CLM after the optimal label permutation, FFNN its own labels).",
        "",
        "| trained on | new sequences | frames | CLM mean ± sd | CLM worst | FFNN mean ± sd "
        "| FFNN worst | runs CLM ≥ FFNN |",
        "|---|---|---|---|---|---|---|---|",
    ]
    styles = list(dict.fromkeys((s.train_style, s.style) for s in scores))
    for train_style, style in [*styles, ("all", "all")]:
        chosen = [
            s
            for s in scores
            if train_style == "all" or (s.train_style, s.style) == (train_style, style)
        ]
        clm_scores = [s.clm for s in chosen]
        ffnn_scores = [s.ffnn for s in chosen]
        frames = [s.frames for s in chosen]
        wins = sum(c >= f for c, f in zip(clm_scores, ffnn_scores, strict=True))
        lines.append(
            f"| {train_style} | {style} | {min(frames)}–{max(frames)} | {_cell(clm_scores)} | "
            f"{min(clm_scores):.3f} | {_cell(ffnn_scores)} | {min(ffnn_scores):.3f} | "
            f"{wins} / {len(chosen)} |"
        )
    names = list(dict.fromkeys(n for s in scores for n in s.ablations))
    if names:
        ablated = [s for s in scores if s.ablations]
        lines += [
            "",
            f"Ablations ({len({s.run for s in ablated})} runs; CLM mean ± sd on the same new "
            "sequences with one layer of ours switched off):",
            "",
            "| new sequences | all on | " + " | ".join(names) + " |",
            "|---|---|" + "---|" * len(names),
        ]
        for _, style in [*styles, ("all", "all")]:
            mine = [s for s in ablated if style == "all" or s.style == style]
            cells = [_cell([s.clm for s in mine])]
            cells += [_cell([s.ablations[n] for s in mine]) for n in names]
            lines.append(f"| {style} | " + " | ".join(cells) + " |")
    train_rows = {(s.run, s.train_style): (s.clm_train, s.ffnn_train) for s in scores}
    lines += ["", "Training sequences (Table I): "]
    for train_style in dict.fromkeys(s.train_style for s in scores):
        pairs = [v for (_, t), v in train_rows.items() if t == train_style]
        lines[-1] += (
            f"{train_style}: CLM {_cell([c for c, _ in pairs])}, "
            f"FFNN {_cell([f for _, f in pairs])}; "
        )
    return "\n".join(lines) + "\n"


def sizes_table(scores: Sequence[SizeScore], command: str) -> str:
    people = ", ".join(TRAINING_PEOPLE)
    lines = [
        f"Made by `{command}`: the CLM trained on the first n of five sequences of different "
        f"people ({people}, other seeds each), scored on new people "
        f"({', '.join(NEW_PEOPLE)}); mean ± sd over {len({s.run for s in scores})} runs.",
        "",
        "| training sequences | CLM on new people | FFNN on new people |",
        "|---|---|---|",
    ]
    for n in sorted({s.n_sequences for s in scores}):
        mine = [s for s in scores if s.n_sequences == n]
        lines.append(f"| {n} | {_cell([s.clm for s in mine])} | {_cell([s.ffnn for s in mine])} |")
    return "\n".join(lines) + "\n"
