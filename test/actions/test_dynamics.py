"""CLM dynamics: known attractors, consistency at convergence, the solvers agree."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.actions.dynamics import (
    choose_j,
    consistent,
    one_hot,
    solve_async,
    solve_blocked,
    solve_euler,
    wta_bound,
)
from interaction_segmenter.actions.layers import permutation_accuracy, runs


def block_interactions(groups: list[int], noise: float, seed: int) -> np.ndarray:
    """+1 within a group, -1 across, symmetric noise, zero diagonal."""
    g = np.repeat(np.arange(len(groups)), groups)
    f = np.where(g[:, None] == g[None, :], 1.0, -1.0)
    rng = np.random.default_rng(seed)
    e = rng.normal(0, noise, f.shape)
    f = f + (e + e.T) / 2
    np.fill_diagonal(f, 0.0)
    return f


def test_hand_built_interactions_have_the_groups_as_attractor() -> None:
    f = block_interactions([12, 20, 9], noise=0.3, seed=0)
    truth = np.repeat(np.arange(3), [12, 20, 9])
    for solver in (solve_async, solve_blocked):
        for seed in range(4):
            result = solver(f, 3, seed=seed, init_kind="random")
            assert result.converged
            assert permutation_accuracy(result.winners, [str(t) for t in truth], 3) == 1.0
    euler = solve_euler(f, 3, seed=0, init_kind="random")
    assert euler.converged
    assert permutation_accuracy(euler.winners, [str(t) for t in truth], 3) == 1.0
    # Columnar winner-take-all: one active unit per column, near h.
    active = (euler.activity > 1e-3).sum(axis=1)
    assert np.all(active == 1)
    assert np.all(euler.activity.max(axis=1) > 0.9)


def test_consistency_conditions_hold_at_convergence() -> None:
    rng = np.random.default_rng(4)
    a = rng.normal(size=(60, 60))
    f = (a + a.T) / 2
    np.fill_diagonal(f, 0.0)
    for seed in range(3):
        result = solve_async(f, 4, seed=seed, init_kind="random")
        assert result.converged
        assert consistent(f, result.winners, 4)
        support = f @ one_hot(result.winners, 4)
        np.testing.assert_allclose(result.support, support)
        winner_support = support[np.arange(60), result.winners]
        assert np.all(support <= winner_support[:, None] + 1e-9)


def test_the_truth_started_state_is_a_fixed_point_when_consistent() -> None:
    f = block_interactions([10, 10], noise=0.0, seed=1)
    truth = np.repeat([0, 1], 10)
    result = solve_async(f, 2, init=truth)
    assert result.iterations == 1 and np.array_equal(result.winners, truth)


def test_deterministic_for_a_seed_and_warm_start_keeps_layer_ids() -> None:
    f = block_interactions([15, 15, 15], noise=0.6, seed=2)
    a = solve_async(f, 3, seed=7, init_kind="random")
    b = solve_async(f, 3, seed=7, init_kind="random")
    np.testing.assert_array_equal(a.winners, b.winners)
    permuted = (a.winners + 1) % 3  # same partition, other ids: kept as given
    warm = solve_async(f, 3, init=permuted)
    np.testing.assert_array_equal(warm.winners, permuted)


def test_j_rule_is_above_the_largest_positive_support() -> None:
    f = block_interactions([5, 8], noise=0.2, seed=3)
    p = max(np.clip(row, 0, None).sum() for row in f)
    assert wta_bound(f) == p
    assert choose_j(f) > p


def test_surplus_layers_may_stay_empty_and_runs_are_segments() -> None:
    f = block_interactions([7, 9], noise=0.1, seed=5)
    result = solve_async(f, 4)
    assert len(set(result.winners.tolist())) == 2
    assert [(s, e) for s, e, _ in runs(result.winners)] == [(0, 6), (7, 15)]


def test_bias_moves_enter_the_energy_and_the_consistency_conditions() -> None:
    """With a constant input b per unit, E = x f x + 2 b x (brute force) and at convergence
    no layer's support f x + b exceeds the winner's in any column."""
    from interaction_segmenter.actions.dynamics import energy

    rng = np.random.default_rng(3)
    f = block_interactions([10, 15, 8], noise=0.8, seed=3)
    bias = rng.normal(0.0, 2.0, (len(f), 3))
    for solver in (solve_async, solve_blocked):
        result = solver(f, 3, seed=1, bias=bias)
        x = one_hot(result.winners, 3)
        support = f @ x + bias
        assert result.converged
        assert np.all(support.max(axis=1) <= support[np.arange(len(f)), result.winners] + 1e-9)
        brute = float(np.sum(x * (f @ x)) + 2 * np.sum(bias * x))
        np.testing.assert_allclose(energy(result.support, result.winners, bias), brute)
        # A bias strong enough for one layer everywhere wins over the lateral grouping.
        strong = np.zeros_like(bias)
        strong[:, 2] = 10 * np.abs(f).sum(axis=1).max()
        assert np.all(solver(f, 3, seed=1, bias=strong).winners == 2)


def test_vectorised_sweep_makes_the_moves_of_a_column_by_column_visit() -> None:
    """`_single_column_sweep` against the plain loop (each column in order to its best layer,
    supports updated after each move), on random symmetric f from random states: the same
    winners, supports and number of moves, with sweeps both longer and shorter than SCAN."""
    from interaction_segmenter.actions.dynamics import SCAN, _single_column_sweep

    rng = np.random.default_rng(11)
    for n, layers in [(5, 2), (SCAN + 7, 3), (3 * SCAN + 1, 5)]:
        a = rng.normal(size=(n, n))
        f = (a + a.T) / 2
        np.fill_diagonal(f, 0.0)
        start = rng.integers(0, layers, n).astype(np.intp)
        order = rng.permutation(n)
        winners = start.copy()
        support = f @ one_hot(winners, layers)
        moves = 0
        for t in order:  # the reference
            best = int(support[t].argmax())
            if support[t, best] > support[t, winners[t]]:
                support[:, winners[t]] -= f[t]
                support[:, best] += f[t]
                winners[t] = best
                moves += 1
        fast = start.copy()
        fast_support = f @ one_hot(fast, layers)
        assert _single_column_sweep(f, fast, fast_support, order) == moves > 0
        np.testing.assert_array_equal(fast, winners)
        np.testing.assert_allclose(fast_support, support, atol=1e-12)


def test_greedy_start_with_a_bias_joins_each_frame_to_its_best_layer() -> None:
    """With a bias every layer is occupied: against a plain loop over the frames (support =
    bias + f of the frames placed so far, the first best layer on ties), random and tied f."""
    from interaction_segmenter.actions.dynamics import greedy_init

    rng = np.random.default_rng(5)
    for n, layers, tied in [(30, 3, False), (70, 4, True)]:
        a = rng.integers(-2, 3, size=(n, n)).astype(float) if tied else rng.normal(size=(n, n))
        f = np.triu(a, 1) + np.triu(a, 1).T
        bias = (
            rng.integers(-1, 2, size=(n, layers)).astype(float)
            if tied
            else rng.normal(size=(n, layers))
        )
        order = rng.permutation(n)
        expected = np.full(n, -1)
        for t in order:
            placed = expected >= 0
            support = bias[t] + np.array(
                [f[t, placed & (expected == b)].sum() for b in range(layers)]
            )
            expected[t] = int(np.argmax(support))
        np.testing.assert_array_equal(greedy_init(f, layers, order, bias), expected)
