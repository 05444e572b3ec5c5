"""File formats of the CLM: the model (JSON), glove labels, segments.json.

Model file (``train-clm --out``)::

    {"format": "interaction_segmenter/clm_model", "version": 2,
     "feature_names": [...], "labels": [...], "scale": [...], "reference": [...],
     "index_weight": 0.0, "per_sequence": true, "joint_weight": j, "distance_weight": w_d,
     "anchor_weight": w,
     "prior_units": [joint range, speed],
     "neutral": [...], "prototypes": [[...], ...],
     "same": [...], "different": [...], "lambda": l, "lambda_bounds": [low, high],
     "interactions": "binary" | "continuous", "n_layers": L,
     "anchors": [[... null where no evidence ...]], "anchor_labels": [...],
     "seed": 0, "solver": "async", "training": {...}}

Glove labels: ``{"times": [...], "labels": [...]}`` per frame (each glove frame takes the label
of the nearest labelled time), or ``{"segments": [{"t_start", "t_end", "label"}]}`` (frames
outside every segment are "empty"). An empty label is "empty" too.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from interaction_segmenter.actions.clm import EMPTY, ClmModel, Segmentation
from interaction_segmenter.actions.features import FeatureScaling, SequenceNorm
from interaction_segmenter.common.errors import FileFormatError, load_json_file
from interaction_segmenter.io.outputs import write_text_atomic

FORMAT = "interaction_segmenter/clm_model"
VERSION = 2  # 2: hand-object distance columns


def _floats(values: Any) -> list[Any]:
    array = np.asarray(values, dtype=float)
    return (
        [None if math.isnan(v) else v for v in array.ravel().tolist()]
        if array.ndim == 1
        else [_floats(row) for row in array]
    )


def model_to_dict(model: ClmModel) -> dict[str, Any]:
    low, high = model.lam_bounds
    return {
        "format": FORMAT,
        "version": VERSION,
        "feature_names": list(model.feature_names),
        "labels": list(model.labels),
        "scale": _floats(model.scaling.scale),
        "reference": _floats(model.scaling.reference),
        "index_weight": model.scaling.index_weight,
        "per_sequence": model.scaling.per_sequence,
        "joint_weight": model.scaling.joint_weight,
        "distance_weight": model.scaling.distance_weight,
        "prior_units": [model.scaling.prior.joint_range, model.scaling.prior.speed],
        "anchor_weight": model.anchor_weight,
        "neutral": _floats(model.neutral),
        "prototypes": _floats(model.prototypes),
        "same": _floats(model.same),
        "different": _floats(model.different),
        "lambda": model.lam,
        "lambda_bounds": [low, high if math.isfinite(high) else None],
        "interactions": model.interactions,
        "n_layers": model.n_layers,
        "anchors": _floats(model.anchors),
        "anchor_labels": list(model.anchor_labels),
        "seed": model.seed,
        "solver": model.solver,
        "training": model.training,
    }


def save_model(model: ClmModel, path: str | Path) -> None:
    write_text_atomic(path, json.dumps(model_to_dict(model), indent=1) + "\n")  # never half


def _array(data: dict[str, Any], key: str, source: str, ndim: int) -> np.ndarray:
    try:
        value = np.array(
            [[np.nan if v is None else v for v in row] for row in data[key]]
            if ndim == 2
            else [np.nan if v is None else v for v in data[key]],
            dtype=float,
        )
    except KeyError as error:
        raise FileFormatError(f"{source}: missing field {key!r}") from error
    except (TypeError, ValueError) as error:
        raise FileFormatError(f"{source}: {key}: not a {ndim}-D array of numbers") from error
    if value.ndim != ndim:
        raise FileFormatError(f"{source}: {key}: not a {ndim}-D array of numbers")
    return value


def load_model(path: str | Path) -> ClmModel:
    source = str(path)
    data = load_json_file(path)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FileFormatError(f"{source}: not a CLM model file (format {FORMAT!r})")
    if data.get("version") != VERSION:
        raise FileFormatError(f"{source}: model version {data.get('version')!r} != {VERSION}")
    try:
        names = tuple(str(n) for n in data["feature_names"])
        prototypes = _array(data, "prototypes", source, 2)
        scale = _array(data, "scale", source, 1)
        reference = _array(data, "reference", source, 1)
        neutral = _array(data, "neutral", source, 1)
        same = _array(data, "same", source, 1)
        different = _array(data, "different", source, 1)
        anchors = _array(data, "anchors", source, 2)
        low, high = data["lambda_bounds"]
        prior = data.get("prior_units", [1.0, 1.0])
        if not (
            isinstance(prior, list)
            and len(prior) == 2
            and all(_finite(v, "prior_units", source) > 0 for v in prior)
        ):
            raise FileFormatError(f"{source}: prior_units must be [joint range, speed] > 0")
        kind = data["interactions"]
        if kind not in ("binary", "binary01", "continuous"):
            raise FileFormatError(f"{source}: interactions: {kind!r} is not binary/continuous")
        d = len(names)
        if (
            prototypes.shape[1] != d
            or len(scale) != d
            or len(reference) != d
            or len(neutral) != d
            or len(same) != len(prototypes)
            or len(different) != len(prototypes)
            or anchors.shape[1] != d
            or len(data["anchor_labels"]) != len(anchors)
        ):
            raise FileFormatError(f"{source}: array sizes do not agree with each other")
        if not (np.all(np.isfinite(prototypes)) and np.all(scale > 0)):
            raise FileFormatError(f"{source}: prototypes must be finite and scales positive")
        return ClmModel(
            feature_names=names,
            labels=tuple(str(x) for x in data["labels"]),
            scaling=FeatureScaling(
                scale,
                reference,
                float(data["index_weight"]),
                bool(data.get("per_sequence")),
                _finite(data.get("joint_weight", 1.0), "joint_weight", source),
                SequenceNorm(*(_finite(v, "prior_units", source) for v in prior)),
                _finite(data["distance_weight"], "distance_weight", source),
            ),
            neutral=neutral,
            prototypes=prototypes,
            same=same,
            different=different,
            lam=float(data["lambda"]),
            lam_bounds=(float(low), math.inf if high is None else float(high)),
            interactions=kind,
            n_layers=int(data["n_layers"]),
            anchors=anchors,
            anchor_labels=tuple(str(x) for x in data["anchor_labels"]),
            seed=int(data.get("seed", 0)),
            solver="blocked" if data.get("solver") == "blocked" else "async",
            training=dict(data.get("training", {})),
            anchor_weight=_finite(data.get("anchor_weight", 0.0), "anchor_weight", source),
        )
    except KeyError as error:
        raise FileFormatError(f"{source}: missing field {error.args[0]!r}") from error
    except (TypeError, ValueError) as error:
        if isinstance(error, FileFormatError):
            raise
        raise FileFormatError(f"{source}: malformed model: {error}") from error


def _finite(value: Any, key: str, source: str) -> float:
    weight = float(value)
    if not (math.isfinite(weight) and weight >= 0):
        raise FileFormatError(f"{source}: {key} must be a finite number >= 0")
    return weight


def read_labels(path: str | Path, times: np.ndarray) -> list[str]:
    """Per glove frame labels from a labels file (see the module docstring)."""
    source = str(path)
    data = load_json_file(path)
    if not isinstance(data, dict):
        raise FileFormatError(f"{source}: labels must be a JSON object")
    if "frames" in data and isinstance(data["frames"], dict):  # simulator truth files
        data = {"times": data["frames"].get("times"), "labels": data["frames"].get("label")}
    if "times" in data and "labels" in data:
        try:
            stamps = np.asarray(data["times"], dtype=float)
            labels = [str(x) if x else EMPTY for x in data["labels"]]
        except (TypeError, ValueError) as error:
            raise FileFormatError(f"{source}: times must be numbers") from error
        if len(stamps) != len(labels) or len(stamps) == 0 or not np.all(np.isfinite(stamps)):
            raise FileFormatError(f"{source}: times and labels must be equally long, finite")
        if np.any(np.diff(stamps) <= 0):
            raise FileFormatError(f"{source}: times must increase")
        after = np.clip(np.searchsorted(stamps, times), 1, len(stamps) - 1)
        nearer_before = np.abs(times - stamps[after - 1]) <= np.abs(stamps[after] - times)
        index = (
            np.where(nearer_before, after - 1, after)
            if len(stamps) > 1
            else np.zeros(len(times), dtype=int)
        )
        return [labels[i] for i in index]
    if "segments" in data:
        out = [EMPTY] * len(times)
        try:
            for k, segment in enumerate(data["segments"]):
                t0, t1 = float(segment["t_start"]), float(segment["t_end"])
                label = str(segment["label"]) or EMPTY
                if not (math.isfinite(t0) and math.isfinite(t1) and t0 <= t1):
                    raise FileFormatError(f"{source}: segments[{k}]: t_start <= t_end needed")
                for i in np.flatnonzero((times >= t0) & (times <= t1)):
                    out[i] = label
        except (KeyError, TypeError, ValueError) as error:
            if isinstance(error, FileFormatError):
                raise
            raise FileFormatError(
                f"{source}: segments need t_start, t_end and label ({error})"
            ) from error
        return out
    raise FileFormatError(f"{source}: expected 'times' + 'labels' or 'segments'")


def segments_dict(segmentation: Segmentation) -> dict[str, Any]:
    times = segmentation.times
    return {
        "times": times.tolist(),
        "labels": segmentation.labels,
        "segments": [
            {
                "t_start": float(times[s.start]),
                "t_end": float(times[s.end]),
                "label": s.label,
                "layer": s.layer,
                "confidence": s.confidence,
            }
            for s in segmentation.segments
        ],
    }
