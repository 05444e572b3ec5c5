"""Interaction-phase model files (JSON): what `train` writes and every `--model` reads.

API
---
``load_model(path) -> InteractionModel``
    Read and validate a model file. Every problem is a `FileFormatError` naming the file and
    the field (``model.json: crfs.finger_object.transition: expected 2 x 2 numbers``). It is
    plain JSON parsed with `json`: loading a model never runs code. Unknown keys warn.
``save_model(model, path)`` / ``model_to_dict(model)``
    Write (or build) the JSON; floats round-trip exactly.
``default_model_path()``
    The model shipped in ``config/`` that commands use when ``--model`` is not given.

Format (version 1)
------
.. code-block:: json

    {"format": "interaction_segmenter.crf_model", "format_version": 1,
     "features": {"windows_s": [0.1], "decimation": 1, "transform": "sqrt",
                  "scale": [18 numbers per window], "names": [...]},
     "crfs": {"finger_object": {"state_weights": [K numbers], "transition": [[a, b], [c, d]]},
              "object_object": {...}},
     "decision": {"threshold": 0.5, "release_threshold": 0.2, "smoothing_lag_s": 0.5,
                  "vote_rule": "majority",
                  "object_phases": "rigid"},
     "attachment": {"position_tolerance_m": 0.004, "angle_tolerance_rad": 0.05,
                    "patience_s": 0.1, "joint_motion_m": 0.03},
     "stillness": {"motion_speed_m_s": 0.05, "motion_window_s": 0.1,
                   "confirm_motion_m": 0.015, "still_release_s": 4.0},
     "metadata": {"command": "...", "training": {...}}}

Windows and the smoothing lag are in seconds, so a model works at any frame rate; features
are divided by ``scale`` and then transformed (``sqrt``: sqrt(1 + x) - 1) before the CRF.
``object_phases`` picks the object-object detector: ``crf`` (the object_object CRF) or
``rigid`` (`phases.attachment.RigidAttachmentTracker` with the ``attachment`` settings).
``decoder`` (optional; absent: ``threshold``) decides the CRF pairs by the threshold and
release on the decided marginal; by ``marginal``, each frame's more probable state (the
posterior of the whole recording offline, the fixed-lag one live); or by ``viterbi``, the MAP
label sequence (exact offline, with the smoothing lag live). The thresholds serve only the
``threshold`` decoder.
``stillness`` (optional; absent: off) gates finger-object phases on object motion
(`phases.stillness`): a phase is not kept alive by stillness alone.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from interaction_segmenter.common.errors import (
    FileFormatWarning,
    field_error,
    load_json_file,
)
from interaction_segmenter.common.paths import config_path
from interaction_segmenter.io.outputs import write_text_atomic
from interaction_segmenter.phases.crf import CrfParameters
from interaction_segmenter.phases.features import feature_names
from interaction_segmenter.phases.model import (
    DECODERS,
    FEATURE_TRANSFORMS,
    OBJECT_PHASE_MODES,
    PAIR_KINDS,
    AttachmentSettings,
    InteractionModel,
)
from interaction_segmenter.phases.stillness import StillnessSettings
from interaction_segmenter.phases.voting import VOTE_RULES

Choice = TypeVar("Choice", bound=str)
FORMAT = "interaction_segmenter.crf_model"
FORMAT_VERSION = 1
DEFAULT_MODEL_NAME = "default_model.json"
TOP_LEVEL_KEYS = (
    "format",
    "format_version",
    "features",
    "crfs",
    "decision",
    "attachment",
    "stillness",
    "metadata",
)
# Range limits: beyond them a model is broken, not unusual (a 1e6 s lag holds 1e8 frames of
# state; 1e308 weights turn every probability into NaN).
MAX_DECIMATION = 1000
MAX_SMOOTHING_LAG_S = 60.0
MAX_WEIGHT = 1e6
FEATURE_KEYS = ("windows_s", "decimation", "transform", "scale", "names")
CRF_KEYS = ("state_weights", "transition")
DECISION_KEYS = (
    "threshold",
    "release_threshold",
    "smoothing_lag_s",
    "vote_rule",
    "object_phases",
    "decoder",
)
ATTACHMENT_KEYS = ("position_tolerance_m", "angle_tolerance_rad", "patience_s", "joint_motion_m")
STILLNESS_KEYS = ("motion_speed_m_s", "motion_window_s", "confirm_motion_m", "still_release_s")
# Range checks of the stillness settings (seconds and metres of a tabletop demonstration).
STILLNESS_BOUNDS = {
    "motion_speed_m_s": (1e-4, 10.0),
    "motion_window_s": (1e-3, 5.0),
    "confirm_motion_m": (0.0, 1.0),
    "still_release_s": (0.0, 600.0),
}


def default_model_path() -> Path:
    """config/default_model.json of this install (the source tree in an editable install)."""
    return config_path(DEFAULT_MODEL_NAME)


def model_to_dict(model: InteractionModel) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "features": {
            "windows_s": [float(w) for w in model.windows_s],
            "decimation": int(model.decimation),
            "transform": model.feature_transform,
            "scale": [float(v) for v in model.feature_scale],
            "names": list(feature_names(model.windows_s)),
        },
        "crfs": {
            kind: {
                "state_weights": [float(v) for v in model.crfs[kind].state_weights],
                "transition": [[float(v) for v in row] for row in model.crfs[kind].transition],
            }
            for kind in PAIR_KINDS
        },
        "decision": {
            "threshold": float(model.threshold),
            "release_threshold": float(model.release),
            "smoothing_lag_s": float(model.smoothing_lag_s),
            "vote_rule": model.vote_rule,
            "object_phases": model.object_phases,
            # Written only when set, so a model file of the threshold decoder stays as it was.
            **({} if model.decoder == "threshold" else {"decoder": model.decoder}),
        },
        "attachment": {key: float(getattr(model.attachment, key)) for key in ATTACHMENT_KEYS},
        **(
            {}
            if model.stillness is None
            else {
                "stillness": {key: float(getattr(model.stillness, key)) for key in STILLNESS_KEYS}
            }
        ),
        "metadata": model.metadata,
    }


def save_model(model: InteractionModel, path: str | Path) -> None:
    text = json.dumps(model_to_dict(model), indent=1)
    write_text_atomic(path, text + "\n")  # never a half-written model


def _mapping(value: object, source: str, field_path: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise field_error(source, field_path, f"expected a mapping, got {type(value).__name__}")
    return value


def _unknown(data: dict[str, Any], known: tuple[str, ...], source: str, prefix: str) -> None:
    for key in data:
        if key not in known:
            where = f"{prefix}.{key}" if prefix else key
            warnings.warn(
                f"{source}: {where}: unknown key ignored", FileFormatWarning, stacklevel=3
            )


def _require(data: dict[str, Any], key: str, source: str, prefix: str) -> Any:
    if key not in data:
        where = f"{prefix}.{key}" if prefix else key
        raise field_error(source, where, "missing")
    return data[key]


def _number(value: object, source: str, field_path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise field_error(source, field_path, f"expected a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise field_error(source, field_path, f"expected a finite number, got {value!r}")
    return number


def _numbers(value: object, length: int | None, source: str, field_path: str) -> np.ndarray:
    if not isinstance(value, list):
        raise field_error(source, field_path, f"expected a list of numbers, got {value!r:.60}")
    if length is not None and len(value) != length:
        raise field_error(source, field_path, f"expected {length} numbers, got {len(value)}")
    return np.array(
        [_number(v, source, f"{field_path}[{i}]") for i, v in enumerate(value)], dtype=np.float64
    )


def _choice(value: object, choices: tuple[Choice, ...], source: str, field_path: str) -> Choice:
    for choice in choices:  # returns the Literal member itself, so the mode stays typed
        if value == choice:
            return choice
    raise field_error(source, field_path, f"expected one of {', '.join(choices)}, got {value!r}")


def parse_model(data: object, source: str) -> InteractionModel:
    """Validate a parsed JSON value as a model (see the module docstring for the format)."""
    top = _mapping(data, source, "")
    _unknown(top, TOP_LEVEL_KEYS, source, "")
    if _require(top, "format", source, "") != FORMAT:
        raise field_error(source, "format", f"expected {FORMAT!r}, got {top['format']!r}")
    version = _require(top, "format_version", source, "")
    if version != FORMAT_VERSION or isinstance(version, bool):
        raise field_error(
            source, "format_version", f"unsupported version {version!r} (this reads 1)"
        )

    features = _mapping(_require(top, "features", source, ""), source, "features")
    _unknown(features, FEATURE_KEYS, source, "features")
    windows = _numbers(
        _require(features, "windows_s", source, "features"), None, source, "features.windows_s"
    )
    if windows.size == 0 or np.any(windows <= 0):
        raise field_error(source, "features.windows_s", "expected positive window lengths")
    decimation = features.get("decimation", 1)
    if (
        isinstance(decimation, bool)
        or not isinstance(decimation, int)
        or not 1 <= decimation <= MAX_DECIMATION
    ):
        raise field_error(
            source,
            "features.decimation",
            f"expected an integer from 1 to {MAX_DECIMATION}, got {decimation!r}",
        )
    transform = _choice(
        features.get("transform", "identity"), FEATURE_TRANSFORMS, source, "features.transform"
    )
    n_features = 18 * windows.size
    scale = _numbers(
        _require(features, "scale", source, "features"), n_features, source, "features.scale"
    )
    if np.any(scale <= 0):
        raise field_error(source, "features.scale", "expected positive scales")

    crfs_data = _mapping(_require(top, "crfs", source, ""), source, "crfs")
    _unknown(crfs_data, PAIR_KINDS, source, "crfs")
    crfs: dict[str, CrfParameters] = {}
    for kind in PAIR_KINDS:
        prefix = f"crfs.{kind}"
        entry = _mapping(_require(crfs_data, kind, source, "crfs"), source, prefix)
        _unknown(entry, CRF_KEYS, source, prefix)
        weights = _numbers(
            _require(entry, "state_weights", source, prefix),
            n_features,
            source,
            f"{prefix}.state_weights",
        )
        rows = _require(entry, "transition", source, prefix)
        if not isinstance(rows, list) or len(rows) != 2:
            raise field_error(source, f"{prefix}.transition", "expected 2 x 2 numbers")
        transition = np.stack(
            [_numbers(row, 2, source, f"{prefix}.transition[{i}]") for i, row in enumerate(rows)]
        )
        for name, numbers in (("state_weights", weights), ("transition", transition)):
            if np.abs(numbers).max(initial=0.0) > MAX_WEIGHT:
                raise field_error(
                    source,
                    f"{prefix}.{name}",
                    f"weights beyond +-{MAX_WEIGHT:g} (the probabilities would overflow to NaN)",
                )
        crfs[kind] = CrfParameters(weights, transition)

    decision = _mapping(top.get("decision", {}), source, "decision")
    _unknown(decision, DECISION_KEYS, source, "decision")
    threshold = _number(decision.get("threshold", 0.5), source, "decision.threshold")
    if not 0.0 < threshold < 1.0:
        raise field_error(
            source, "decision.threshold", f"expected 0 < threshold < 1, got {threshold}"
        )
    release = _number(
        decision.get("release_threshold", threshold), source, "decision.release_threshold"
    )
    if not 0.0 <= release <= threshold:
        raise field_error(
            source,
            "decision.release_threshold",
            f"expected 0 <= release_threshold <= threshold ({threshold}), got {release}",
        )
    lag = _number(decision.get("smoothing_lag_s", 0.0), source, "decision.smoothing_lag_s")
    if not 0 <= lag <= MAX_SMOOTHING_LAG_S:
        raise field_error(
            source,
            "decision.smoothing_lag_s",
            f"expected 0 to {MAX_SMOOTHING_LAG_S:g} s, got {lag}",
        )
    if lag > 0 and decimation != 1:
        raise field_error(source, "decision.smoothing_lag_s", "needs features.decimation 1")
    vote_rule = _choice(
        decision.get("vote_rule", "majority"), VOTE_RULES, source, "decision.vote_rule"
    )
    object_phases = _choice(
        decision.get("object_phases", "crf"), OBJECT_PHASE_MODES, source, "decision.object_phases"
    )
    decoder = _choice(decision.get("decoder", "threshold"), DECODERS, source, "decision.decoder")
    attachment_data = _mapping(top.get("attachment", {}), source, "attachment")
    _unknown(attachment_data, ATTACHMENT_KEYS, source, "attachment")
    defaults = AttachmentSettings()
    values = {}
    for key in ATTACHMENT_KEYS:
        value = _number(
            attachment_data.get(key, getattr(defaults, key)), source, f"attachment.{key}"
        )
        if value <= 0:
            raise field_error(source, f"attachment.{key}", f"expected > 0, got {value}")
        values[key] = value
    stillness: StillnessSettings | None = None
    if "stillness" in top:
        stillness_data = _mapping(top["stillness"], source, "stillness")
        _unknown(stillness_data, STILLNESS_KEYS, source, "stillness")
        still_defaults = StillnessSettings()
        still_values = {}
        for key in STILLNESS_KEYS:
            value = _number(
                stillness_data.get(key, getattr(still_defaults, key)), source, f"stillness.{key}"
            )
            low, high = STILLNESS_BOUNDS[key]
            if not low <= value <= high:
                raise field_error(
                    source, f"stillness.{key}", f"expected {low:g} .. {high:g}, got {value}"
                )
            still_values[key] = value
        stillness = StillnessSettings(**still_values)
    metadata = _mapping(top.get("metadata", {}), source, "metadata")
    return InteractionModel(
        windows_s=tuple(float(w) for w in windows),
        feature_scale=scale,
        crfs=crfs,
        feature_transform=transform,
        decimation=int(decimation),
        vote_rule=vote_rule,
        threshold=threshold,
        release_threshold=release,
        smoothing_lag_s=lag,
        object_phases=object_phases,
        decoder=decoder,
        attachment=AttachmentSettings(**values),
        stillness=stillness,
        metadata=metadata,
    )


def load_model(path: str | Path) -> InteractionModel:
    """Read and validate a model JSON file (never executes anything from it)."""
    source = str(path)
    data = load_json_file(path)
    return parse_model(data, source)
