"""Accuracy on simulator data: the shipped default model, trained by `interaction-segmenter
train` on simulator seeds 11-16 of the default style (docs/models.md), is tested on other seeds
with a different demonstrator style (hesitant: slower, noisier tracker, more occlusions).

Targets of issue 4: transition precision >= 0.95, recall >= 0.90, timing-error std <= 150 ms;
constraint error <= 3 mm and <= 1 deg, asserted for hand-object transitions (finger vote of the
CRF decisions with hysteresis, thresholds chosen on the training seeds by
tools/select_decision.py), object-object transitions (rigid attachment tracker) and the
constraints. Transitions match when at most 1 s apart (issue 11). Issue 11's realism cases
(style 'realistic': magnetic-tracker delivery, drift and a re-initialisation jump, a partner's
hand, hands resting still beside released parts, re-grasps) are held out as seeds 71-72 with the
same precision / recall targets, and no phase may be held through a rest. Figures are printed
(pytest -s).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from interaction_segmenter.common.frames import FrameClock, tracks_from_samples
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.model_file import default_model_path, load_model
from interaction_segmenter.phases.scoring import TransitionScore, evaluate_results
from interaction_segmenter.phases.training import TrainingRecording
from interaction_segmenter.sim.assembly import STYLES, simulate_assembly

TEST_SEEDS = (31, 32)
REALISTIC_SEEDS = (71, 72)
MAX_OFFSET_S = 1.0  # a transition matches a true one at most 1 s away (issue 11)


def recording(seed: int, style: str) -> TrainingRecording:
    sim = simulate_assembly(seed, STYLES[style])
    tracks = tracks_from_samples(sim.scene.bodies, sim.samples, FrameClock(sim.scene.rate_hz))
    return TrainingRecording(tracks, sim.scene, sim.labels)


@pytest.fixture(scope="module")
def evaluation():
    model = load_model(default_model_path())
    trained_on = {int(seed) for seed in re.findall(r"assembly_s(\d+)", model.metadata["command"])}
    assert trained_on and not trained_on & set(TEST_SEEDS)  # tested on unseen seeds
    totals: dict[str, TransitionScore] = {}
    translation, rotation, missing = [], [], 0
    for seed in TEST_SEEDS:
        test = recording(seed, "hesitant")
        results, _ = analyze_tracks(test.tracks, test.scene, model)
        times = test.tracks.times
        span = (float(times[0]), float(times[-1]) - model.smoothing_lag_s)
        pairs, constraints = evaluate_results(
            results, test.labels, test.scene, span, max_offset_s=MAX_OFFSET_S
        )
        for pair in pairs:
            totals[pair.kind] = totals.get(pair.kind, TransitionScore()) + pair.score
        for c in constraints:
            if c.found:
                translation.append(c.translation_error)
                rotation.append(c.rotation_error)
            else:
                missing += 1
    for kind, s in totals.items():
        print(
            f"\n{kind}-object transitions: TP {s.true_positives} FP {s.false_positives} "
            f"FN {s.false_negatives} precision {s.precision:.3f} recall {s.recall:.3f} "
            f"timing std {s.timing_std_ms:.1f} ms"
        )
    worst_t = 1e3 * max(translation) if translation else float("nan")
    worst_r = float(np.degrees(max(rotation))) if rotation else float("nan")
    print(f"constraints: {missing} missing, worst {worst_t:.2f} mm, {worst_r:.2f} deg")
    return totals, translation, rotation, missing


def test_hand_object_transitions_meet_the_targets(evaluation) -> None:
    totals, *_ = evaluation
    hand = totals["hand"]
    assert hand.true_positives >= 10  # enough transitions to mean something
    assert hand.precision >= 0.95
    assert hand.recall >= 0.90
    assert hand.timing_std_ms <= 150.0


def test_object_object_transitions_meet_the_targets(evaluation) -> None:
    totals, *_ = evaluation
    objects = totals["object"]
    assert objects.true_positives >= 10
    assert objects.precision >= 0.95 and objects.recall >= 0.90
    assert objects.timing_std_ms <= 150.0


def test_constraint_errors_meet_the_targets(evaluation) -> None:
    _, translation, rotation, missing = evaluation
    assert missing == 0
    assert max(translation) <= 0.003
    assert np.degrees(max(rotation)) <= 1.0


@pytest.fixture(scope="module")
def realistic():
    model = load_model(default_model_path())
    trained_on = {int(seed) for seed in re.findall(r"assembly_s(\d+)", model.metadata["command"])}
    assert not trained_on & set(REALISTIC_SEEDS)
    totals: dict[str, TransitionScore] = {}
    held_through_rest = []
    n_rests = 0
    for seed in REALISTIC_SEEDS:
        sim = simulate_assembly(seed, STYLES["realistic"])
        tracks = tracks_from_samples(sim.scene.bodies, sim.samples, FrameClock(sim.scene.rate_hz))
        results, _ = analyze_tracks(tracks, sim.scene, model)
        span = (float(tracks.times[0]), float(tracks.times[-1]) - model.smoothing_lag_s)
        pairs, _ = evaluate_results(results, sim.labels, sim.scene, span, max_offset_s=MAX_OFFSET_S)
        for pair in pairs:
            totals[pair.kind] = totals.get(pair.kind, TransitionScore()) + pair.score
        detected = {(p.a, p.b): p.intervals for p in results.phases}
        for rest in (a for a in sim.actions if a.kind == "rest"):
            n_rests += 1
            for t0, t1 in detected[(rest.hand, rest.part)]:
                # a phase held (or started) during the still stretch, beyond the 1 s tolerance
                if min(t1, rest.end) - max(t0, rest.start) > MAX_OFFSET_S:
                    held_through_rest.append((seed, rest, (t0, t1)))
    for kind, s in totals.items():
        print(
            f"\nrealistic seeds {REALISTIC_SEEDS}, {kind}-object: TP {s.true_positives} "
            f"FP {s.false_positives} FN {s.false_negatives} precision {s.precision:.3f} "
            f"recall {s.recall:.3f} timing std {s.timing_std_ms:.1f} ms"
        )
    print(f"rests: {n_rests}, phases held through one: {len(held_through_rest)}")
    return totals, n_rests, held_through_rest


def test_realism_cases_meet_the_targets(realistic) -> None:
    totals, *_ = realistic
    for kind in ("hand", "object"):
        score = totals[kind]
        assert score.true_positives >= 10
        assert score.precision >= 0.95, kind
        assert score.recall >= 0.90, kind


def test_no_phase_is_held_through_a_still_hand(realistic) -> None:
    _, n_rests, held = realistic
    assert n_rests >= 3
    assert held == []
