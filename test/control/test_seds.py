"""SEDS reaching field against independent truths: integration from random starts
(scipy solve_ivp), the Lyapunov condition on a grid, the velocity norm on a grid, the
demonstrations' own paths, and an unconstrained GMR (scikit-learn mixture) as the peer."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import logsumexp
from sklearn.mixture import GaussianMixture

from interaction_segmenter.control.seds import (
    SedsError,
    SedsModel,
    fit_seds,
    lyapunov_violations,
)
from interaction_segmenter.sim.reaching import curved_reaches

TARGET = np.array([0.5, 0.1, 0.3])
DT = 2.0 / 199
BOX = 0.4  # workspace half-width around the target (m); demos start within 0.3
HORIZON = 40.0  # s; the demonstrations last 2 s


def demos_for(seed: int, count: int = 4) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    starts = TARGET + rng.uniform(-0.3, 0.3, size=(count, 3))
    return curved_reaches(starts, TARGET, seed=seed + 100)


def grid(n: int = 15) -> np.ndarray:
    axis = np.linspace(-BOX, BOX, n)
    return np.stack(np.meshgrid(axis, axis, axis), axis=-1).reshape(-1, 3) + TARGET


def integrate(field, starts: np.ndarray, horizon: float, samples: int = 400) -> np.ndarray:
    """All starts at once (the field is vectorised): positions (samples, N, 3)."""
    n = len(starts)

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        return field(y.reshape(n, 3)).ravel()

    times = np.linspace(0.0, horizon, samples)
    sol = solve_ivp(rhs, (0.0, horizon), starts.ravel(), t_eval=times, rtol=1e-5, atol=1e-7)
    assert sol.success, sol.message
    return sol.y.T.reshape(samples, n, 3)


def plain_gmr(demos: list[np.ndarray], n_components: int = 4, seed: int = 0):
    """The unconstrained peer: GMR of xdot given x from the same joint mixture, with offsets."""
    x = np.concatenate([d - TARGET for d in demos])
    xdot = np.concatenate([np.gradient(d, DT, axis=0) for d in demos])
    gmm = GaussianMixture(n_components, covariance_type="full", reg_covar=1e-6, random_state=seed)
    gmm.fit(np.hstack([x, xdot]))
    mu, cov = gmm.means_, gmm.covariances_
    sxx_inv = np.linalg.inv(cov[:, :3, :3])
    slope = np.einsum("kij,kjl->kil", cov[:, 3:, :3], sxx_inv)
    _, logdet = np.linalg.slogdet(cov[:, :3, :3])

    def field(p: np.ndarray) -> np.ndarray:
        d = (p - TARGET)[:, None, :] - mu[None, :, :3]
        maha = np.einsum("nki,kij,nkj->nk", d, sxx_inv, d)
        log_w = np.log(gmm.weights_) - 0.5 * logdet - 0.5 * maha
        h = np.exp(log_w - logsumexp(log_w, axis=1, keepdims=True))
        cond = mu[None, :, 3:] + np.einsum("kij,nkj->nki", slope, d)
        return np.einsum("nk,nki->ni", h, cond)

    return field


def converged_fraction(field, starts: np.ndarray) -> float:
    # V = |x|^2 decreases along a SEDS field, so the end distance is the closest; for the peer
    # (no such guarantee) the end distance is what a robot would be left with.
    end = integrate(field, starts, HORIZON, samples=2)[-1]
    return float(np.mean(np.linalg.norm(end - TARGET, axis=1) < 0.01))


def reproduction_error(field, demos: list[np.ndarray]) -> float:
    """Mean distance of each demonstrated sample to the path integrated from the same start."""
    starts = np.stack([d[0] for d in demos])
    paths = integrate(field, starts, 6.0, samples=1200)
    errors = []
    for i, demo in enumerate(demos):
        gaps = np.linalg.norm(demo[:, None, :] - paths[None, :, i, :], axis=2)
        errors.append(gaps.min(axis=1).mean())
    return float(np.mean(errors))


@pytest.fixture(scope="module")
def fitted() -> tuple[list[np.ndarray], SedsModel]:
    demos = demos_for(seed=3)
    return demos, fit_seds(demos, DT, TARGET)


def test_converges_from_500_random_starts(fitted) -> None:
    _, model = fitted
    starts = TARGET + np.random.default_rng(11).uniform(-BOX, BOX, size=(500, 3))
    assert converged_fraction(model.velocity, starts) == 1.0


def test_lyapunov_condition_holds_on_grid(fitted) -> None:
    _, model = fitted
    assert lyapunov_violations(model, grid()) == 0
    # The check can fail: a field pointing away from x* violates it everywhere.
    unstable = SedsModel.from_dict(model.to_dict())
    unstable.gains = -unstable.gains
    assert lyapunov_violations(unstable, grid()) == len(grid()) - 1  # all but x* itself


def test_no_spurious_attractor(fitted) -> None:
    _, model = fitted
    points = grid(21)
    distance = np.linalg.norm(points - TARGET, axis=1)
    speed = np.linalg.norm(model.velocity(points), axis=1)
    away = distance > 0.01
    # |xdot| >= margin |x| follows from x'xdot <= -margin |x|^2 (margin 0.05 1/s).
    assert (speed[away] >= 0.05 * distance[away] * (1 - 1e-9)).all()
    assert speed[away].min() > 0


def test_reproduction_and_peer_comparison(fitted) -> None:
    demos, model = fitted
    seds_error = reproduction_error(model.velocity, demos)
    gmr = plain_gmr(demos)
    gmr_error = reproduction_error(gmr, demos)
    starts = TARGET + np.random.default_rng(11).uniform(-BOX, BOX, size=(500, 3))
    gmr_converged = converged_fraction(gmr, starts)
    print(
        f"\nSEDS reproduction {seds_error * 1000:.1f} mm, plain GMR {gmr_error * 1000:.1f} mm; "
        f"plain GMR converged from {gmr_converged * 100:.1f} % of 500 starts; "
        f"SEDS fit {model.fit_seconds:.2f} s"
    )
    assert seds_error < 0.03  # within 3 cm of reaches 20-50 cm long
    assert gmr_converged < 1.0  # measured: the unconstrained field strands some starts
    # Where they are stranded: at rest away from x*, the spurious attractor SEDS excludes.
    end = integrate(gmr, starts, HORIZON, samples=2)[-1]
    stranded = np.linalg.norm(end - TARGET, axis=1) > 0.01
    assert (np.linalg.norm(gmr(end[stranded]), axis=1) < 1e-3).all()


@pytest.mark.parametrize("seed", [5, 8])
def test_held_out_demo_sets(seed: int) -> None:
    demos = demos_for(seed, count=3 + seed % 4)
    model = fit_seds(demos, DT, TARGET)
    starts = TARGET + np.random.default_rng(seed).uniform(-BOX, BOX, size=(200, 3))
    assert converged_fraction(model.velocity, starts) == 1.0
    assert lyapunov_violations(model, grid(11)) == 0
    print(
        f"\nseed {seed} ({len(demos)} demos): SEDS reproduction "
        f"{reproduction_error(model.velocity, demos) * 1000:.1f} mm, "
        f"fit {model.fit_seconds:.2f} s"
    )


def test_json_round_trip_and_validation(fitted) -> None:
    _, model = fitted
    again = SedsModel.from_dict(json.loads(json.dumps(model.to_dict())))
    points = grid(5)
    np.testing.assert_allclose(again.velocity(points), model.velocity(points), rtol=1e-12)
    bad = model.to_dict()
    bad["gains"][0][0][0] = float("nan")
    with pytest.raises(SedsError, match="gains is not finite"):
        SedsModel.from_dict(bad)
    bad = model.to_dict()
    bad["means"] = bad["means"][:-1]
    with pytest.raises(SedsError, match="means has shape"):
        SedsModel.from_dict(bad)
    bad = model.to_dict()
    bad["gains"] = (-np.asarray(bad["gains"])).tolist()
    with pytest.raises(SedsError, match="not negative definite"):
        SedsModel.from_dict(bad)
    with pytest.raises(SedsError, match="missing"):
        SedsModel.from_dict({"priors": [1.0]})


def test_bad_input_one_line_errors() -> None:
    demos = demos_for(seed=3)
    nan = [d.copy() for d in demos]
    nan[1][50, 2] = np.nan
    short = [demos[0][-1:], *demos[1:]]
    off = [d + np.array([0.0, 0.05, 0.0]) for d in demos]
    for case, pattern in ((nan, "non-finite"), (short, "1 samples"), (off, "ends 0.050 m")):
        with pytest.raises(ValueError, match=pattern) as info:
            fit_seds(case, DT, TARGET)
        assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="dt must be"):
        fit_seds(demos, 0.0, TARGET)
