"""Force models of the force axes: a GMM on (force along the axis, speed along the surface) with
Gaussian mixture regression of the force from the current speed; and the attractor of the
position axes (the end of the segment in its reference frame).

scikit-learn's GaussianMixture fits the joint density (full covariances; components by BIC
among 1..max, or the number fixed in the settings: the paper used 5). The regression is the
standard GMR conditional mean E[f | v] = sum_k h_k(v) (mu_f,k + S_fv,k / S_vv,k (v - mu_v,k)),
h_k the responsibilities of the components for v alone; written here because scikit-learn has
no conditional of its mixtures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.parameters import AXES, VARIABLE_INDEX
from interaction_segmenter.control.segmentation import Segment
from interaction_segmenter.control.settings import ControlSettings

FloatArray = NDArray[np.float64]
MAX_FIT_SAMPLES = 1500


@dataclass
class GaussianMixtureRegression:
    """A 2-D mixture over (v, f): predicts f from v."""

    weights: FloatArray  # (K,)
    means: FloatArray  # (K, 2) columns v, f
    covariances: FloatArray  # (K, 2, 2)

    def predict(self, v: float | FloatArray) -> FloatArray:
        x = np.atleast_1d(np.asarray(v, dtype=np.float64))
        mu_v, mu_f = self.means[:, 0], self.means[:, 1]
        s_vv = self.covariances[:, 0, 0]
        s_fv = self.covariances[:, 1, 0]
        log_h = (
            np.log(self.weights)[None, :]
            - 0.5 * np.log(2 * np.pi * s_vv)[None, :]
            - 0.5 * (x[:, None] - mu_v[None, :]) ** 2 / s_vv[None, :]
        )
        log_h -= log_h.max(axis=1, keepdims=True)
        h = np.exp(log_h)
        h /= h.sum(axis=1, keepdims=True)
        conditional = mu_f[None, :] + (s_fv / s_vv)[None, :] * (x[:, None] - mu_v[None, :])
        return np.asarray((h * conditional).sum(axis=1))

    def to_dict(self) -> dict[str, Any]:
        return {
            "weights": self.weights.tolist(),
            "means": self.means.tolist(),
            "covariances": self.covariances.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GaussianMixtureRegression:
        weights = np.asarray(data["weights"], dtype=np.float64)
        means = np.asarray(data["means"], dtype=np.float64).reshape(-1, 2)
        covariances = np.asarray(data["covariances"], dtype=np.float64).reshape(-1, 2, 2)
        if not (len(weights) == len(means) == len(covariances) >= 1):
            raise ValueError("a force model needs matching weights, means and covariances")
        if not (np.isfinite(weights).all() and (weights > 0).all()):
            raise ValueError("force model weights must be finite and > 0")
        if not (covariances[:, 0, 0] > 0).all():
            raise ValueError("force model variances must be > 0")
        return cls(weights / weights.sum(), means, covariances)


def fit_gmr(
    speed: FloatArray, force: FloatArray, n_components: int, max_components: int, seed: int
) -> GaussianMixtureRegression:
    from sklearn.mixture import GaussianMixture
    from threadpoolctl import threadpool_limits

    data = np.stack([speed, force], axis=1)
    if len(data) > MAX_FIT_SAMPLES:  # aligned frames of N demos are highly redundant
        data = data[np.linspace(0, len(data) - 1, MAX_FIT_SAMPLES).astype(np.intp)]
    counts = [n_components] if n_components else range(1, max_components + 1)
    best = None
    # 2-D data: BLAS threads only add overhead (and fight over a loaded machine's cores).
    with threadpool_limits(1):
        for k in counts:
            k = min(k, max(1, len(data) // 10))
            gmm = GaussianMixture(
                k,
                covariance_type="full",
                reg_covar=1e-6,
                random_state=seed,
                init_params="k-means++",
            )
            gmm.fit(data)
            bic = gmm.bic(data)
            if best is None or bic < best[0]:
                best = (bic, gmm)
    assert best is not None
    gmm = best[1]
    return GaussianMixtureRegression(
        np.asarray(gmm.weights_), np.asarray(gmm.means_), np.asarray(gmm.covariances_)
    )


@dataclass
class ForceModel:
    """Per segment: a GMR per force axis, the attractor of the position axes."""

    segment_index: int
    reference: str
    attractor: FloatArray  # (3,) mean end position of the segment in the reference frame
    regressions: dict[str, GaussianMixtureRegression]  # force axis -> f(v)

    def to_dict(self) -> dict[str, Any]:
        return {
            "segment_index": self.segment_index,
            "reference": self.reference,
            "attractor": self.attractor.tolist(),
            "force_axes": {axis: g.to_dict() for axis, g in self.regressions.items()},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ForceModel:
        return cls(
            int(data["segment_index"]),
            str(data["reference"]),
            np.asarray(data["attractor"], dtype=np.float64).reshape(3),
            {
                str(axis): GaussianMixtureRegression.from_dict(g)
                for axis, g in data["force_axes"].items()
            },
        )


def surface_speed(velocity: FloatArray, axis: int) -> FloatArray:
    """Speed in the plane orthogonal to `axis` (the motion along the contact surface)."""
    others = [i for i in range(3) if i != axis]
    return np.asarray(np.linalg.norm(velocity[..., others], axis=-1))


def fit_force_models(
    aligned: FloatArray,
    times: FloatArray,
    segments: list[Segment],
    references: tuple[str, ...],
    settings: ControlSettings,
) -> list[ForceModel]:
    """aligned: (N, T, R, V) parameters on the reference clock."""
    models = []
    velocity_columns = [VARIABLE_INDEX["V" + a] for a in AXES]
    for index, seg in enumerate(segments):
        r = references.index(seg.reference)
        inside = np.flatnonzero((times >= seg.t_start) & (times <= seg.t_end))
        end = inside[-1]
        attractor = aligned[:, end, r, 1:4].mean(axis=0)
        regressions = {}
        for a, axis in enumerate(AXES):
            if seg.modes[axis] != "force":
                continue
            velocity = aligned[:, inside, r][..., velocity_columns]
            speed = surface_speed(velocity, a).ravel()
            force = aligned[:, inside, r, VARIABLE_INDEX["F" + axis]].ravel()
            regressions[axis] = fit_gmr(
                speed, force, settings.gmm_components, settings.gmm_max_components, settings.seed
            )
        models.append(ForceModel(index, seg.reference, attractor, regressions))
    return models
