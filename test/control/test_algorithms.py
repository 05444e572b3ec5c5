"""The pieces of the variance-criterion method against independent truths: brute-force DTW,
closed-form variances, synthetic criteria with known change points, closed-form GMR."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.control.criterion import variance_criterion, window_variance
from interaction_segmenter.control.demo import DemoInput, PoseStream, VectorStream, resample_demo
from interaction_segmenter.control.dtw import (
    dtw_path,
    dtw_path_numpy,
    reference_to_demo_time,
    warp_onto_reference,
)
from interaction_segmenter.control.force_model import GaussianMixtureRegression, fit_gmr
from interaction_segmenter.control.parameters import VARIABLE_INDEX, VARIABLES
from interaction_segmenter.control.segmentation import Evidence, refine_change, segment
from interaction_segmenter.control.settings import ControlSettings
from interaction_segmenter.control.stiffness import stiffness_profile


def brute_force_dtw(a: np.ndarray, b: np.ndarray, window: int) -> float:
    """Least cost over every monotone, continuous path inside the band (enumerated)."""
    n, m = len(a), len(b)

    def allowed(i: int, j: int) -> bool:
        return i - window - max(0, n - m) < j < i + window + max(0, m - n)

    best = np.inf
    # A path is a sequence of n + m - 2 - d moves; enumerate all move strings.
    for diagonals in range(min(n, m)):
        n_moves = (n - 1 - diagonals) + (m - 1 - diagonals) + diagonals
        for moves in set(
            itertools.permutations(
                "d" * diagonals + "i" * (n - 1 - diagonals) + "j" * (m - 1 - diagonals), n_moves
            )
        ):
            i = j = 0
            cost = float(((a[0] - b[0]) ** 2).sum())
            ok = True
            for move in moves:
                i += move in "di"
                j += move in "dj"
                if not allowed(i, j):
                    ok = False
                    break
                cost += float(((a[i] - b[j]) ** 2).sum())
            if ok:
                best = min(best, cost)
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("window", [2, 3, 10])
def test_dtw_implementations_equal_brute_force(seed: int, window: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(4, 2)), rng.normal(size=(5, 2))
    truth = brute_force_dtw(a, b, window)
    cost_numpy, path_numpy = dtw_path_numpy(a, b, window)
    cost_c, path_c = dtw_path(a, b, window)
    assert cost_numpy == pytest.approx(truth)
    assert cost_c == pytest.approx(truth)
    for path in (path_numpy, path_c):
        assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (3, 4)
        assert (np.diff(path, axis=0) >= 0).all() and (np.diff(path, axis=0).max(axis=1) == 1).all()


def test_dtw_recovers_a_known_time_warp() -> None:
    t_ref = np.linspace(0.0, 1.0, 200)
    warp = t_ref**1.4  # the demo runs slow first, fast later
    reference = np.stack([np.sin(6 * t_ref), np.cos(4 * t_ref)], axis=1)
    demo_times = np.linspace(0.0, 1.0, 230)
    # demo(s) = reference(warp^-1(s)): the reference time of demo time s
    inverse = np.interp(demo_times, warp, t_ref)
    demo = np.stack([np.sin(6 * inverse), np.cos(4 * inverse)], axis=1)
    _, path = dtw_path(reference, demo, 60)
    mapped = reference_to_demo_time(t_ref, path, t_ref, demo_times)
    assert np.abs(mapped - warp).max() < 0.02
    warped = warp_onto_reference(demo, path, len(t_ref))
    assert np.abs(warped - reference)[10:].max() < 0.05  # warp^-1 is steep near 0


def test_window_and_trial_variance_closed_form() -> None:
    n_t, w = 101, 11
    offsets = np.array([0.0, 1.0, 2.0, 4.0])
    t = np.arange(n_t, dtype=np.float64)
    ramp = offsets[:, None] + 0.5 * t[None, :]  # each demo: a line with its own offset
    criterion = variance_criterion(ramp[:, :, None], w)
    assert np.allclose(criterion.var_trial[:, 0], offsets.var())
    # Variance of w equally spaced points with step 0.5: 0.25 (w^2 - 1) / 12, away from the edges.
    interior = slice(w, n_t - w)
    assert np.allclose(window_variance(ramp[:, :, None], w)[interior, 0], 0.25 * (w * w - 1) / 12)
    # Var_trial is constant (normalises to 0); Var_win is largest away from the edges (-> 1).
    assert np.allclose(criterion.criterion[interior], 1.0)
    assert (criterion.criterion[:3] < 1.0).all()


def test_criterion_prefers_the_consistent_moving_variable() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0, 2 * np.pi, 300)
    consistent = np.sin(t)[None, :] + rng.normal(0, 0.01, (6, 300))
    scattered = rng.normal(0, 1.0, (6, 1)) + 0.05 * np.sin(t)[None, :]
    aligned = np.stack([consistent, scattered], axis=2)
    c = variance_criterion(aligned, 21).criterion
    assert c[20:-20, 0].mean() > c[20:-20, 1].mean() + 0.2


def synthetic_criterion(n: int, change: int, rng: np.random.Generator) -> np.ndarray:
    """References (world, a, b): a repeats before `change`, b after; z force from n//3 to 2n//3."""
    c = rng.normal(0.0, 0.05, (n, 3, len(VARIABLES)))
    for axis in "xyz":
        c[:change, 1, VARIABLE_INDEX["P" + axis]] += 0.6
        c[change:, 2, VARIABLE_INDEX["P" + axis]] += 0.6
    c[n // 3 : 2 * n // 3, :, VARIABLE_INDEX["Fz"]] += 0.9
    return c


def prior_evidence(force: np.ndarray, velocity: np.ndarray) -> Evidence:
    """The old way, kept as options: the task prior (1.5 N, 0.03 m/s), per-frame mode choice and
    per-axis frame votes, on a criterion given directly."""
    zeros = np.zeros((*force.shape[:2], len(VARIABLES)))
    return Evidence(
        force, zeros[..., :3], velocity, zeros[..., :3], 0.0, 0.0, zeros, zeros,
        (1.5, 0.03), per_episode=False, frame_trace=False,
    )  # fmt: skip


def test_segmentation_finds_known_boundaries_within_a_frame() -> None:
    rng = np.random.default_rng(4)
    n, change = 600, 437
    times = np.arange(n) / 50.0
    c = synthetic_criterion(n, change, rng)
    force = np.zeros((n, 3, 3))
    force[n // 3 : 2 * n // 3, :, 2] = 8.0  # pressing along z in every frame
    result = segment(
        times,
        c,
        ("world", "a", "b"),
        prior_evidence(force, np.zeros((n, 3, 3))),
        reference_window=51,
        mode_window=31,
        merge_tolerance_s=0.3,
        min_segment_s=0.5,
        extensions=(),
    )
    expected = [times[n // 3], times[2 * n // 3], times[change]]
    assert len(result.boundaries) == 3
    assert np.abs(np.subtract(result.boundaries, expected)).max() <= 1.5 / 50.0
    assert [s.reference for s in result.segments] == ["a", "a", "a", "b"]
    assert [s.modes["z"] for s in result.segments] == ["position", "force", "position", "position"]
    assert all(s.modes["x"] == s.modes["y"] == "position" for s in result.segments)


def test_refinement_beats_the_window_majority_position() -> None:
    gain = np.concatenate([-np.ones(100), np.ones(100)])
    assert refine_change(gain, 120, 30) == 100
    assert refine_change(gain, 85, 30) == 100


def test_force_gate_rejects_friction_that_reverses_with_motion() -> None:
    rng = np.random.default_rng(5)
    n = 600
    times = np.arange(n) / 50.0
    c = synthetic_criterion(n, n, rng)
    c[:, :, VARIABLE_INDEX["Fx"]] += 0.9  # friction looks consistent too...
    force = np.zeros((n, 3, 3))
    force[n // 3 : 2 * n // 3, :, 2] = 8.0
    velocity = np.zeros((n, 3, 3))
    velocity[:, :, 0] = 0.2 * np.sin(times * 6.0)[:, None]  # ...but the tool slides along x
    force[:, :, 0] = -3.0 * np.sign(velocity[:, :, 0])
    result = segment(
        times,
        c,
        ("world", "a", "b"),
        prior_evidence(force, velocity),
        reference_window=51,
        mode_window=31,
        merge_tolerance_s=0.3,
        min_segment_s=0.5,
        extensions=(),
    )
    assert all(s.modes["x"] == "position" for s in result.segments)
    assert [s.modes["z"] for s in result.segments] == ["position", "force", "position"]


def test_stiffness_is_lower_on_the_force_axis_and_clamped() -> None:
    rng = np.random.default_rng(6)
    settings = ControlSettings()
    c = synthetic_criterion(600, 600, rng)
    _, k = stiffness_profile(c, np.ones(600, dtype=np.intp), settings)
    contact = slice(250, 350)
    assert (k[contact, 2] < k[contact, 0]).all() and (k[contact, 2] < k[contact, 1]).all()
    assert (k[:, :3] >= settings.k_min_translation).all()
    assert (k[:, :3] <= settings.k_max_translation).all()
    assert (k[:, 3:] >= settings.k_min_rotation).all() and (
        k[:, 3:] <= settings.k_max_rotation
    ).all()


def test_gmr_single_component_is_the_linear_regression() -> None:
    mean = np.array([0.1, 5.0])
    cov = np.array([[0.04, 0.06], [0.06, 0.25]])
    g = GaussianMixtureRegression(np.array([1.0]), mean[None], cov[None])
    v = np.array([0.0, 0.1, 0.3])
    assert np.allclose(g.predict(v), 5.0 + 0.06 / 0.04 * (v - 0.1))


def test_gmr_fit_predicts_a_known_force_law() -> None:
    rng = np.random.default_rng(7)
    speed = rng.uniform(0.0, 0.3, 2000)
    force = 8.0 + 10.0 * speed**2 + rng.normal(0.0, 0.05, 2000)
    g = fit_gmr(speed, force, 0, 5, 0)
    grid = np.linspace(0.03, 0.27, 9)
    assert np.abs(g.predict(grid) - (8.0 + 10.0 * grid**2)).max() < 0.08


def test_resampling_rotates_the_wrench_into_the_world_and_removes_the_bias() -> None:
    rng = np.random.default_rng(8)
    pose_t = np.arange(0.0, 4.0, 0.01)
    yaw = np.where(pose_t < 1.0, 0.0, 1.2 * (pose_t - 1.0))
    rotations = Rotation.from_euler("zx", np.stack([yaw, np.full_like(yaw, 0.4)], 1))
    ee = PoseStream(pose_t, np.zeros((len(pose_t), 3)), rotations.as_quat())
    wrench_t = np.sort(rng.uniform(0.0, 4.0, 371))
    world_force = np.where(wrench_t[:, None] < 1.5, 0.0, np.array([[2.0, -1.0, 7.0]]))
    r_at = Rotation.from_euler(
        "zx", np.stack([np.interp(wrench_t, pose_t, yaw), np.full_like(wrench_t, 0.4)], 1)
    )
    bias = np.array([0.5, -0.3, 1.1, 0.01, 0.02, -0.01])
    values = np.concatenate([r_at.inv().apply(world_force), np.zeros((371, 3))], 1) + bias
    values += rng.normal(0.0, 1e-9, values.shape)  # a live sensor never repeats exactly...
    values[200:205] = values[199]  # ...unless its driver stalls and re-publishes the last value
    frames = resample_demo(DemoInput(ee, VectorStream(wrench_t, values)), 50.0, 0.3)
    assert np.allclose(frames.bias, bias, atol=1e-8)
    assert frames.dropped["wrench: repeated last value"] == 5
    steady = (frames.times > 1.7) & (frames.times < 3.9)
    assert np.abs(frames.force[steady] - [2.0, -1.0, 7.0]).max() < 1e-6
    rest = frames.times < 1.4
    assert np.abs(frames.force[rest]).max() < 1e-6


def test_resampling_drops_bad_samples_with_counts() -> None:
    t = np.arange(0.0, 1.0, 0.01)
    q = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    q[10] = 0.0
    p = np.zeros((len(t), 3))
    p[20] = np.nan
    t = t.copy()
    t[30] = t[29]
    frames = resample_demo(DemoInput(PoseStream(t, p, q)), 50.0)
    assert frames.dropped == {
        "end effector: non-finite or zero-norm": 2,
        "end effector: duplicate stamp": 1,
    }
    assert np.isfinite(frames.ee_positions).all()


def test_runtime_quaternion_rotation_equals_scipy() -> None:
    from interaction_segmenter.control.runtime import rotate

    rng = np.random.default_rng(9)
    for q in Rotation.random(20, random_state=1).as_quat():
        v = rng.normal(size=3)
        assert np.allclose(rotate(q, v), Rotation.from_quat(q).apply(v))
