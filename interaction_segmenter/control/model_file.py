"""controller.json: what `learn-controller` learned and `controller_node` runs.

    {"format": "interaction_segmenter.controller", "version": 1,
     "settings": {...ControlSettings...},
     "references": ["world", "grater", ...],
     "reference_demo": "<--bag of the medoid demonstration>",
     "time_base": {"t0": s, "rate_hz": r, "n_frames": T},   # the aligned (reference) clock
     "alignment": {"objects": [...], "mean": [...], "scale": [...], "features": [[...], ...]},
     "segments": [{"t_start", "t_end", "reference", "axes": {"x": "position"|"force", ...,
                   "rx": ...}, "stiffness": {"x": N/m, ..., "rz": Nm/rad}}, ...],
     "stiffness_profile": [[kx, ky, kz, krx, kry, krz], ...],  # (T, 6) on the aligned clock
     "damping_ratio": 0.7,
     "force_models": [{"segment_index", "reference", "attractor", "force_axes": {...}}, ...]}

Segment times are on the aligned clock (the reference demonstration's own bag clock). Loading
validates every field and raises FileFormatError naming the file and the field.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.errors import FileFormatError, field_error, read_text_file
from interaction_segmenter.control.force_model import ForceModel
from interaction_segmenter.control.learn import AlignmentFeatures, Learned
from interaction_segmenter.control.segmentation import ALL_AXES, Segment
from interaction_segmenter.control.settings import ControlSettings
from interaction_segmenter.io.outputs import write_text_atomic

FloatArray = NDArray[np.float64]
FORMAT = "interaction_segmenter.controller"
VERSION = 1
MODES = ("position", "force", "velocity")


@dataclass
class ControllerModel:
    settings: ControlSettings
    references: tuple[str, ...]
    reference_demo: str
    times: FloatArray  # (T,) aligned clock
    features: AlignmentFeatures
    reference_features: FloatArray  # (T, F) normalised
    segments: list[Segment]
    stiffness_profile: FloatArray  # (T, 6)
    force_models: list[ForceModel]

    @property
    def damping_ratio(self) -> float:
        return self.settings.damping_ratio

    def segment_at(self, t: float) -> int:
        ends = [s.t_end for s in self.segments[:-1]]
        return int(np.searchsorted(ends, t, side="right"))

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "settings": self.settings.to_dict(),
            "references": list(self.references),
            "reference_demo": self.reference_demo,
            "time_base": {
                "t0": float(self.times[0]),
                "rate_hz": self.settings.rate_hz,
                "n_frames": len(self.times),
            },
            "alignment": {
                "objects": list(self.features.objects),
                "mean": self.features.mean.tolist(),
                "scale": self.features.scale.tolist(),
                "features": np.round(self.reference_features, 6).tolist(),
            },
            "segments": [
                {
                    "t_start": s.t_start,
                    "t_end": s.t_end,
                    "reference": s.reference,
                    "axes": dict(s.modes),
                    "stiffness": dict(s.stiffness),
                }
                for s in self.segments
            ],
            "stiffness_profile": np.round(self.stiffness_profile, 3).tolist(),
            "damping_ratio": self.damping_ratio,
            "force_models": [m.to_dict() for m in self.force_models],
        }


def model_from_learned(learned: Learned, reference_name: str) -> ControllerModel:
    return ControllerModel(
        settings=learned.settings,
        references=learned.references,
        reference_demo=reference_name,
        times=learned.times,
        features=learned.features,
        reference_features=learned.reference_features,
        segments=learned.segmentation.segments,
        stiffness_profile=learned.stiffness,
        force_models=learned.force_models,
    )


def save_controller(model: ControllerModel, path: str | Path) -> Path:
    path = Path(path)
    write_text_atomic(path, json.dumps(model.to_dict(), indent=1) + "\n")
    return path


def load_controller(path: str | Path) -> ControllerModel:
    source = str(path)
    try:
        data = json.loads(read_text_file(path))
    except json.JSONDecodeError as error:
        raise FileFormatError(f"{source}: not valid JSON ({error})") from None
    return controller_from_dict(data, source)


def controller_from_dict(data: Any, source: str = "controller.json") -> ControllerModel:
    def need(obj: Any, key: str, where: str) -> Any:
        if not isinstance(obj, dict) or key not in obj:
            raise field_error(source, where, f"missing {key!r}")
        return obj[key]

    def array(value: Any, where: str, shape_tail: tuple[int, ...] = ()) -> FloatArray:
        try:
            out = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise field_error(source, where, "expected numbers") from None
        if out.ndim != 1 + len(shape_tail) or out.shape[1:] != shape_tail:
            raise field_error(source, where, f"expected shape (N, {shape_tail}) got {out.shape}")
        if not np.isfinite(out).all():
            raise field_error(source, where, "contains NaN or infinity")
        return out

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise field_error(source, "format", f"not a controller file (expected {FORMAT!r})")
    if data.get("version") != VERSION:
        raise field_error(source, "version", f"unsupported version {data.get('version')!r}")
    try:
        settings = ControlSettings.from_dict(need(data, "settings", ""))
    except (TypeError, ValueError) as error:
        raise field_error(source, "settings", str(error)) from None
    references = tuple(str(r) for r in need(data, "references", ""))
    base = need(data, "time_base", "")
    n = int(need(base, "n_frames", "time_base"))
    rate = float(need(base, "rate_hz", "time_base"))
    if n < 2 or not rate > 0:
        raise field_error(source, "time_base", "needs n_frames >= 2 and rate_hz > 0")
    times = float(need(base, "t0", "time_base")) + np.arange(n) / rate
    alignment = need(data, "alignment", "")
    objects = tuple(str(o) for o in need(alignment, "objects", "alignment"))
    n_features = 1 + (len(objects) if objects else 3) + 1
    mean = array(need(alignment, "mean", "alignment"), "alignment.mean")
    scale = array(need(alignment, "scale", "alignment"), "alignment.scale")
    rows = array(need(alignment, "features", "alignment"), "alignment.features", (n_features,))
    if len(mean) != n_features or len(scale) != n_features or (scale <= 0).any():
        raise field_error(source, "alignment", f"mean/scale need {n_features} values, scale > 0")
    if len(rows) != n:
        raise field_error(source, "alignment.features", f"expected {n} rows, got {len(rows)}")
    segments = []
    for i, raw in enumerate(need(data, "segments", "")):
        where = f"segments[{i}]"
        reference = str(need(raw, "reference", where))
        if reference not in references:
            raise field_error(source, where + ".reference", f"{reference!r} not in references")
        axes = need(raw, "axes", where)
        stiffness = need(raw, "stiffness", where)
        if not isinstance(axes, dict) or set(axes) != set(ALL_AXES):
            raise field_error(source, where + ".axes", f"needs exactly {list(ALL_AXES)}")
        if any(m not in MODES for m in axes.values()):
            raise field_error(source, where + ".axes", f"modes must be one of {MODES}")
        if not isinstance(stiffness, dict) or set(stiffness) != set(ALL_AXES):
            raise field_error(source, where + ".stiffness", f"needs exactly {list(ALL_AXES)}")
        values = array([stiffness[a] for a in ALL_AXES], where + ".stiffness")
        segments.append(
            Segment(
                float(need(raw, "t_start", where)),
                float(need(raw, "t_end", where)),
                reference,
                {str(k): str(v) for k, v in axes.items()},
                dict(zip(ALL_AXES, values.tolist(), strict=True)),
            )
        )
    if not segments:
        raise field_error(source, "segments", "no segments")
    profile = array(need(data, "stiffness_profile", ""), "stiffness_profile", (6,))
    if len(profile) != n:
        raise field_error(source, "stiffness_profile", f"expected {n} rows, got {len(profile)}")
    try:
        force_models = [ForceModel.from_dict(m) for m in need(data, "force_models", "")]
    except (KeyError, TypeError, ValueError) as error:
        raise field_error(source, "force_models", str(error)) from None
    return ControllerModel(
        settings=settings,
        references=references,
        reference_demo=str(need(data, "reference_demo", "")),
        times=times,
        features=AlignmentFeatures(objects, mean, scale),
        reference_features=rows,
        segments=segments,
        stiffness_profile=profile,
        force_models=force_models,
    )


def segments_file(demos: dict[str, list[Segment]]) -> dict[str, Any]:
    """segments.json: per --bag its segments on its own clock (x, y, z axes)."""
    return {
        "demos": {
            name: {
                "segments": [
                    {
                        "t_start": s.t_start,
                        "t_end": s.t_end,
                        "reference": s.reference,
                        "axes": {a: s.modes[a] for a in ("x", "y", "z")},
                        "stiffness": {a: s.stiffness[a] for a in ("x", "y", "z")},
                    }
                    for s in segments
                ]
            }
            for name, segments in demos.items()
        }
    }
