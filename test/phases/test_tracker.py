"""The live tracker and the offline batch analysis give the same phases and constraints."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import PairPhases, PoseTracks, Results, Scene
from interaction_segmenter.phases.analysis import analyze_tracks, model_scores
from interaction_segmenter.phases.constraint_timeline import PublicationSchedule
from interaction_segmenter.phases.crf import CrfParameters, forward_backward, viterbi
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.model import PAIR_KINDS, InteractionModel
from interaction_segmenter.phases.settings import decoder_preset
from interaction_segmenter.phases.stillness import StillnessSettings
from interaction_segmenter.phases.tracker import InteractionTracker, results_of_tracker
from interaction_segmenter.phases.training import label_states

SCENE = Scene(
    rate_hz=60.0,
    pose_topic="/mocap/{body}/pose",
    hands={"right_hand": ("r_thumb", "r_index", "r_middle")},
    objects=("plate", "peg", "cap"),
)


def synthetic_tracks(n_frames: int = 420, seed: int = 0) -> PoseTracks:
    """Fingers follow a wandering hand; the peg rides with the hand in [120, 300), then stays
    on the plate, and both are lifted together from frame 340; random occlusions and random
    quaternion signs."""
    rng = np.random.default_rng(seed)
    bodies = SCENE.bodies
    times = np.arange(n_frames) / SCENE.rate_hz
    hand = np.cumsum(rng.normal(0, 0.004, (n_frames, 3)), axis=0) + np.array([0.3, 0.0, 0.2])
    hand_rot = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.01, (n_frames, 3)), axis=0))
    positions = np.zeros((len(bodies), n_frames, 3))
    quats = np.zeros((len(bodies), n_frames, 4))
    for f in range(3):
        positions[f] = hand + hand_rot.apply([0.02 * f, 0.01, 0.0])
        quats[f] = hand_rot.as_quat()
    plate, peg, cap = 3, 4, 5
    positions[plate] = [0.0, 0.0, 0.0]
    quats[plate] = [0, 0, 0, 1]
    positions[cap] = [0.2, 0.2, 0.0]
    quats[cap] = Rotation.from_euler("z", 0.3).as_quat()
    carried = slice(120, 300)
    positions[peg, :120] = [0.1, -0.1, 0.0]
    quats[peg, :120] = [0, 0, 0, 1]
    positions[peg, carried] = hand[carried] + hand_rot[carried].apply([0.0, 0.0, -0.03])
    quats[peg, carried] = hand_rot[carried].as_quat()
    positions[peg, 300:] = positions[peg, 299]
    quats[peg, 300:] = quats[peg, 299]
    # The plate and the peg on it are lifted together at the end (they move as one).
    lift = np.clip((np.arange(n_frames) - 340) / 60.0, 0.0, 1.0)[:, None] * [0.0, 0.0, 0.06]
    positions[plate] += lift
    positions[peg, 300:] += lift[300:]
    positions += rng.normal(0, 2e-4, positions.shape)
    quats *= np.where(rng.random((len(bodies), n_frames, 1)) < 0.3, -1.0, 1.0)
    valid = rng.random((len(bodies), n_frames)) > 0.05
    positions[~valid] = 0.0
    quats[~valid] = 0.0
    return PoseTracks(bodies, times, positions, quats, valid)


def random_model(
    lag_s: float = 0.0,
    decimation: int = 1,
    seed: int = 1,
    object_phases: str = "crf",
    release_threshold: float | None = None,
    decoder: str = "threshold",
) -> InteractionModel:
    rng = np.random.default_rng(seed)
    crfs = {
        kind: CrfParameters(rng.normal(0, 1.0, 18), np.array([[3.0, -2.0], [-2.5, 3.0]]))
        for kind in ("finger_object", "object_object")
    }
    return InteractionModel(
        windows_s=(0.2,),
        feature_scale=np.full(18, 0.01),
        crfs=crfs,
        feature_transform="sqrt",
        decimation=decimation,
        smoothing_lag_s=lag_s,
        object_phases=object_phases,
        release_threshold=release_threshold,
        decoder=decoder,
    )


def run_tracker(tracks: PoseTracks, model: InteractionModel, constraint_period_s: float = 1.0):
    """Feed the frames one by one, as the live node does (its constraint schedule too)."""
    tracker = InteractionTracker(SCENE, model)
    schedule = PublicationSchedule(constraint_period_s)
    decided_times, states, hand_states, probabilities = [], [], [], []
    published = []
    for t in range(tracks.n_frames):
        result = tracker.update(
            tracks.positions[:, t], tracks.quaternions[:, t], tracks.valid[:, t], tracks.times[t]
        )
        established, updated = (
            bool(result.constraints_established),
            bool(result.constraints_updated),
        )
        if schedule.due(result.stamp, established, updated):
            published.append(
                (result.stamp, tracker.current_constraints(), tracker.assembly_order())
            )
        probabilities.append(result.probabilities)
        if result.decided_stamp is not None:
            decided_times.append(result.decided_stamp)
            states.append(result.states)
            hand_states.append(result.hand_states)
    n_decided = len(decided_times)
    results = results_of_tracker(
        tracker,
        np.asarray(decided_times),
        np.asarray(states).T.reshape(-1, n_decided),
        np.asarray(hand_states).T.reshape(-1, n_decided),
    )
    per_frame = np.asarray(states).T.reshape(-1, n_decided)
    return tracker, results, np.asarray(probabilities).T, per_frame, published


@pytest.mark.parametrize(
    ("lag_s", "decimation", "object_phases", "release", "decoder"),
    [
        (0.0, 1, "crf", None, "threshold"),
        (0.25, 1, "crf", None, "threshold"),
        (0.0, 3, "crf", 0.2, "threshold"),
        (0.25, 1, "rigid", None, "threshold"),
        (0.25, 1, "crf", 0.2, "threshold"),
        (0.25, 1, "crf", None, "viterbi"),
        (0.0, 3, "crf", None, "viterbi"),
        (0.25, 1, "rigid", None, "viterbi"),
        (0.25, 1, "crf", None, "marginal"),
        (0.0, 1, "crf", None, "marginal"),
    ],
)
def test_tracker_equals_batch_analysis(
    lag_s: float, decimation: int, object_phases: str, release: float | None, decoder: str
) -> None:
    tracks = synthetic_tracks()
    model = random_model(
        lag_s, decimation, object_phases=object_phases, release_threshold=release, decoder=decoder
    )
    # The offline decision the tracker makes: with the model's lag (for 'viterbi').
    batch, trace = analyze_tracks(tracks, SCENE, model, constraint_period_s=0.3, exact=False)
    _, live, live_probabilities, live_states, published = run_tracker(tracks, model, 0.3)

    # The same compiled filter step from the same scores: the same bits.
    np.testing.assert_array_equal(live_probabilities, trace.probabilities)
    assert trace.states.any() and not trace.states.all()  # a non-trivial case
    # Every decided frame's states (object pairs too) describe the same frame as offline.
    np.testing.assert_array_equal(live_states, trace.states[:, : live_states.shape[1]])
    live_phases = {(p.a, p.b): p.intervals for p in live.phases}
    for phase in batch.phases:
        assert live_phases[phase.a, phase.b] == phase.intervals, (phase.a, phase.b)
    assert len(batch.constraints) == len(live.constraints) > 0
    for ours, theirs in zip(batch.constraints, live.constraints, strict=True):
        assert (ours.parent, ours.child) == (theirs.parent, theirs.child)
        assert ours.sample_count == theirs.sample_count
        assert ours.time_established == theirs.time_established
        np.testing.assert_allclose(ours.translation, theirs.translation, atol=1e-9)
        angle = Rotation.from_quat(ours.rotation).inv() * Rotation.from_quat(theirs.rotation)
        assert angle.magnitude() < 1e-7
    assert batch.assembly_order == live.assembly_order
    # The constraint publications: same frames, same estimates, same order.
    assert len(trace.constraint_updates) == len(published) > 1
    for update, (stamp, estimates, order) in zip(trace.constraint_updates, published, strict=True):
        assert update.stamp == stamp
        assert update.assembly_order == order
        assert [(c.parent, c.child, c.sample_count) for c in update.estimates] == [
            (c.parent, c.child, c.sample_count) for c in estimates
        ]
        for ours, theirs in zip(update.estimates, estimates, strict=True):
            np.testing.assert_allclose(ours.translation, theirs.translation, atol=1e-9)


def test_lag_delays_decisions_by_the_lag() -> None:
    tracks = synthetic_tracks()
    model = random_model(lag_s=0.25)
    tracker = InteractionTracker(SCENE, model)
    lag = round(0.25 * SCENE.rate_hz)
    for t in range(tracks.n_frames):
        result = tracker.update(
            tracks.positions[:, t], tracks.quaternions[:, t], tracks.valid[:, t], tracks.times[t]
        )
        if t < lag:
            assert result.decided_stamp is None
        else:
            assert result.decided_stamp == tracks.times[t - lag]


def test_pair_layout_and_label_states() -> None:
    layout = PairLayout.for_scene(SCENE)
    assert len(layout.pair_a) == 3 * 3 + 3  # finger-object + object-object
    assert layout.hand_pairs == (
        ("right_hand", "plate"),
        ("right_hand", "peg"),
        ("right_hand", "cap"),
    )
    times = np.arange(10) / 10.0
    labels = Results(phases=[PairPhases("peg", "plate", [(0.2, 0.45)])])  # reversed order
    truth = label_states(layout, labels, times)
    row = layout.names.index(("plate", "peg"))
    np.testing.assert_array_equal(np.flatnonzero(truth[row]), [2, 3, 4])
    assert truth.sum() == 3


def test_hand_state_is_the_majority_of_its_fingers() -> None:
    tracks = synthetic_tracks()
    _, trace = analyze_tracks(tracks, SCENE, random_model())
    for h, (hand, obj) in enumerate(trace.hand_pairs):
        rows = [trace.pairs.index((f, obj)) for f in SCENE.hands[hand]]
        expected = trace.states[rows].sum(axis=0) >= 2
        np.testing.assert_array_equal(trace.hand_states[h], expected)


def test_a_scene_without_objects_gives_no_phases_live_and_offline() -> None:
    """A scene with tracked bodies but no pair (a kinesthetic set-up: only an end effector)
    is analysed to empty results instead of failing on the objects' (empty) index arrays;
    with the stillness gate on, which indexes them."""
    from interaction_segmenter.phases.stillness import StillnessSettings

    scene = Scene(
        rate_hz=60.0, pose_topic="/mocap/{body}/pose", hands={"hand": ("f1",)}, objects=()
    )
    model = dataclasses.replace(random_model(lag_s=0.1), stillness=StillnessSettings())
    n_frames = 30
    tracks = PoseTracks(
        scene.bodies,
        np.arange(n_frames) / 60.0,
        np.zeros((1, n_frames, 3)),
        np.tile([0.0, 0.0, 0.0, 1.0], (1, n_frames, 1)),
        np.ones((1, n_frames), dtype=bool),
    )
    results, trace = analyze_tracks(tracks, scene, model)
    assert results.phases == [] and results.constraints == [] and trace.states.shape == (0, 30)
    tracker = InteractionTracker(scene, model)
    for t in range(n_frames):
        frame = tracker.update(
            tracks.positions[:, t], tracks.quaternions[:, t], tracks.valid[:, t], t / 60.0
        )
        assert frame.states.size == 0


@pytest.mark.parametrize(
    ("object_phases", "lag_s", "decimation", "stillness"),
    [("rigid", 0.25, 1, True), ("crf", 0.0, 3, False), ("crf", 0.25, 1, True)],
)
def test_two_processes_give_exactly_the_results_of_one(
    object_phases: str, lag_s: float, decimation: int, stillness: bool
) -> None:
    """The finger pairs in a forked child (`processes=2`) change who computes, not what."""
    from interaction_segmenter.phases.stillness import StillnessSettings

    tracks = synthetic_tracks()
    model = random_model(lag_s, decimation, object_phases=object_phases)
    if stillness:
        model = dataclasses.replace(model, stillness=StillnessSettings())
    one, one_trace = analyze_tracks(tracks, SCENE, model, constraint_period_s=0.3)
    stages: list[str] = []
    two, two_trace = analyze_tracks(
        tracks, SCENE, model, constraint_period_s=0.3, progress=stages.append, processes=2
    )
    assert "waiting for the finger pairs' process" in stages  # the work was split
    assert one_trace.states.any() and one.constraints
    # Bit for bit (pickles hold the arrays' bytes): phases, constraints, order, publications.
    assert pickle.dumps(two) == pickle.dumps(one)
    assert pickle.dumps(two_trace.constraint_updates) == pickle.dumps(one_trace.constraint_updates)
    for name in ("probabilities", "decided_probabilities", "states", "hand_states"):
        np.testing.assert_array_equal(getattr(two_trace, name), getattr(one_trace, name))


def test_a_pairs_scores_do_not_depend_on_the_pairs_scored_with_it() -> None:
    """The feature and score loops work pair by pair: scoring the finger pairs alone, or in
    reverse after the object pairs (other feature blocks, other passes), gives the same bits."""
    from interaction_segmenter.phases.analysis import model_scores

    tracks = synthetic_tracks()
    model = random_model(0.25, 1, object_phases="rigid")
    layout = PairLayout.for_scene(SCENE)
    fingers, objects = np.flatnonzero(layout.kind == 0), layout.object_pairs
    _, alone = model_scores(tracks, SCENE, model, pairs=fingers)
    _, mixed = model_scores(tracks, SCENE, model, pairs=np.concatenate([objects, fingers[::-1]]))
    assert alone.shape[0] == fingers.size > 4  # more than one feature block
    np.testing.assert_array_equal(mixed[objects.size :][::-1], alone)


@pytest.mark.parametrize("decoder", ["viterbi", "marginal"])
def test_exact_decoders_decide_each_pair_with_its_whole_recording(decoder: str) -> None:
    """Offline, 'viterbi' gives each pair's MAP sequence and 'marginal' its more probable
    state under the posterior of the whole recording: checked against the log-space numpy
    recursions (themselves checked against enumeration in test_crf.py); hands by the vote."""
    tracks = synthetic_tracks()
    model = random_model(0.25, decoder=decoder)
    _, trace = analyze_tracks(tracks, SCENE, model)
    layout, scores = model_scores(tracks, SCENE, model)
    for k, kind in enumerate(PAIR_KINDS):
        rows = layout.kind == k
        unary = np.stack([np.zeros_like(scores[rows]), scores[rows]], axis=-1)
        transition = model.crfs[kind].transition
        if decoder == "viterbi":
            want = viterbi(unary, transition).astype(bool)
        else:
            want = forward_backward(unary, transition).marginals[..., 1] > 0.5
        assert want.any() and not want.all()
        np.testing.assert_array_equal(trace.states[rows], want)
    np.testing.assert_array_equal(trace.hand_states, layout.hand_states(trace.states, "majority"))


def test_the_paper_preset_decides_by_viterbi_without_the_project_s_layers() -> None:
    model = dataclasses.replace(
        random_model(0.25, object_phases="rigid", release_threshold=0.2),
        stillness=StillnessSettings(),
        vote_rule="any",
    )
    paper = decoder_preset(model, "paper")
    assert (paper.decoder, paper.object_phases, paper.stillness, paper.vote_rule) == (
        "viterbi",
        "crf",
        None,
        "majority",
    )
    assert paper.crfs is model.crfs and paper.smoothing_lag_s == model.smoothing_lag_s
    assert decoder_preset(model, "model") is model
    with pytest.raises(ValueError, match="unknown decoder preset"):
        decoder_preset(model, "fast")
