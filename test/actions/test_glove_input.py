"""The action node's input gates (issue 25 rows 15-17): bad stamps and changed joint layouts.

Faults are injected into a copy of the shipped glove bag. Live: the bag's messages, in bag
order, go through `GloveInput` as the node feeds them. Offline: `read_recording` and the batch
features, as `segment` computes them. The independent truth is the clean bag: its frames minus
the faulty ones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.glove_features import bag_messages, rewrite_joint_states, rewrite_messages

from interaction_segmenter.actions.features import ActionFeatures, concatenate
from interaction_segmenter.actions.glove_input import GloveInput
from interaction_segmenter.actions.recording import features_of_recording, glove_bodies
from interaction_segmenter.common.layout_gate import LayoutGate
from interaction_segmenter.common.paths import bags_dir
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.scene import load_scene

BAG = bags_dir() / "glove_s2"
SCENE = load_scene(bags_dir() / "glove_s2.scene.yaml")
DAY_S = 86_400


def test_layout_vote_takes_the_majority_of_the_first_second_not_the_first_message() -> None:
    gate: LayoutGate[int] = LayoutGate(vote_s=1.0, confirmation=5)
    accepted, dropped = [], []
    layouts = ["21"] + ["22"] * 40 + ["21"] * 3 + ["22"] * 10 + ["21"] * 6
    for k, layout in enumerate(layouts):
        verdict = gate.offer(k / 30, layout, k)
        accepted += verdict.accepted
        dropped += verdict.dropped
        if k < 30:  # the vote is open for the first second of stamps
            assert not verdict.accepted
    end = gate.flush()
    accepted += end.accepted
    dropped += end.dropped
    # Truth by hand: the first message and the short run of three are outvoted or too short;
    # the run of six confirms a change (confirmation 5) and is accepted as a new layout.
    assert gate.layout == "21"
    assert dropped == [0, 41, 42, 43]
    assert accepted == [k for k in range(len(layouts)) if k not in (0, 41, 42, 43)]


def test_layout_vote_tie_takes_the_earliest_layout() -> None:
    gate: LayoutGate[int] = LayoutGate(vote_s=10.0, max_votes=4)
    verdicts = [gate.offer(float(k), layout, k) for k, layout in enumerate("abba")]
    assert gate.layout == "a" and verdicts[-1].accepted == [0, 3]


def _live(bag: Path) -> tuple[ActionFeatures, GloveInput]:
    bodies = glove_bodies(SCENE)
    index = {SCENE.topic_of(b): i for i, b in enumerate([bodies.hand, *bodies.objects])}
    inputs = GloveInput(bodies.objects)
    blocks = []
    offered = 0
    for topic, _, message in bag_messages(bag):
        offered += topic == bodies.joint_state_topic or topic in index
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        if topic == bodies.joint_state_topic:
            tail = inputs.push_glove(stamp, list(message.name), np.asarray(message.position))
            if tail is not None:
                blocks.append(tail)
            blocks.append(inputs.pop_ready())
        elif topic in index:
            p = message.pose.position
            inputs.push_pose(index[topic], stamp, np.array([p.x, p.y, p.z]))
    blocks.append(inputs.flush())
    # Every sample offered was given to the features, dropped by cause, or is still held.
    counts = inputs.counts()
    handed = counts["handed_glove"] + counts["handed_poses"]
    gate_drops = sum(v for k, v in counts.items() if k.startswith("dropped_"))
    gate_drops -= counts["dropped_out_of_order_or_invalid"]  # those were handed first
    assert offered == handed + gate_drops + inputs.held
    return concatenate(blocks), inputs


def _offline(bag: Path) -> ActionFeatures:
    recording, _ = read_recording(bag, SCENE, warn=False)
    return features_of_recording(recording, SCENE)


def _drop_last_joint(message: Any) -> Any:
    message.name = message.name[:-1]
    message.position = message.position[:-1]
    return message


def _shift(message: Any, seconds: int) -> Any:
    message.header.stamp.sec += seconds
    return message


def _rename(message: Any) -> Any:
    message.name = ["renamed", *message.name[1:]]
    return message


FAULTS = {
    # row 17: the first JointState has 21 joints, the rest 22
    "first_message_21_joints": (lambda k, m: _drop_last_joint(m) if k == 0 else m, {0}),
    # row 16: the joint count changes for good mid-stream (and a short blip before)
    "joint_count_changes": (
        lambda k, m: _drop_last_joint(m) if k >= 200 or 100 <= k < 103 else m,
        {100, 101, 102},
    ),
    # row 16: names change for a few messages (same width): both sides drop those frames
    "joint_names_change": (lambda k, m: _rename(m) if 150 <= k < 155 else m, set(range(150, 155))),
    # row 15: one glove stamp a day ahead
    "glove_stamp_a_day_ahead": (lambda k, m: _shift(m, DAY_S) if k == 120 else m, {120}),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_live_and_offline_accept_the_same_glove_frames(tmp_path: Path, fault: str) -> None:
    edit, lost = FAULTS[fault]
    bag = rewrite_joint_states(BAG, tmp_path / "faulty", edit)
    clean = _offline(BAG)
    expected = np.delete(clean.times, sorted(lost))
    offline = _offline(bag)
    live, inputs = _live(bag)
    np.testing.assert_array_equal(offline.times, expected)
    np.testing.assert_array_equal(live.times, expected)
    # The same rows, not only the same stamps (frame index aside: it counts from the first).
    np.testing.assert_array_equal(live.evidence, offline.evidence)
    np.testing.assert_allclose(live.values[:, :-1], offline.values[:, :-1], atol=1e-9)
    assert inputs.total_dropped == len(lost)


def test_one_hand_pose_a_day_ahead_changes_nothing_but_that_sample(tmp_path: Path) -> None:
    hand_topic = SCENE.topic_of("hand")

    def a_day_ahead(k: int, message: Any) -> Any:
        if k == 89:  # the 90th hand pose
            message.header.stamp.sec += DAY_S
        return message

    faulty = rewrite_messages(
        BAG, tmp_path / "faulty", lambda c: c.topic == hand_topic, a_day_ahead
    )
    clean = _offline(BAG)
    live, inputs = _live(faulty)
    offline = _offline(faulty)
    np.testing.assert_array_equal(live.times, clean.times)  # the output never stopped
    np.testing.assert_array_equal(live.evidence, offline.evidence)
    np.testing.assert_allclose(live.values[:, :-1], offline.values[:, :-1], atol=1e-9)
    assert inputs.dropped["stamp_outlier"] == 1
    # Only the frames the lost sample touched may differ from the clean bag: those stamped
    # between its neighbours (interpolated across the gap) and the frame after each (backward
    # velocity differences).
    recording, _ = read_recording(BAG, SCENE, warn=False)
    hand = recording.bodies["hand"].stamps
    lost = int(
        np.flatnonzero(
            ~np.isin(hand, read_recording(faulty, SCENE, warn=False)[0].bodies["hand"].stamps)
        )[0]
    )
    touched = np.flatnonzero((clean.times > hand[lost - 1]) & (clean.times < hand[lost + 1]))
    allowed = set(touched) | set(touched + 1)
    differs = np.flatnonzero(np.any(np.abs(live.values - clean.values) > 1e-9, axis=1))
    assert len(differs) > 0 and set(differs) <= allowed


def test_glove_stamps_stepping_back_10_s_restart_the_features_and_keep_the_output(
    tmp_path: Path,
) -> None:
    bag = rewrite_joint_states(
        BAG, tmp_path / "faulty", lambda k, m: _shift(m, -10) if k >= 200 else m
    )
    live, inputs = _live(bag)
    clean = _offline(BAG)
    assert inputs.glove_jumps == 1 and inputs.total_dropped == 0
    # Every glove frame came out: the 200 before the jump and the rest on the new clock.
    assert live.n_frames == clean.n_frames
    np.testing.assert_allclose(live.times[:200], clean.times[:200])
    np.testing.assert_allclose(live.times[200:], clean.times[200:] - 10, atol=1e-6)
    # The joint sum is the glove's own: unchanged by the jump.
    np.testing.assert_allclose(live.values[:, 0], clean.values[:, 0], atol=1e-9)
