"""The trained interaction-phase model: feature definition and scaling, one CRF per pair kind,
decision rules (threshold, hysteresis, smoothing lag, vote rule, object-phase mode).

The modes are `Literal` types; `InteractionModel.__post_init__` is the one place that checks
them (the model file reader reports bad values with the file and field first).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from interaction_segmenter.common.types import FloatArray
from interaction_segmenter.phases.crf import CrfParameters
from interaction_segmenter.phases.feature_kernel import FEATURES_PER_WINDOW
from interaction_segmenter.phases.score_kernel import score_rows, score_step, transform_values
from interaction_segmenter.phases.stillness import StillnessSettings
from interaction_segmenter.phases.voting import VoteRule

PairKind = Literal["finger_object", "object_object"]
ObjectPhaseMode = Literal["crf", "rigid"]
# How CRF pairs are decided: 'threshold' (the decided marginal against the threshold, with
# hysteresis), 'marginal' (each frame's more probable state: the posterior marginal of the
# whole recording offline, the fixed-lag one live) or 'viterbi' (the MAP label sequence:
# exact offline, with the lag live).
Decoder = Literal["threshold", "marginal", "viterbi"]
FeatureTransform = Literal["identity", "sqrt"]  # after scaling; 'sqrt': sqrt(1 + |x|) - 1
PAIR_KINDS: tuple[PairKind, ...] = get_args(PairKind)  # the order of the model's CRFs
OBJECT_PHASE_MODES: tuple[ObjectPhaseMode, ...] = get_args(ObjectPhaseMode)
FEATURE_TRANSFORMS: tuple[FeatureTransform, ...] = get_args(FeatureTransform)
DECODERS: tuple[Decoder, ...] = get_args(Decoder)


@dataclass(frozen=True)
class AttachmentSettings:
    """Parameters of `RigidAttachmentTracker` (object_phases = 'rigid')."""

    position_tolerance_m: float = 0.004
    angle_tolerance_rad: float = 0.05
    patience_s: float = 0.1  # how long the pose must stay off before a run breaks
    joint_motion_m: float = 0.03


@dataclass(frozen=True)
class InteractionModel:
    """A trained phase model: feature definition and scaling, and one CRF per pair kind."""

    windows_s: tuple[float, ...]
    feature_scale: FloatArray  # (K,) features are divided by this before the transform
    crfs: dict[str, CrfParameters]  # PAIR_KINDS -> parameters
    feature_transform: FeatureTransform = "identity"
    decimation: int = 1
    vote_rule: VoteRule = "majority"
    threshold: float = 0.5  # a phase starts when the decided probability exceeds this
    # ... and ends when it falls below this (hysteresis); None: the threshold itself.
    release_threshold: float | None = None
    smoothing_lag_s: float = 0.0  # > 0: decide frame t - lag from p(x_{t-lag} | y_1..t)
    # Object-object phases: 'crf' (the object_object CRF, decided like the finger pairs) or
    # 'rigid' (RigidAttachmentTracker: constant relative pose since s and moved together).
    object_phases: ObjectPhaseMode = "crf"
    decoder: Decoder = "threshold"
    attachment: AttachmentSettings = field(default_factory=AttachmentSettings)
    # Finger-object phases gated on object motion (phases.stillness); None: off.
    stillness: StillnessSettings | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {self.decimation}")
        if self.smoothing_lag_s < 0:
            raise ValueError(f"smoothing_lag_s must be >= 0, got {self.smoothing_lag_s}")
        if self.smoothing_lag_s > 0 and self.decimation != 1:
            raise ValueError("fixed-lag smoothing needs decimation 1")
        if self.feature_transform not in FEATURE_TRANSFORMS:
            raise ValueError(f"unknown feature transform {self.feature_transform!r}")
        if self.object_phases not in OBJECT_PHASE_MODES:
            raise ValueError(f"unknown object_phases mode {self.object_phases!r}")
        if self.decoder not in DECODERS:
            raise ValueError(f"unknown decoder {self.decoder!r}")
        if not 0.0 <= self.release <= self.threshold:
            raise ValueError(
                f"release_threshold must be in [0, threshold], got {self.release_threshold}"
            )

    @property
    def release(self) -> float:
        """The probability below which a phase ends."""
        return self.threshold if self.release_threshold is None else self.release_threshold

    def lag_frames(self, rate_hz: float) -> int:
        return round(self.smoothing_lag_s * rate_hz)

    def kind_lag_frames(self, kind: PairKind, rate_hz: float) -> int:
        """The smoothing lag of one pair kind's CRF. In 'rigid' mode the object CRF only
        supplies the displayed (filtered) probability, so it is not smoothed."""
        if kind == "object_object" and self.object_phases == "rigid":
            return 0
        return self.lag_frames(rate_hz)

    @property
    def n_features(self) -> int:
        return FEATURES_PER_WINDOW * len(self.windows_s)

    def prepare(self, raw_features: FloatArray, columns: slice = slice(None)) -> FloatArray:
        """Raw window features (..., K) to the CRF's inputs (scaled, transformed); or those of
        some `columns` of the K features only. The transform is the scoring kernel's own
        (`phases.score_kernel._transformed`), applied in a compiled loop."""
        raw = np.asarray(raw_features, dtype=np.float64)
        scale = np.ascontiguousarray(self.feature_scale[columns], dtype=np.float64)
        flat = np.ascontiguousarray(raw.reshape(-1, raw.shape[-1]))
        prepared = np.empty(flat.shape)
        transform_values(flat, scale, self.feature_transform == "sqrt", prepared)
        return prepared.reshape(raw.shape)

    def feature_score(self, rows: FloatArray, columns: slice, weights: FloatArray) -> FloatArray:
        """weights . prepare(features) for feature-major rows (K, n, L) of the K features
        `columns`: a CRF's unary score w . phi (n, L), without the (..., K) array of `prepare`.
        The live tracker's `frame_score`, frame after frame (the same kernel, the same bits)."""
        score = np.empty(rows.shape[1:])
        score_rows(
            rows,
            np.ascontiguousarray(self.feature_scale[columns], dtype=np.float64),
            np.ascontiguousarray(weights, dtype=np.float64),
            self.feature_transform == "sqrt",
            FEATURES_PER_WINDOW,
            score,
        )
        return score

    def frame_score(self, features: FloatArray, weights: FloatArray) -> FloatArray:
        """weights . prepare(features) (n,) of one frame's features (n, K): the CRF's unary
        score, by the kernel `feature_score` runs offline (the same bits)."""
        score = np.empty(len(features))
        score_step(
            np.ascontiguousarray(np.transpose(features), dtype=np.float64),
            np.ascontiguousarray(self.feature_scale, dtype=np.float64),
            np.ascontiguousarray(weights, dtype=np.float64),
            self.feature_transform == "sqrt",
            FEATURES_PER_WINDOW,
            np.empty(len(features)),
            score,
        )
        return score
