"""Scoring detected phases and constraints against labels (Baisero et al., section VI).

Transitions of a pair are the starts and ends of its phases. True and detected phases that
overlap (directly or through a chain of overlaps) form a block; within a block, true starts are
matched one-to-one to detected starts and true ends to detected ends, minimising the total
absolute timing difference (`scipy.optimize.linear_sum_assignment`). Matched transitions are
true positives, unmatched detected ones false positives, unmatched true ones false negatives;
a phase that overlaps nothing contributes its two transitions as FP (detected) or FN (true).
The timing error of a match is detected - true; its standard deviation is reported in ms.

Phase edges that are only the recording's start or end (a part attached until the end of the
demonstration) are not transitions: pass `span` to drop both kinds within `edge_tolerance`.

Constraint error: the translation norm and the rotation angle of T_AB * inverse(T~_AB), the
estimated relative transform composed with the inverse of the true one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import FloatArray, Results, Scene

Interval = tuple[float, float]


@dataclass
class TransitionScore:
    """Transition counts of one pair (or summed over pairs) and the matched timing errors."""

    true_positives: int = 0
    false_positives: int = 0
    false_negatives: int = 0
    timing_errors: list[float] = field(default_factory=list)  # seconds, detected - true

    @property
    def precision(self) -> float:
        """TP / (TP + FP); NaN when nothing was detected (0/0 is not a perfect score)."""
        detected = self.true_positives + self.false_positives
        return self.true_positives / detected if detected else math.nan

    @property
    def recall(self) -> float:
        """TP / (TP + FN); NaN when nothing was there to find."""
        actual = self.true_positives + self.false_negatives
        return self.true_positives / actual if actual else math.nan

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        if math.isnan(p) or math.isnan(r):
            return math.nan
        return 2 * p * r / (p + r) if p + r > 0 else 0.0

    @property
    def timing_std_ms(self) -> float:
        return float(np.std(self.timing_errors) * 1000.0) if self.timing_errors else 0.0

    @property
    def timing_mean_ms(self) -> float:
        return float(np.mean(self.timing_errors) * 1000.0) if self.timing_errors else 0.0

    def __add__(self, other: TransitionScore) -> TransitionScore:
        return TransitionScore(
            self.true_positives + other.true_positives,
            self.false_positives + other.false_positives,
            self.false_negatives + other.false_negatives,
            [*self.timing_errors, *other.timing_errors],
        )


def _blocks(true: Sequence[Interval], detected: Sequence[Interval]) -> list[tuple[list, list]]:
    """Connected components of the overlap graph: (true indices, detected indices) per block."""
    n_true = len(true)
    parent = list(range(n_true + len(detected)))

    def root(node: int) -> int:
        while parent[node] != node:
            parent[node] = parent[parent[node]]
            node = parent[node]
        return node

    for i, (t0, t1) in enumerate(true):
        for j, (d0, d1) in enumerate(detected):
            if t0 <= d1 and d0 <= t1:
                parent[root(i)] = root(n_true + j)
    groups: dict[int, tuple[list, list]] = {}
    for node in range(len(parent)):
        members = groups.setdefault(root(node), ([], []))
        if node < n_true:
            members[0].append(node)
        else:
            members[1].append(node - n_true)
    return list(groups.values())


def _match(
    true_times: list[float], detected_times: list[float], max_offset_s: float | None = None
) -> list[float]:
    """Timing errors of the minimum-cost one-to-one matching of two transition lists; with
    `max_offset_s`, pairs further apart than that are not matches (their cost is raised so
    the assignment prefers the pairs within it, then they are dropped)."""
    if not true_times or not detected_times:
        return []
    cost = np.abs(np.subtract.outer(np.asarray(detected_times), np.asarray(true_times)))
    if max_offset_s is not None:
        cost = np.where(cost > max_offset_s, cost + 1e6, cost)
    rows, cols = linear_sum_assignment(cost)
    errors = [detected_times[r] - true_times[c] for r, c in zip(rows, cols, strict=True)]
    if max_offset_s is not None:
        errors = [e for e in errors if abs(e) <= max_offset_s]
    return errors


def score_transitions(
    true: Sequence[Interval],
    detected: Sequence[Interval],
    span: tuple[float, float] | None = None,
    edge_tolerance: float = 1e-6,
    max_offset_s: float | None = None,
) -> TransitionScore:
    """Paper-style transition score of one pair's detected phases against its true phases;
    `max_offset_s`: a detected transition further than that from its true one is a false
    positive and the true one a false negative (None: the block rule alone)."""

    def keep(time: float) -> bool:
        if span is None:
            return True
        return span[0] + edge_tolerance < time < span[1] - edge_tolerance

    score = TransitionScore()
    for true_ids, detected_ids in _blocks(true, detected):
        true_starts = [true[i][0] for i in true_ids if keep(true[i][0])]
        true_ends = [true[i][1] for i in true_ids if keep(true[i][1])]
        det_starts = [detected[j][0] for j in detected_ids if keep(detected[j][0])]
        det_ends = [detected[j][1] for j in detected_ids if keep(detected[j][1])]
        errors = _match(true_starts, det_starts, max_offset_s) + _match(
            true_ends, det_ends, max_offset_s
        )
        n_true = len(true_starts) + len(true_ends)
        n_detected = len(det_starts) + len(det_ends)
        score.true_positives += len(errors)
        score.false_negatives += n_true - len(errors)
        score.false_positives += n_detected - len(errors)
        score.timing_errors.extend(errors)
    return score


def constraint_error(
    estimated_translation: FloatArray,
    estimated_rotation: FloatArray,
    true_translation: FloatArray,
    true_rotation: FloatArray,
) -> tuple[float, float]:
    """(translation norm in m, rotation angle in rad) of T_est * inverse(T_true)."""
    rot_est = Rotation.from_quat(estimated_rotation)
    rot_true = Rotation.from_quat(true_rotation)
    rot_error = rot_est * rot_true.inv()
    translation_error = np.asarray(estimated_translation) - rot_error.apply(true_translation)
    return float(np.linalg.norm(translation_error)), float(rot_error.magnitude())


def pair_kind(scene: Scene, a: str) -> str:
    """'hand', 'finger' or 'object': what the first body of a pair is."""
    if a in scene.hands:
        return "hand"
    if a in scene.fingers:
        return "finger"
    return "object"


@dataclass
class PairEvaluation:
    a: str
    b: str
    kind: str  # hand | finger | object
    score: TransitionScore


@dataclass
class ConstraintEvaluation:
    parent: str
    child: str
    found: bool
    translation_error: float = float("nan")  # metres
    rotation_error: float = float("nan")  # radians


def evaluate_results(
    results: Results,
    labels: Results,
    scene: Scene,
    span: tuple[float, float] | None = None,
    edge_tolerance: float = 0.05,
    max_offset_s: float | None = None,
) -> tuple[list[PairEvaluation], list[ConstraintEvaluation]]:
    """Score every labelled or detected pair and every labelled constraint (`max_offset_s`:
    see `score_transitions`).

    Pairs are matched regardless of order (labels list object pairs in assembly order); a
    constraint found for (child, parent) is inverted before comparing.
    """
    detected = {frozenset((p.a, p.b)): p for p in results.phases}
    truth = {frozenset((p.a, p.b)): p for p in labels.phases}
    pairs: list[PairEvaluation] = []
    for key in list(truth) + [k for k in detected if k not in truth]:
        reference = truth.get(key) or detected[key]
        true_intervals = truth[key].intervals if key in truth else []
        found = detected[key].intervals if key in detected else []
        if not true_intervals and not found:
            continue
        score = score_transitions(true_intervals, found, span, edge_tolerance, max_offset_s)
        pairs.append(PairEvaluation(reference.a, reference.b, pair_kind(scene, reference.a), score))
    estimates = {frozenset((c.parent, c.child)): c for c in results.constraints}
    constraints: list[ConstraintEvaluation] = []
    for true in labels.constraints:
        estimate = estimates.get(frozenset((true.parent, true.child)))
        if estimate is None:
            constraints.append(ConstraintEvaluation(true.parent, true.child, found=False))
            continue
        translation, rotation = estimate.translation, estimate.rotation
        if estimate.parent != true.parent:  # child in parent's frame = inverse transform
            inverse = Rotation.from_quat(rotation).inv()
            translation, rotation = -inverse.apply(translation), inverse.as_quat()
        t_err, r_err = constraint_error(translation, rotation, true.translation, true.rotation)
        constraints.append(ConstraintEvaluation(true.parent, true.child, True, t_err, r_err))
    return pairs, constraints
