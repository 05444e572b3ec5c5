"""A shipped bag replayed through the live node graph gives what `analyze` gives.

The live side is the real thing: `interaction-segmenter run --bag` starts the interaction
node and a replay in separate processes on a (test-isolated) DDS graph; this process
records what the node publishes. The offline side is `analyze` on the same bag with the
same parameter file, deciding at the same lag (the shipped model's threshold decoder has no
other offline decision; the 'marginal' and 'viterbi' decoders' lag decisions are tested equal
to the tracker's in test_tracker.py). The offline exact decision of `analyze --decoder
paper` is compared with the live one and the difference printed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation
from support.ros_env import isolated_ros_env

from interaction_segmenter.commands.demo import bag_companions, record_live_run
from interaction_segmenter.common import paths
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.live_results import (
    decode_constraint_array,
    decode_phase_arrays,
    decode_transitions,
    live_results,
)
from interaction_segmenter.phases.pipeline import analyze_bag
from interaction_segmenter.phases.scoring import score_transitions
from interaction_segmenter.phases.settings import NODE_NAME, decoder_preset

pytestmark = [pytest.mark.ros, pytest.mark.slow]

EQUALITY_BAG = "assembly_s5_brisk"  # the shortest shipped assembly bag (29 s)


def transitions(states: np.ndarray) -> np.ndarray:
    """Frame positions where a pair's state changes (P, T) -> list per pair."""
    return [np.flatnonzero(np.diff(row.astype(np.int8))) + 1 for row in states]


def test_live_run_equals_offline_analysis(tmp_path: Path) -> None:
    bag = paths.bags_dir() / EQUALITY_BAG
    scene, _labels = bag_companions(bag)
    params = tmp_path / "params.yaml"
    # Reliable input: a replay on one machine loses nothing, so both sides see every sample.
    # A long max_frame_skew: on a loaded machine a sample may arrive late, and a frame
    # completed without it by the 0.1 s default would differ from the offline one.
    settings = {"reliability": "reliable", "max_frame_skew": 1.0}
    params.write_text(yaml.safe_dump({NODE_NAME: {"ros__parameters": settings}}))

    recorder = record_live_run(bag, scene, 1.0, isolated_ros_env(), params, timeout_s=300)
    live = decode_phase_arrays(recorder.phases)
    offline = analyze_bag(scene, bag, params_file=params)

    # The node publishes a frame once it is complete and decided: all but the last
    # max_frame_skew (1 s here) and smoothing lag of frames.
    common, live_at, offline_at = np.intersect1d(
        live.frame_indices, offline.frame_indices, return_indices=True
    )
    rate = offline.scene.rate_hz
    undecided = offline.model.lag_frames(rate) + round(1.0 * rate) + 2
    assert len(common) == len(live.frame_indices)
    assert len(common) >= len(offline.frame_indices) - undecided
    assert live.pairs == offline.trace.pairs
    live_changes = transitions(live.states[:, live_at])
    offline_changes = transitions(offline.trace.states[:, offline_at])
    for pair, got, want in zip(live.pairs, live_changes, offline_changes, strict=True):
        assert len(got) == len(want), pair
        assert np.all(np.abs(got - want) <= 1), pair

    assert recorder.constraints, "the node published no constraints"
    live_constraints, live_order = decode_constraint_array(recorder.constraints[-1])
    stamp = max(c.time_established for c in live_constraints)
    last_live_stamp = _stamp_of(recorder.constraints[-1])
    same_frame = [raw for t, raw in offline.constraint_messages if abs(t - last_live_stamp) < 1e-6]
    assert same_frame, "the node published constraints at a frame analyze did not"
    offline_constraints, offline_order = decode_constraint_array(same_frame[0])
    assert live_order == offline_order
    assert [(c.parent, c.child) for c in live_constraints] == [
        (c.parent, c.child) for c in offline_constraints
    ]
    for got, want in zip(live_constraints, offline_constraints, strict=True):
        assert np.linalg.norm(got.translation - want.translation) <= 1e-4
        angle = (
            Rotation.from_quat(got.rotation) * Rotation.from_quat(want.rotation).inv()
        ).magnitude()
        assert np.degrees(angle) <= 0.01
    assert stamp <= last_live_stamp

    # Object-object phases rebuilt from the messages: the same starts (dated back to the
    # attachment), ends within the attachment patience (a run ends when it breaks).
    hands = decode_phase_arrays(recorder.hand_phases)
    rebuilt = live_results(live, hands, recorder.constraints)
    patience = offline.model.attachment.patience_s + 2 / rate
    live_phases = {(q.a, q.b): q.intervals for q in rebuilt.phases}
    object_pairs = [tuple(offline.trace.pairs[k]) for k in offline.layout.object_pairs]
    for phase in offline.results.phases:
        if (phase.a, phase.b) not in object_pairs:
            continue
        got = live_phases[phase.a, phase.b]
        ended = [iv for iv in phase.intervals if iv[1] < live.times[-1] - patience]
        assert len(got) >= len(ended), (phase.a, phase.b)
        for (got_start, got_end), (start, end) in zip(got, phase.intervals, strict=False):
            assert abs(got_start - start) < 1e-6, (phase.a, phase.b)
            assert got_end == pytest.approx(end, abs=patience) or got_end >= live.times[-1] - 1e-6

    # Two speeds of truth (issue 12): the online hand states of frame k arrive one smoothing
    # lag before the decided ones of frame k, and every confirmed event was provisional first.
    lag_s = offline.model.smoothing_lag_s
    filtered = decode_phase_arrays([raw for _, raw in recorder.filtered_hand_phases])
    filtered_arrival = dict(
        zip(
            filtered.frame_indices.tolist(),
            [t for t, _ in recorder.filtered_hand_phases],
            strict=True,
        )
    )
    leads = [
        arrival - filtered_arrival[k]
        for k, arrival in zip(hands.frame_indices.tolist(), recorder.hand_arrivals, strict=True)
        if k in filtered_arrival
    ]
    assert len(leads) > 100
    assert np.median(leads) == pytest.approx(lag_s, abs=0.15)  # replayed at rate 1
    events = decode_transitions([raw for _, raw in recorder.transitions])
    confirmed = [e for e in events if e.confirmed]
    assert confirmed and any(e.kind == 2 for e in confirmed)  # hand-object events too
    for i, event in enumerate(events):
        if event.confirmed:
            key = (event.a, event.b, event.start)
            assert any(not e.confirmed and (e.a, e.b, e.start) == key for e in events[:i]), key
            if event.kind != 1:  # CRF pairs: detected one lag after the decided frame
                assert event.latency_s == pytest.approx(lag_s, abs=1.5 / rate)

    # How far the offline exact decision (each finger pair's MAP sequence of the whole
    # recording, `analyze --decoder paper`) is from what the node decided: reported, not a
    # target (docs/crf.md, "Decisions").
    exact, _ = analyze_tracks(
        offline.tracks, offline.scene, decoder_preset(offline.model, "paper"), exact=True
    )
    differing, total = hand_transition_differences(rebuilt, exact, offline.scene, live.times)
    print(f"\nexact (paper) vs live: {differing} of {total} hand-object transitions differ")


def hand_transition_differences(live, exact, scene, times) -> tuple[int, int]:
    """Hand-object transitions of `exact` not within 1 s of one of `live` and the other way
    round (false positives + negatives with `live` as the truth), and how many `live` has."""
    span = (float(times[0]), float(times[-1]))
    found = {(p.a, p.b): p.intervals for p in exact.phases}
    differing = total = 0
    for phase in live.phases:
        if phase.a not in scene.hands:
            continue
        score = score_transitions(
            phase.intervals, found.get((phase.a, phase.b), []), span, 0.05, 1.0
        )
        differing += score.false_positives + score.false_negatives
        total += score.true_positives + score.false_negatives
    return differing, total


def _stamp_of(raw: bytes) -> float:
    from interaction_segmenter.io.typestore import project_typestore
    from interaction_segmenter.phases.constraint_messages import CONSTRAINT_ARRAY_TYPE

    header = project_typestore().deserialize_cdr(raw, CONSTRAINT_ARRAY_TYPE).header.stamp
    return header.sec + header.nanosec * 1e-9
