"""Training targets from labels, including hand-level labels with latent finger labels.

Real datasets label hands, not fingers: a hand-object phase says that the hand holds the object,
not which of its fingers touch it. The finger-object CRF is trained on finger labels, so for a
hand-object pair labelled only at the hand level the finger labels are latent variables,
constrained by the hand label through the model's vote rule:

* inside a labelled hand phase the fingers' states must make the vote true (majority: at least
  2 of 3 fingers in a phase);
* outside it every finger of that hand is out of a phase with that object (the hand does not
  hold it; a finger touching alone is not a phase the label could tell us about).

Training is hard EM (`phases.training.train_model`): start with every finger of the hand in a
phase wherever the hand is, fit the CRF, then replace the latent finger labels by the most
probable joint labelling of the hand's fingers under the current CRF that satisfies the
constraint above (`constrained_finger_labels`, an exact Viterbi over the 2^n joint finger
states of the hand: the fingers' chains are independent given the features, and the constraint
couples them frame by frame), refit, and repeat until the labels stop changing.

A hand-object pair counts as finger-labelled when the file lists any finger of that hand with
that object: those finger labels are then used as they are (unlisted fingers: never in a phase).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.intervals import intervals_to_states
from interaction_segmenter.common.types import BoolArray, FloatArray, Results
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.voting import VoteRule, vote

MAX_LATENT_FINGERS = 6  # 2^6 joint states per frame: beyond that the Viterbi gets costly


@dataclass
class LatentHands:
    """Hand-object pairs whose finger labels are latent, all with the same finger count c.

    fingers (G, c): pair indices of the hand's fingers with the object; inside (G, T): the hand
    label (True inside a labelled hand phase).
    """

    fingers: np.ndarray
    inside: BoolArray


@dataclass
class TrainingTargets:
    """Per-frame labels (P, T) of every pair, and the hand-object pairs with latent fingers."""

    states: BoolArray
    latent: list[LatentHands]

    @property
    def latent_pairs(self) -> np.ndarray:
        """Pair indices whose labels are inferred (not given)."""
        if not self.latent:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([group.fingers.ravel() for group in self.latent])


def training_targets(
    layout: PairLayout, labels: Results, times: FloatArray, scene_hands: dict[str, tuple[str, ...]]
) -> TrainingTargets:
    """Labels of every pair of the layout at `times`; hand-only labels become latent groups
    (initialised to 'every finger in a phase wherever the hand is').

    Object pairs are matched regardless of order (labels list them in assembly order); pairs
    the labels do not mention are never in a phase.
    """
    by_pair: dict[frozenset[str], list[tuple[float, float]]] = {}
    for phase in labels.phases:
        by_pair.setdefault(frozenset((phase.a, phase.b)), []).extend(phase.intervals)
    labelled = {frozenset((phase.a, phase.b)) for phase in labels.phases}
    states = np.zeros((len(layout.pair_a), len(times)), dtype=bool)
    for p, (a, b) in enumerate(layout.names):
        intervals = by_pair.get(frozenset((a, b)))
        if intervals:
            states[p] = intervals_to_states(times, intervals)
    groups: dict[int, tuple[list[np.ndarray], list[BoolArray]]] = {}
    for h, (hand, obj) in enumerate(layout.hand_pairs):
        fingers = scene_hands[hand]
        if frozenset((hand, obj)) not in labelled:
            continue
        if any(frozenset((finger, obj)) in labelled for finger in fingers):
            continue  # finger-level labels given: used as they are
        count = int(layout.hand_finger_count[h])
        if count == 0:
            continue
        if count > MAX_LATENT_FINGERS:
            raise ValueError(
                f"hand {hand!r} has {count} fingers: hand-level labels support at most "
                f"{MAX_LATENT_FINGERS} (label its fingers instead)"
            )
        rows = layout.hand_fingers[h, :count]
        inside = intervals_to_states(times, by_pair[frozenset((hand, obj))])
        states[rows] = inside
        fingers_of, inside_of = groups.setdefault(count, ([], []))
        fingers_of.append(rows)
        inside_of.append(inside)
    latent = [
        LatentHands(np.stack(fingers_of), np.stack(inside_of))
        for fingers_of, inside_of in groups.values()
    ]
    return TrainingTargets(states, latent)


def _joint_states(n_fingers: int) -> BoolArray:
    """(2^n, n): bit f of joint state s is finger f's state."""
    codes = np.arange(2**n_fingers)
    return np.asarray((codes[:, None] >> np.arange(n_fingers)) & 1, dtype=bool)


def constrained_finger_labels(
    scores: FloatArray, transition: FloatArray, inside: BoolArray, rule: VoteRule
) -> BoolArray:
    """The most probable finger labels (G, c, T) of G hands under independent finger chains
    (unary scores (G, c, T) = w . phi for state 1, transition log-potentials (2, 2)), subject
    to: vote(fingers) is True where `inside` (G, T), and every finger is 0 elsewhere.

    Exact Viterbi over the 2^c joint states (tested against brute force). Raises ValueError
    if the vote rule cannot be satisfied (only possible for a hand without fingers).
    """
    n_groups, n_fingers, n_frames = scores.shape
    joint = _joint_states(n_fingers)  # (S, c)
    n_joint = joint.shape[0]
    allowed_inside = vote(joint.T, rule, axis=0)  # (S,)
    if not allowed_inside.any():
        raise ValueError(f"no finger labelling satisfies the vote rule {rule!r}")
    allowed_outside = ~joint.any(axis=1)
    # Joint unary (G, T, S) and transition (S, S) [from, to]: sums over the fingers.
    unary = np.einsum("gct,sc->gts", scores, joint.astype(np.float64))
    bits = joint.astype(np.int64)
    pair_transition = transition[bits[:, None, :], bits[None, :, :]].sum(axis=-1)
    allowed = np.where(inside[..., None], allowed_inside, allowed_outside)  # (G, T, S)
    unary = np.where(allowed, unary, -np.inf)
    back = np.zeros((n_groups, n_frames, n_joint), dtype=np.int64)
    best = unary[:, 0]
    for t in range(1, n_frames):
        candidates = best[:, :, None] + pair_transition  # (G, from, to)
        back[:, t] = np.argmax(candidates, axis=1)
        best = np.take_along_axis(candidates, back[:, t][:, None, :], axis=1)[:, 0] + unary[:, t]
    path = np.zeros((n_groups, n_frames), dtype=np.int64)
    path[:, -1] = np.argmax(best, axis=1)
    for t in range(n_frames - 1, 0, -1):
        path[:, t - 1] = np.take_along_axis(back[:, t], path[:, t][:, None], axis=1)[:, 0]
    return np.asarray(np.moveaxis(joint[path], -1, 1))  # (G, T, c) -> (G, c, T)
