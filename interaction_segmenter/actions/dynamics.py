"""Competitive Layer Model dynamics (Wersing, Steil & Ritter 2001) on a lateral interaction matrix.

State x (N columns = frames, L layers), h_t = 1:

    dx_ta/dt = -x_ta + sigma(J (h_t - sum_b x_tb) + sum_t' f_tt' x_t'a),   sigma = max(0, .)

J rule (documented in docs/clm.md): J = P + h with P = max_t sum_t' max(f_tt', 0), the largest
lateral support any column can receive. Then in a column whose total activity exceeds
h + P / J every unit's input is negative, so a column's activity stays near h and the layers
of a column compete for it (columnar winner-take-all); a column's fixed point given the other
columns is a single active unit at the layer of largest lateral support s_ta = sum f_tt' x_t'a
whenever that support leads the second by more than h J / (J + 1).

Solvers (all deterministic for a seed; x entries are 0 or h):

* `solve_async` -- the usual CLM scheme: columns are visited one at a time in a seeded random
  order and set to their winner-take-all fixed point (the layer of largest lateral support;
  the current winner is kept on a tie). The supports S = f x are kept up to date with one
  O(N) column update per change, so a sweep costs O(N L) plus O(N) per change. Each change
  raises E = sum_a x_a^T f x_a (f symmetric, zero diagonal), so the sweeps end; they stop when
  the consistency conditions sum_t' f_tt' x_t'b <= sum_t' f_tt' x_t'a^ hold in every column.
* `solve_blocked` -- the vectorised variant: columns in blocks of ``block`` are updated
  together from one matrix product (block = 1 is `solve_async`); it falls back to single
  columns when a block sweep does not raise E.
* `solve_euler` -- plain explicit Euler integration of the ODE above (the benchmark baseline
  and the check that the discrete schemes find the ODE's attractors).

Initial state: ``init`` given (warm start), else the *greedy* pass: frames in time order join
the layer with the largest positive support among the occupied ones, or open an empty layer
when none is positive (``init="random"``: seeded random layers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
InitKind = Literal["greedy", "random"]

H = 1.0


@dataclass
class ClmResult:
    winners: IntArray  # (N,) layer per frame
    activity: FloatArray  # (N, L) final state
    iterations: int  # sweeps over all columns (Euler: steps)
    converged: bool
    support: FloatArray  # (N, L) lateral support f x at the end

    @property
    def n_layers(self) -> int:
        return self.activity.shape[1]


def wta_bound(f: FloatArray) -> float:
    """P = max_t sum_t' max(f_tt', 0): the largest positive lateral support of a column."""
    return float(np.max(np.clip(f, 0.0, None).sum(axis=1))) if len(f) else 0.0


def choose_j(f: FloatArray) -> float:
    return wta_bound(f) + H


def consistent(f: FloatArray, winners: IntArray, n_layers: int) -> bool:
    """The consistency conditions: no layer has more support in a column than its winner."""
    support = f @ one_hot(winners, n_layers)
    return bool(np.all(support.max(axis=1) <= support[np.arange(len(winners)), winners] + 1e-9))


def one_hot(winners: IntArray, n_layers: int) -> FloatArray:
    x = np.zeros((len(winners), n_layers))
    x[np.arange(len(winners)), winners] = H
    return x


def greedy_init(f: FloatArray, n_layers: int, order: IntArray | None = None) -> IntArray:
    n = len(f)
    winners = np.full(n, -1, dtype=np.intp)
    support = np.zeros((n, n_layers))
    used = 0
    for t in order if order is not None else range(n):
        s = support[t, :used]
        if used and s.max() > 0:
            layer = int(np.argmax(s))
        elif used < n_layers:
            layer = used
            used += 1
        else:
            layer = int(np.argmax(s))
        winners[t] = layer
        support[:, layer] += f[:, t] * H
    return winners


def _initial(
    f: FloatArray,
    n_layers: int,
    init: IntArray | None,
    kind: InitKind,
    rng: np.random.Generator,
) -> IntArray:
    if init is not None:
        winners = np.asarray(init, dtype=np.intp).copy()
        unset = winners < 0
        if unset.any():  # frames without a previous layer: greedy given the others
            x = one_hot(np.where(unset, 0, winners), n_layers)
            x[unset] = 0.0
            support = f @ x
            for t in np.flatnonzero(unset):
                winners[t] = int(np.argmax(support[t]))
                support[:, winners[t]] += f[:, t] * H
        return winners
    if kind == "random":
        return rng.integers(0, n_layers, len(f)).astype(np.intp)
    return greedy_init(f, n_layers)


def solve_async(
    f: FloatArray,
    n_layers: int,
    *,
    seed: int = 0,
    init: IntArray | None = None,
    init_kind: InitKind = "greedy",
    max_sweeps: int = 200,
) -> ClmResult:
    rng = np.random.default_rng(seed)
    n = len(f)
    winners = _initial(f, n_layers, init, init_kind, rng)
    support = f @ one_hot(winners, n_layers)
    sweeps = 0
    converged = n == 0
    while not converged and sweeps < max_sweeps:
        sweeps += 1
        changed = 0
        for t in rng.permutation(n):
            s = support[t]
            current = winners[t]
            best = int(np.argmax(s))
            if s[best] > s[current]:
                column = f[:, t] * H
                support[:, current] -= column
                support[:, best] += column
                winners[t] = best
                changed += 1
        converged = changed == 0
    return ClmResult(winners, one_hot(winners, n_layers), sweeps, converged, support)


def solve_blocked(
    f: FloatArray,
    n_layers: int,
    *,
    seed: int = 0,
    block: int = 16,
    init: IntArray | None = None,
    init_kind: InitKind = "greedy",
    max_sweeps: int = 200,
) -> ClmResult:
    rng = np.random.default_rng(seed)
    n = len(f)
    winners = _initial(f, n_layers, init, init_kind, rng)
    support = f @ one_hot(winners, n_layers)
    sweeps = 0
    converged = n == 0
    rows = np.arange(n)
    while not converged and sweeps < max_sweeps:
        sweeps += 1
        changed = 0
        order = rng.permutation(n)
        for start in range(0, n, block):
            cols = order[start : start + block]
            best = np.argmax(support[cols], axis=1)
            gain = support[cols, best] - support[cols, winners[cols]]
            move = gain > 0
            if not move.any():
                continue
            cols, best = cols[move], best[move]
            energy_before = _energy(support, winners, rows)
            old = winners[cols].copy()
            delta = np.zeros((len(cols), n_layers))
            delta[np.arange(len(cols)), best] += H
            delta[np.arange(len(cols)), old] -= H
            new_support = support + f[:, cols] @ delta
            new_winners = winners.copy()
            new_winners[cols] = best
            if _energy(new_support, new_winners, rows) > energy_before:
                support, winners = new_support, new_winners
                changed += len(cols)
            else:  # moves that block each other: one column at a time
                for t, b in zip(cols, best, strict=True):
                    if support[t, b] > support[t, winners[t]]:
                        column = f[:, t] * H
                        support[:, winners[t]] -= column
                        support[:, b] += column
                        winners[t] = b
                        changed += 1
        converged = changed == 0
    return ClmResult(winners, one_hot(winners, n_layers), sweeps, converged, support)


def _energy(support: FloatArray, winners: IntArray, rows: IntArray) -> float:
    return float(support[rows, winners].sum())


def solve_euler(
    f: FloatArray,
    n_layers: int,
    *,
    seed: int = 0,
    init: IntArray | None = None,
    init_kind: InitKind = "greedy",
    j: float | None = None,
    dt: float | None = None,
    max_steps: int = 200_000,
    check_every: int = 50,
) -> ClmResult:
    """Explicit Euler on the ODE from the same initial winners (x = 0.9 h there, 0.05 h else)."""
    rng = np.random.default_rng(seed)
    n = len(f)
    j_value = choose_j(f) if j is None else j
    # Stability of explicit Euler: dt below 2 / (largest rate) = 2 / (1 + J L + |f|).
    rate = 1.0 + j_value * n_layers + float(np.max(np.abs(f).sum(axis=1))) if n else 1.0
    step = 0.5 / rate if dt is None else dt
    winners = _initial(f, n_layers, init, init_kind, rng)
    x = np.full((n, n_layers), 0.05 * H)
    x[np.arange(n), winners] = 0.9 * H
    steps = 0
    converged = n == 0
    previous = winners
    while not converged and steps < max_steps:
        for _ in range(check_every):
            drive = j_value * (H - x.sum(axis=1, keepdims=True)) + f @ x
            x += step * (-x + np.maximum(drive, 0.0))
        steps += check_every
        current = np.argmax(x, axis=1)
        second = np.sort(x, axis=1)[:, -2] if n_layers > 1 else np.zeros(n)
        settled = bool(np.all(second < 1e-3 * H)) and np.array_equal(current, previous)
        converged = settled and consistent(f, current, n_layers)
        previous = current
    return ClmResult(previous, x, steps, converged, f @ one_hot(previous, n_layers))
