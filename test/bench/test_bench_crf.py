"""CRF benchmarks (make bench; not in the default run). Figures are printed with ratios
against a baseline measured in the same run.

(a) Training on 10 minutes of 120 Hz data for all 66 pairs of a 12-body scene (4.75 M frames,
    18 features) against python-crfsuite (installed for the benchmark only) on the same
    features and frames: time ratio ours / crfsuite <= 1.0, and transition F1 on held-out
    sequences (Viterbi decoding for both) within 0.02 of crfsuite's.
(b) Streaming update of all 496 pairs of a 32-body scene: ms per frame (<= 2 ms), with the
    batch analysis of the same frames per frame as the in-run baseline; default configuration
    (rigid object phases, lag 1.0 s), plain CRF filtering, and CRF with a 0.5 s lag; the
    'viterbi' decoder (fixed-lag MAP decisions) reported beside them.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.ndimage import uniform_filter1d
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.intervals import states_to_intervals
from interaction_segmenter.common.types import PoseTracks, Scene
from interaction_segmenter.phases.analysis import analyze_tracks
from interaction_segmenter.phases.crf import CrfParameters, viterbi
from interaction_segmenter.phases.crf_training import TrainingSet, train
from interaction_segmenter.phases.model import InteractionModel
from interaction_segmenter.phases.scoring import TransitionScore, score_transitions
from interaction_segmenter.phases.tracker import InteractionTracker

RATE = 120.0
L2 = 1e-4


def synthetic_pairs(n_pairs: int, n_frames: int, seed: int):
    """Phase labels from a two-state chain (mean phase / gap ~3 s) and 18 smoothed features
    whose relative-motion half drops and whose summed-motion half rises inside phases."""
    rng = np.random.default_rng(seed)
    switch = 1.0 / (3.0 * RATE)
    labels = np.zeros((n_pairs, n_frames), dtype=np.int64)
    state = rng.integers(0, 2, n_pairs)
    flips = rng.random((n_pairs, n_frames)) < switch
    for t in range(n_frames):
        state = np.where(flips[:, t], 1 - state, state)
        labels[:, t] = state
    noise = rng.gamma(1.0, 1.0, (n_pairs, n_frames, 18))
    gain = np.where(labels[..., None] == 1, 0.5, 1.0) * np.ones(18)
    gain[..., 9:] = np.where(labels[..., None] == 1, 0.35, 1.0)
    features = uniform_filter1d(noise * gain, size=12, axis=1)
    return features, labels


def transition_f1(predicted: np.ndarray, truth: np.ndarray) -> float:
    times = np.arange(truth.shape[1]) / RATE
    total = TransitionScore()
    for p in range(truth.shape[0]):
        total = total + score_transitions(
            states_to_intervals(times, truth[p] == 1),
            states_to_intervals(times, predicted[p] == 1),
            span=(times[0], times[-1]),
        )
    return total.f1


def crfsuite_items(features: np.ndarray):
    import pycrfsuite

    names = [f"f{k}" for k in range(features.shape[-1])]
    return pycrfsuite.ItemSequence(
        [dict(zip(names, row.tolist(), strict=True)) for row in features]
    )


def test_training_time_and_f1_against_crfsuite(tmp_path) -> None:
    pycrfsuite = pytest.importorskip("pycrfsuite")
    n_pairs, n_frames = 66, int(10 * 60 * RATE)
    features, labels = synthetic_pairs(n_pairs, n_frames, seed=0)
    test_features, test_labels = synthetic_pairs(12, int(60 * RATE), seed=1)

    start = time.perf_counter()
    data = TrainingSet.from_sequences([(features, labels)])
    params, report = train(data, l2=L2)
    ours_s = time.perf_counter() - start

    trainer = pycrfsuite.Trainer(verbose=False)
    for p in range(n_pairs):
        trainer.append(crfsuite_items(features[p]), [str(v) for v in labels[p]])
    # crfsuite minimises total NLL + c2 |w|^2; ours mean NLL + l2 / 2 |w|^2.
    trainer.set_params({"c1": 0.0, "c2": L2 * n_pairs * n_frames / 2.0})
    model_path = str(tmp_path / "crfsuite.model")
    start = time.perf_counter()
    trainer.train(model_path)
    crfsuite_s = time.perf_counter() - start
    crfsuite_iterations = trainer.logparser.last_iteration["num"]

    ours_pred = viterbi(params.unary(test_features), params.transition)
    tagger = pycrfsuite.Tagger()
    tagger.open(model_path)
    theirs_pred = np.array(
        [[int(v) for v in tagger.tag(crfsuite_items(test_features[p]))] for p in range(12)]
    )
    ours_f1 = transition_f1(ours_pred, test_labels)
    theirs_f1 = transition_f1(theirs_pred, test_labels)
    ratio = ours_s / crfsuite_s
    print(
        f"\ntraining, {n_pairs} pairs x {n_frames} frames x 18 features "
        f"({n_pairs * n_frames / 1e6:.2f} M frames):"
        f"\n  ours      {ours_s:7.1f} s  ({report.iterations} L-BFGS iterations, "
        f"{report.evaluations} evaluations)  transition F1 {ours_f1:.4f}"
        f"\n  crfsuite  {crfsuite_s:7.1f} s  ({crfsuite_iterations} iterations)  "
        f"transition F1 {theirs_f1:.4f}"
        f"\n  time ratio ours / crfsuite = {ratio:.3f}   F1 difference = {ours_f1 - theirs_f1:+.4f}"
    )
    assert ratio <= 1.0
    assert abs(ours_f1 - theirs_f1) <= 0.02


@pytest.mark.parametrize(
    ("object_phases", "lag_s", "decoder"),
    [
        ("rigid", 1.0, "threshold"),
        ("crf", 0.0, "threshold"),
        ("crf", 0.5, "threshold"),
        ("rigid", 1.0, "viterbi"),
        ("crf", 0.5, "viterbi"),
    ],
)
def test_streaming_update_of_496_pairs(object_phases: str, lag_s: float, decoder: str) -> None:
    n_bodies, n_frames = 32, 1200
    scene = Scene(
        rate_hz=RATE,
        pose_topic="/mocap/{body}/pose",
        hands={},
        objects=tuple(f"part_{i}" for i in range(n_bodies)),
    )
    rng = np.random.default_rng(2)
    model = InteractionModel(
        windows_s=(0.1,),
        feature_scale=np.full(18, 0.01),
        crfs={
            k: CrfParameters(rng.normal(0, 1, 18), np.array([[3.0, -3.0], [-3.0, 3.0]]))
            for k in ("finger_object", "object_object")
        },
        feature_transform="sqrt",
        smoothing_lag_s=lag_s,
        object_phases=object_phases,
        decoder=decoder,
    )
    positions = np.cumsum(rng.normal(0, 0.002, (n_bodies, n_frames, 3)), axis=1)
    rotvec = np.cumsum(rng.normal(0, 0.01, (n_bodies, n_frames, 3)), axis=1)
    quats = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_quat().reshape(n_bodies, n_frames, 4)
    valid = rng.random((n_bodies, n_frames)) > 0.05
    tracks = PoseTracks(scene.bodies, np.arange(n_frames) / RATE, positions, quats, valid)
    tracker = InteractionTracker(scene, model)
    assert len(tracker.layout.pair_a) == 496
    per_frame = []
    for t in range(n_frames):
        start = time.perf_counter()
        tracker.update(positions[:, t], quats[:, t], valid[:, t], tracks.times[t])
        per_frame.append(time.perf_counter() - start)
    warm = np.array(per_frame[120:]) * 1e3
    start = time.perf_counter()
    analyze_tracks(tracks, scene, model)
    batch_ms = (time.perf_counter() - start) * 1e3 / n_frames
    median, p95 = float(np.median(warm)), float(np.percentile(warm, 95))
    print(
        f"\nstreaming update, 32 bodies / 496 pairs (object phases {object_phases}, "
        f"lag {lag_s:g} s, decoder {decoder}): median {median:.3f} ms, "
        f"p95 {p95:.3f} ms per frame; batch analysis {batch_ms:.3f} ms per frame; "
        f"ratio streaming / batch = {median / batch_ms:.2f}"
    )
    # The 2 ms target holds for the default configuration (rigid object phases: the object
    # CRF needs no smoothing) and for plain filtering; a 0.5 s lag on all 496 CRFs is reported.
    if decoder == "threshold" and (object_phases == "rigid" or lag_s == 0.0):
        assert median <= 2.0
