"""Reaching segments as a stable dynamical system (SEDS, Khansari-Zadeh & Billard, IEEE T-RO 2011).

The field is the GMR of a mixture over (x, xdot), x the position relative to the attractor x*:
xdot = sum_k h_k(x) A_k x, with h_k(x) the responsibilities of the components' position
marginals and the offsets b_k = 0 in attractor coordinates. With V = x'x,
Vdot = 2 sum_k h_k x' A_k x, which is < 0 for x != 0 whenever every A_k + A_k' is negative
definite; the fit keeps every A_k inside that set, so the attractor is the only equilibrium and
is globally asymptotically stable whatever the gating.

Fit: scikit-learn's GaussianMixture on the joint (x, xdot) samples gives the gating (priors,
position means and covariances) and a first A_k = S_xdot,x S_xx^-1, projected to stability
(the symmetric part's eigenvalues clipped below -margin, the skew part kept). SLSQP then
minimises the velocity MSE over the A_k under the constraints
lambda_max(A_k + A_k') <= -2 margin (analytic gradients). Simplification against the paper: the
gating stays at the unconstrained fit and only the A_k are optimised (the paper also moves
priors, means and covariances); the stability argument does not depend on the gating.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from sklearn.mixture import GaussianMixture

FloatArray = NDArray[np.float64]

MAX_COMPONENTS = 6
MAX_FIT_SAMPLES = 3000
DIM = 3


class SedsError(ValueError):
    """A bad demonstration set or a bad stored model (one-line message)."""


@dataclass
class SedsModel:
    """The stable field in attractor coordinates; velocity() takes world positions."""

    attractor: FloatArray  # (3,)
    priors: FloatArray  # (K,)
    means: FloatArray  # (K, 3) position means, attractor coordinates
    covariances: FloatArray  # (K, 3, 3) position covariances
    gains: FloatArray  # (K, 3, 3) the A_k
    fit_seconds: float = 0.0

    def __post_init__(self) -> None:
        _validate(self)
        self._precisions = np.linalg.inv(self.covariances)
        _, logdet = np.linalg.slogdet(self.covariances)
        self._log_norm = np.log(self.priors) - 0.5 * logdet

    def responsibilities(self, x: FloatArray) -> FloatArray:
        """h_k of positions x (N, 3), attractor coordinates; log-sum-exp keeps far points finite."""
        diff = x[:, None, :] - self.means[None, :, :]
        maha = np.einsum("nkj,nkj->nk", np.einsum("nki,kij->nkj", diff, self._precisions), diff)
        log_w = self._log_norm[None, :] - 0.5 * maha
        # log-sum-exp by hand: scipy's costs 1 ms a call, more than the rest of a node update
        weights = np.exp(log_w - log_w.max(axis=1, keepdims=True))
        return np.asarray(weights / weights.sum(axis=1, keepdims=True))

    def velocity(self, position: FloatArray) -> FloatArray:
        """xdot at world position(s) (3,) or (N, 3)."""
        p = np.asarray(position, dtype=np.float64)
        single = p.ndim == 1
        x = p.reshape(-1, DIM) - self.attractor
        h = self.responsibilities(x)
        v = np.einsum("nk,kni->ni", h, x @ self.gains.transpose(0, 2, 1))
        return np.asarray(v[0] if single else v)

    def to_dict(self) -> dict[str, Any]:
        return {
            "attractor": self.attractor.tolist(),
            "priors": self.priors.tolist(),
            "means": self.means.tolist(),
            "covariances": self.covariances.tolist(),
            "gains": self.gains.tolist(),
            "fit_seconds": float(self.fit_seconds),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SedsModel:
        try:
            arrays = {
                name: np.asarray(data[name], dtype=np.float64)
                for name in ("attractor", "priors", "means", "covariances", "gains")
            }
        except (KeyError, TypeError, ValueError) as error:
            raise SedsError(f"SEDS model: missing or non-numeric field ({error})") from None
        return cls(**arrays, fit_seconds=float(data.get("fit_seconds", 0.0)))


def _validate(model: SedsModel) -> None:
    k = model.priors.shape[0] if model.priors.ndim == 1 else -1
    shapes = {
        "attractor": (model.attractor.shape, (DIM,)),
        "priors": (model.priors.shape, (k,)),
        "means": (model.means.shape, (k, DIM)),
        "covariances": (model.covariances.shape, (k, DIM, DIM)),
        "gains": (model.gains.shape, (k, DIM, DIM)),
    }
    if not 1 <= k <= MAX_COMPONENTS:
        raise SedsError(f"SEDS model: needs 1..{MAX_COMPONENTS} components, got {k}")
    for name, (got, want) in shapes.items():
        if got != want:
            raise SedsError(f"SEDS model: {name} has shape {got}, expected {want}")
        if not np.isfinite(getattr(model, name)).all():
            raise SedsError(f"SEDS model: {name} is not finite")
    if (model.priors <= 0).any():
        raise SedsError("SEDS model: priors must be > 0")
    model.priors = model.priors / model.priors.sum()
    cov_sym = 0.5 * (model.covariances + np.swapaxes(model.covariances, 1, 2))
    if (np.linalg.eigvalsh(cov_sym)[:, 0] <= 0).any():
        raise SedsError("SEDS model: covariances must be positive definite")
    model.covariances = cov_sym
    worst = float(np.linalg.eigvalsh(model.gains + np.swapaxes(model.gains, 1, 2)).max())
    if worst >= 0:
        raise SedsError(f"SEDS model: A_k + A_k' not negative definite (eigenvalue {worst:.3g})")


def _check_demos(demos: list[FloatArray], dt: float, attractor: FloatArray, tol: float) -> None:
    if not (np.isfinite(dt) and dt > 0):
        raise SedsError(f"SEDS: dt must be finite and > 0, got {dt}")
    if attractor.shape != (DIM,) or not np.isfinite(attractor).all():
        raise SedsError(
            f"SEDS: the attractor must be 3 finite numbers, got shape {attractor.shape}"
        )
    if not demos:
        raise SedsError("SEDS: no demonstrations")
    for i, demo in enumerate(demos):
        if demo.ndim != 2 or demo.shape[1] != DIM:
            raise SedsError(f"SEDS: demonstration {i} has shape {demo.shape}, expected (T, 3)")
        if demo.shape[0] < 3:
            raise SedsError(f"SEDS: demonstration {i} has {demo.shape[0]} samples, needs >= 3")
        if not np.isfinite(demo).all():
            raise SedsError(f"SEDS: demonstration {i} has non-finite samples")
        miss = float(np.linalg.norm(demo[-1] - attractor))
        if miss > tol:
            raise SedsError(
                f"SEDS: demonstration {i} ends {miss:.3f} m from the attractor (tolerance {tol} m)"
            )


def project_stable(gain: FloatArray, margin: float) -> FloatArray:
    """Nearest A (Frobenius) with lambda_max(A + A') <= -2 margin: clip the symmetric part."""
    sym = 0.5 * (gain + gain.T)
    skew = 0.5 * (gain - gain.T)
    values, vectors = np.linalg.eigh(sym)
    return np.asarray(vectors @ np.diag(np.minimum(values, -margin)) @ vectors.T + skew)


def fit_seds(
    demos: list[FloatArray],
    dt: float,
    attractor: FloatArray,
    n_components: int = 4,
    margin: float = 0.05,
    end_tolerance: float = 0.01,
    seed: int = 0,
) -> SedsModel:
    """Fit the stable field to reaching demonstrations (each (T, 3), world frame, ending at x*).

    margin (1/s) bounds the contraction from below: xdot' x <= -margin |x|^2 everywhere.
    """
    started = time.perf_counter()
    target = np.asarray(attractor, dtype=np.float64).reshape(-1)
    arrays = [np.asarray(d, dtype=np.float64) for d in demos]
    _check_demos(arrays, dt, target, end_tolerance)
    if not 1 <= n_components <= MAX_COMPONENTS:
        raise SedsError(f"SEDS: n_components must be 1..{MAX_COMPONENTS}, got {n_components}")
    x = np.concatenate([d - target for d in arrays])
    xdot = np.concatenate([np.gradient(d, dt, axis=0) for d in arrays])
    if len(x) > MAX_FIT_SAMPLES:
        keep = np.linspace(0, len(x) - 1, MAX_FIT_SAMPLES).astype(int)
        x, xdot = x[keep], xdot[keep]
    if len(x) < 4 * n_components:
        raise SedsError(f"SEDS: {len(x)} samples are too few for {n_components} components")
    gmm = GaussianMixture(n_components, covariance_type="full", reg_covar=1e-6, random_state=seed)
    gmm.fit(np.hstack([x, xdot]))
    cov = gmm.covariances_
    gains0 = np.stack(
        [
            project_stable(cov[k, 3:, :3] @ np.linalg.inv(cov[k, :3, :3]), margin)
            for k in range(n_components)
        ]
    )
    model = SedsModel(target, gmm.weights_, gmm.means_[:, :3], cov[:, :3, :3], gains0)
    h = model.responsibilities(x)
    gains = _optimise_gains(h, x, xdot, gains0, margin)
    model = SedsModel(target, model.priors, model.means, model.covariances, gains)
    model.fit_seconds = time.perf_counter() - started
    return model


def _optimise_gains(
    h: FloatArray, x: FloatArray, xdot: FloatArray, gains0: FloatArray, margin: float
) -> FloatArray:
    """SLSQP on the velocity MSE over the A_k, one eigenvalue constraint per component."""
    k = gains0.shape[0]
    # The MSE is quadratic in the A_k: with features f_n = (h_nk x_nj)_kj it is
    # sum_i a_i' G a_i - 2 c_i' a_i + const, a_i the i-th rows of all A_k; G and c are
    # precomputed so each SLSQP step costs O(K^2), not O(samples).
    features = (h[:, :, None] * x[:, None, :]).reshape(len(x), k * DIM)
    scale = 1.0 / max(float(np.mean(xdot**2)), 1e-12)
    gram = scale * features.T @ features / len(x)
    cross = scale * features.T @ xdot / len(x)  # (K*3, 3): column i for output i

    def rows(theta: FloatArray) -> FloatArray:
        # (K*3, 3): entry [(k, j), i] = A_k[i, j]
        return np.asarray(theta.reshape(k, DIM, DIM).transpose(0, 2, 1).reshape(k * DIM, DIM))

    def objective(theta: FloatArray) -> tuple[float, FloatArray]:
        a = rows(theta)
        ga = gram @ a
        value = float(np.sum(a * ga) - 2.0 * np.sum(cross * a))
        grad_rows = 2.0 * (ga - cross)
        grad = grad_rows.reshape(k, DIM, DIM).transpose(0, 2, 1)
        return value, np.asarray(grad).ravel()

    def constraint(theta: FloatArray) -> FloatArray:
        gains = theta.reshape(k, DIM, DIM)
        top = np.linalg.eigvalsh(gains + np.swapaxes(gains, 1, 2))[:, -1]
        return np.asarray(-2.0 * margin - top)  # >= 0 when feasible

    def constraint_jac(theta: FloatArray) -> FloatArray:
        gains = theta.reshape(k, DIM, DIM)
        _, vectors = np.linalg.eigh(gains + np.swapaxes(gains, 1, 2))
        jac = np.zeros((k, k, DIM, DIM))
        for c in range(k):
            v = vectors[c, :, -1]
            jac[c, c] = -2.0 * np.outer(v, v)  # d lambda_max / dA = 2 v v'
        return jac.reshape(k, -1)

    result = minimize(
        objective,
        gains0.ravel(),
        jac=True,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": constraint, "jac": constraint_jac}],
        options={"maxiter": 300, "ftol": 1e-9},
    )
    gains = np.asarray(result.x).reshape(k, DIM, DIM)
    # SLSQP may end a hair outside the feasible set; the projection restores the guarantee.
    return np.stack([project_stable(g, margin) for g in gains])


def lyapunov_violations(model: SedsModel, grid: FloatArray, exclusion: float = 1e-3) -> int:
    """Grid points (world, (N, 3)) farther than exclusion from x* where Vdot = 2 x' xdot >= 0."""
    points = np.asarray(grid, dtype=np.float64).reshape(-1, DIM)
    x = points - model.attractor
    away = np.linalg.norm(x, axis=1) > exclusion
    vdot = 2.0 * np.sum(x * model.velocity(points), axis=1)
    return int(np.count_nonzero(away & ~(vdot < 0)))
