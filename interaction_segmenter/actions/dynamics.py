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
  Column updates alone stop in local optima where a whole segment sits in a wrong layer
  (moving any single frame of it lowers E). With ``run_moves`` (default) the converged state
  is then improved by moving one whole run of consecutive frames of a layer to another layer
  (or an empty one) when that raises E, followed by column sweeps again, until no run move
  helps; the result still satisfies the consistency conditions.
* `solve_blocked` -- the vectorised variant: columns in blocks of ``block`` are updated
  together from one matrix product (block = 1 is `solve_async`); it falls back to single
  columns when a block sweep does not raise E.
* `solve_euler` -- plain explicit Euler integration of the ODE above (the benchmark baseline
  and the check that the discrete schemes find the ODE's attractors).

Initial state: ``init`` given (warm start), else the *greedy* pass: frames in a given order
join the layer with the largest positive support among the occupied ones, or open an empty
layer when none is positive (``init="random"``: seeded random layers). `solve_async` runs
greedy starts from several orders (time order, reversed, seeded random ones) and keeps the
converged state with the largest E: single starts end in local optima often enough to cost
several points of accuracy on new sequences (docs/clm.md).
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
SCAN = 64  # columns tested at once by a single-column sweep (`_single_column_sweep`)


@dataclass
class ClmResult:
    winners: IntArray  # (N,) layer per frame
    activity: FloatArray  # (N, L) final state
    iterations: int  # sweeps over all columns (Euler: steps)
    converged: bool
    support: FloatArray  # (N, L) lateral support f x at the end (+ the bias, when given)
    bias: FloatArray | None = None  # (N, L) constant input per unit (`solve_async`'s ``bias``)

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


def greedy_init(
    f: FloatArray,
    n_layers: int,
    order: IntArray | None = None,
    bias: FloatArray | None = None,
) -> IntArray:
    """Frames in ``order`` join the occupied layer of largest positive support, or open one.

    With a ``bias`` every layer is occupied from the start (its bias names it).
    """
    n = len(f)
    winners = np.full(n, -1, dtype=np.intp)
    # layer-major: adding a row of f is contiguous
    support = np.zeros((n_layers, n)) if bias is None else np.ascontiguousarray(bias.T)
    used = 0 if bias is None else n_layers
    if used == n_layers:  # every layer occupied (a bias): each frame joins its best layer
        for t in order if order is not None else range(n):
            layer = int(support[:, t].argmax())  # the first of equal ones, as max() below
            winners[t] = layer
            support[layer] += f[t]  # f symmetric: row t is column t; x = h = 1
        return winners
    for t in order if order is not None else range(n):
        s = support[:used, t].tolist()  # a handful of layers: plain Python is faster here
        best = max(range(used), key=s.__getitem__) if used else -1
        if used and s[best] > 0:
            layer = best
        elif used < n_layers:
            layer = used
            used += 1
        else:
            layer = best
        winners[t] = layer
        support[layer] += f[t] * H  # f symmetric: row t is column t
    return winners


def _initial(
    f: FloatArray,
    n_layers: int,
    init: IntArray | None,
    kind: InitKind,
    rng: np.random.Generator,
    bias: FloatArray | None = None,
) -> IntArray:
    if init is not None:
        winners = np.asarray(init, dtype=np.intp).copy()
        unset = winners < 0
        if unset.any():  # frames without a previous layer: greedy given the others
            x = one_hot(np.where(unset, 0, winners), n_layers)
            x[unset] = 0.0
            support = f @ x if bias is None else f @ x + bias
            for t in np.flatnonzero(unset):
                winners[t] = int(np.argmax(support[t]))
                support[:, winners[t]] += f[t] * H
        return winners
    if kind == "random":
        return rng.integers(0, n_layers, len(f)).astype(np.intp)
    return greedy_init(f, n_layers, bias=bias)


def _column_sweeps(
    f: FloatArray,
    winners: IntArray,
    support: FloatArray,
    rng: np.random.Generator,
    max_sweeps: int,
    block: int,
) -> tuple[int, bool]:
    """Column updates in place (``block`` columns at a time) until none changes."""
    n = len(support)
    sweeps = 0
    while sweeps < max_sweeps:
        sweeps += 1
        changed = 0
        order = rng.permutation(n)
        if block <= 1:
            changed = _single_column_sweep(f, winners, support, order)
        else:
            for start in range(0, n, block):
                changed += _block_update(f, winners, support, order[start : start + block])
        if changed == 0:
            return sweeps, True
    return sweeps, False


def _single_column_sweep(
    f: FloatArray, winners: IntArray, support: FloatArray, order: IntArray
) -> int:
    """Visit the columns in ``order``, each moving to its layer of largest support.

    The same moves as visiting them one by one, found vectorised: the columns before the next
    one that moves have unchanged supports, so one array test over the next ``SCAN`` columns of
    the order finds it (most sweeps near convergence move few columns or none, and a Python
    step per column was most of the node's update time).
    """
    changed = 0
    position = 0
    n = len(order)
    while position < n:
        ahead = order[position : position + SCAN]
        s = support[ahead]
        best = s.argmax(axis=1)
        rows = np.arange(len(ahead))
        wants = np.flatnonzero(s[rows, best] > s[rows, winners[ahead]])
        if not len(wants):
            position += len(ahead)
            continue
        k = int(wants[0])
        _move(f, winners, support, int(ahead[k]), int(best[k]))
        changed += 1
        position += k + 1
    return changed


def _move(f: FloatArray, winners: IntArray, support: FloatArray, t: int, layer: int) -> None:
    column = f[t] * H  # f symmetric: its row t is column t, and contiguous
    support[:, winners[t]] -= column
    support[:, layer] += column
    winners[t] = layer


def _block_update(f: FloatArray, winners: IntArray, support: FloatArray, cols: IntArray) -> int:
    """Move the columns of a block to their winners at once if that raises E, else one by one."""
    best = np.argmax(support[cols], axis=1)
    move = support[cols, best] > support[cols, winners[cols]]
    if not move.any():
        return 0
    cols, best = cols[move], best[move]
    old = winners[cols]
    delta = np.zeros((len(cols), support.shape[1]))
    delta[np.arange(len(cols)), best] += H
    delta[np.arange(len(cols)), old] -= H
    change = f[cols].T @ delta  # f symmetric
    # E change of the joint move: 2 sum_t dx_t . s_t + sum_{t,t' in block} dx_t . f_tt' dx_t'.
    gain = 2.0 * float((delta * support[cols]).sum()) + float((delta * change[cols]).sum())
    if gain > 0:
        support += change
        winners[cols] = best
        return len(cols)
    moved = 0
    for t, b in zip(cols, best, strict=True):
        if support[t, b] > support[t, winners[t]]:
            _move(f, winners, support, int(t), int(b))
            moved += 1
    return moved


def _best_run_move(
    f: FloatArray, winners: IntArray, support: FloatArray
) -> tuple[int, int, int] | None:
    """The move of one whole run of a layer to another layer that raises E the most.

    Moving the frames S from layer a to b changes E = sum_a x_a^T f x_a by
    2 (sum_S s_b - sum_S s_a + f(S, S)) (f symmetric, zero diagonal).
    """
    edges = np.flatnonzero(np.diff(winners)) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [len(winners)]])
    best: tuple[float, int, int, int] | None = None
    for start, stop in zip(starts, stops, strict=True):
        layer = winners[start]
        block = f[start:stop, start:stop]
        gains = support[start:stop].sum(axis=0) - support[start:stop, layer].sum() + block.sum()
        gains[layer] = -np.inf
        target = int(np.argmax(gains))
        if gains[target] > 1e-9 and (best is None or gains[target] > best[0]):
            best = (float(gains[target]), int(start), int(stop), target)
    return None if best is None else best[1:]


def _solve(
    f: FloatArray,
    n_layers: int,
    *,
    seed: int,
    init: IntArray | None,
    init_kind: InitKind,
    max_sweeps: int,
    run_moves: bool,
    restarts: int,
    block: int,
    bias: FloatArray | None = None,
) -> ClmResult:
    n = len(f)
    if init is None and init_kind == "greedy" and restarts > 1 and n > 1:
        rng = np.random.default_rng(seed)
        orders = [np.arange(n), np.arange(n)[::-1]]
        orders += [rng.permutation(n) for _ in range(restarts - 2)]
        results = [
            _solve(
                f,
                n_layers,
                seed=seed + k,
                init=greedy_init(f, n_layers, order, bias),
                init_kind=init_kind,
                max_sweeps=max_sweeps,
                run_moves=run_moves,
                restarts=1,
                block=block,
                bias=bias,
            )
            for k, order in enumerate(orders[:restarts])
        ]
        best = max(results, key=lambda r: energy(r.support, r.winners, r.bias))
        best.iterations = sum(r.iterations for r in results)
        return best
    rng = np.random.default_rng(seed)
    winners = _initial(f, n_layers, init, init_kind, rng, bias)
    support = f @ one_hot(winners, n_layers)
    if bias is not None:
        support += bias
    if n == 0:
        return ClmResult(winners, one_hot(winners, n_layers), 0, True, support, bias)
    sweeps, converged = _column_sweeps(f, winners, support, rng, max_sweeps, block)
    while run_moves and converged and sweeps < max_sweeps:
        move = _best_run_move(f, winners, support)
        if move is None:
            break
        start, stop, target = move
        for t in range(start, stop):
            _move(f, winners, support, t, target)
        more, converged = _column_sweeps(f, winners, support, rng, max_sweeps - sweeps, block)
        sweeps += more
    if block > 1 and converged:  # make sure: single-column consistency
        more, converged = _column_sweeps(f, winners, support, rng, max_sweeps, 1)
        sweeps += more
    return ClmResult(winners, one_hot(winners, n_layers), sweeps, converged, support, bias)


def solve_async(
    f: FloatArray,
    n_layers: int,
    *,
    seed: int = 0,
    init: IntArray | None = None,
    init_kind: InitKind = "greedy",
    max_sweeps: int = 200,
    run_moves: bool = True,
    restarts: int = 8,
    bias: FloatArray | None = None,
) -> ClmResult:
    """Asynchronous column updates, run moves and greedy restarts (see the module doc).

    ``bias`` (N, L): a constant input of every unit (the support of clamped anchor frames,
    `clm.segment`); it adds 2 sum bias . x to E.
    """
    return _solve(
        f,
        n_layers,
        seed=seed,
        init=init,
        init_kind=init_kind,
        max_sweeps=max_sweeps,
        run_moves=run_moves,
        restarts=restarts,
        block=1,
        bias=bias,
    )


def solve_blocked(
    f: FloatArray,
    n_layers: int,
    *,
    seed: int = 0,
    block: int = 32,
    init: IntArray | None = None,
    init_kind: InitKind = "greedy",
    max_sweeps: int = 200,
    run_moves: bool = True,
    restarts: int = 8,
    bias: FloatArray | None = None,
) -> ClmResult:
    """The vectorised variant: ``block`` columns per update (block = 1 is `solve_async`)."""
    return _solve(
        f,
        n_layers,
        seed=seed,
        init=init,
        init_kind=init_kind,
        max_sweeps=max_sweeps,
        run_moves=run_moves,
        restarts=restarts,
        block=block,
        bias=bias,
    )


def energy(support: FloatArray, winners: IntArray, bias: FloatArray | None = None) -> float:
    """E = sum_a x_a^T f x_a (+ 2 bias . x) from the supports S = f x (+ bias), x = h one-hot."""
    rows = np.arange(len(winners))
    extra = 0.0 if bias is None else float(bias[rows, winners].sum())
    return H * (float(support[rows, winners].sum()) + extra)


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
    tolerance: float = 1e-3,
) -> ClmResult:
    """Explicit Euler on the ODE from the same initial winners (x = 0.9 h there, 0.05 h else).

    Converged: max |dx/dt| < ``tolerance`` h, the winners (largest activity per column)
    unchanged since the last check, and the consistency conditions hold on the continuous
    state (no layer's support f x exceeds the winner's). Columns whose two best supports lie
    within about h of each other can keep two active units at the ODE's fixed point; the
    discrete solvers decide those, so the two may differ in such boundary frames.
    """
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
        drive = j_value * (H - x.sum(axis=1, keepdims=True)) + f @ x
        speed = float(np.max(np.abs(-x + np.maximum(drive, 0.0))))
        settled = speed < tolerance and np.array_equal(current, previous)
        support = f @ x  # the consistency conditions on the continuous state
        lead = support[np.arange(n), current][:, None] - support
        converged = settled and bool(np.all(lead >= -tolerance))
        previous = current
    return ClmResult(previous, x, steps, converged, f @ one_hot(previous, n_layers))
