"""CLM benchmarks (make bench; not in the default run), with in-run baselines.

(a) CLM to convergence (`solve_async`, the offline default: 8 greedy starts, run moves) on the
    interaction matrix of a simulated glove sequence with N = 400 and N = 1500 frames
    (targets 50 ms and 1 s), against plain explicit Euler integration of the CLM ODE on the same
    matrix from the same start (stopped at its convergence test or a step budget; a budget hit
    makes the ratio an upper bound). Also the blocked (vectorised) variant and one start.
(b) The live node's update of a 400-frame window at 30 Hz (`StreamingSegmenter`, one new frame
    per update, as the node with update_every = 1): p99 (target 20 ms), against the batch
    `segment` of the same window as the in-run baseline.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from support.glove_features import labelled

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.dynamics import solve_async, solve_blocked, solve_euler
from interaction_segmenter.actions.files import load_model
from interaction_segmenter.common import paths


def _model() -> clm.ClmModel:
    return load_model(paths.config_path("default_clm_model.json"))


def _best_of(run: Callable[[], object], repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def test_clm_to_convergence_against_euler() -> None:
    model = _model()
    long_sequence = labelled(41, "person_b_long")[0]
    print()
    layers = model.n_layers
    for n, budget in ((400, 40_000), (1500, 4_000)):
        window = long_sequence.window(0, n)
        f = model.lateral().matrix(clm.scaled_features(model, window), window.evidence)

        ours = _best_of(lambda f=f: solve_async(f, layers))
        blocked = _best_of(lambda f=f: solve_blocked(f, layers))
        single = _best_of(lambda f=f: solve_async(f, layers, restarts=1))
        start = time.perf_counter()
        euler = solve_euler(f, layers, max_steps=budget)
        euler_s = time.perf_counter() - start
        bound = "" if euler.converged else f" (step budget {budget} hit: ratio is an upper bound)"
        print(
            f"N = {n}: CLM async {ours * 1e3:.1f} ms, blocked {blocked * 1e3:.1f} ms, one start "
            f"{single * 1e3:.1f} ms; Euler {euler_s:.2f} s, {euler.iterations} steps{bound}; "
            f"async / Euler = {ours / euler_s:.4f}"
        )
        assert solve_async(f, layers).converged


def test_node_update_of_a_400_frame_window() -> None:
    model = _model()
    sequence = labelled(41, "person_b_long")[0]
    segmenter = clm.StreamingSegmenter(model, window=400, every=1)
    for start in range(0, 400, 20):
        segmenter.push(sequence.window(start, start + 20))
    times = []
    for t in range(400, 700):
        start = time.perf_counter()
        segmenter.push(sequence.window(t, t + 1))
        times.append(time.perf_counter() - start)
    batch = _best_of(lambda: clm.segment(model, sequence.window(300, 700)))
    ms = np.array(times) * 1e3
    print(
        f"\nnode update, 400-frame window, 1 new frame: mean {ms.mean():.2f} ms, p99 "
        f"{np.percentile(ms, 99):.2f} ms, max {ms.max():.2f} ms; batch segment of the window "
        f"{batch * 1e3:.1f} ms; p99 / batch = {np.percentile(ms, 99) / (batch * 1e3):.3f}"
    )


def test_kmeans_implementations_on_proximity_vectors() -> None:
    """The prototypes' k-means: scikit-learn (used) against scipy.cluster.vq.kmeans2."""
    from scipy.cluster.vq import kmeans2
    from sklearn.cluster import KMeans

    from interaction_segmenter.actions.features import FeatureScaling
    from interaction_segmenter.actions.interactions import (
        LabelledSequence,
        neutral_proximity,
        sample_pairs,
    )

    features, _ = labelled(1, "person_a")
    scaling = FeatureScaling.fit([features])
    sequence = LabelledSequence(scaling.apply(features), features.evidence, np.zeros((1, 1)))
    rng = np.random.default_rng(0)
    pairs = sample_pairs([sequence], neutral_proximity([sequence], rng), 40_000, rng)
    k = clm.ClmSettings().prototypes

    def inertia(centroids: np.ndarray) -> float:
        d = ((pairs[:, None, :] - centroids[None]) ** 2).sum(axis=2)
        return float(d.min(axis=1).sum())

    start = time.perf_counter()
    ours = KMeans(n_clusters=k, n_init=1, random_state=0, max_iter=100).fit(pairs)
    sklearn_s = time.perf_counter() - start
    start = time.perf_counter()
    centroids, _ = kmeans2(pairs, k, iter=30, minit="++", seed=np.random.default_rng(0))
    scipy_s = time.perf_counter() - start
    print(
        f"\nk-means, {len(pairs)} proximity vectors x {pairs.shape[1]}, K = {k}: scikit-learn "
        f"{sklearn_s:.2f} s (inertia {inertia(ours.cluster_centers_):.4g}), scipy kmeans2 "
        f"{scipy_s:.2f} s (inertia {inertia(centroids):.4g}); sklearn / scipy = "
        f"{sklearn_s / scipy_s:.2f}"
    )
