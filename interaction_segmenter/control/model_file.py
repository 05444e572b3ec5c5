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
     "force_models": [{"segment_index", "reference", "attractor", "force_axes": {...}}, ...],
     "scene": {"end_effector", "objects", "wrench_topic", "tactile_topic", "topics"},  # optional
     "reaching": [{"segment_index", ...SedsModel...}, ...],  # optional: SEDS per reaching segment
     "reference_path": [[x, y, z], ...]}  # optional (T, 3): mean path in each frame's reference

Segment times are on the aligned clock (the reference demonstration's own bag clock). Loading
validates every field and raises FileFormatError naming the file and the field: sizes are
bounded before anything is allocated (n_frames <= MAX_FRAMES, the arrays' lengths checked on
the parsed lists), segments must be in order (t_start <= t_end, each starting where or after
the previous one ends) and their stiffness in (0, 1e5] N/m, (0, 1e4] Nm/rad. `scene` binds
the file to the scene it was learned with (bodies and topics; `scene_mismatch` compares).
`reaching` (optional, still version 1: a reader without it falls back to the attractor, the
target it had before) holds the SEDS fields of the reaching segments (`control.reaching`),
each validated by `SedsModel.from_dict` (shapes, finite, A_k + A_k' negative definite);
`reference_path` (optional too) the mean path the live target follows by progress.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.errors import FileFormatError, field_error, read_text_file
from interaction_segmenter.common.types import Scene
from interaction_segmenter.control.force_model import ForceModel
from interaction_segmenter.control.learn import AlignmentFeatures, Learned
from interaction_segmenter.control.seds import SedsError, SedsModel
from interaction_segmenter.control.segmentation import ALL_AXES, Segment
from interaction_segmenter.control.settings import ControlSettings
from interaction_segmenter.io.outputs import write_text_atomic

FloatArray = NDArray[np.float64]
MAX_FRAMES = 500_000  # about 2.8 h of reference demonstration at 50 Hz
MAX_SEGMENTS = 10_000
STIFFNESS_BOUNDS = (1e5, 1e5, 1e5, 1e4, 1e4, 1e4)  # exclusive 0, inclusive these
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
    scene: dict[str, Any] | None = None  # what it was learned with (`scene_record`)
    reaching: dict[int, SedsModel] = field(default_factory=dict)  # segment -> SEDS field
    reference_path: FloatArray | None = None  # (T, 3) in the reference frame of each frame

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
            **({"scene": self.scene} if self.scene is not None else {}),
            **(
                {
                    "reaching": [
                        {"segment_index": i, **m.to_dict()}
                        for i, m in sorted(self.reaching.items())
                    ]
                }
                if self.reaching
                else {}
            ),
            **(
                {"reference_path": np.round(self.reference_path, 6).tolist()}
                if self.reference_path is not None
                else {}
            ),
        }


def scene_record(scene: Scene) -> dict[str, Any]:
    """What a controller is bound to: the end effector, the reference objects, the streams and
    the topics of those bodies."""
    objects = sorted(o for o in scene.objects if o != scene.end_effector)
    bodies = [b for b in (scene.end_effector, *objects) if b]
    return {
        "end_effector": scene.end_effector or "",
        "objects": objects,
        "wrench_topic": scene.wrench_topic or "",
        "tactile_topic": scene.tactile_topic or "",
        "topics": {body: scene.topic_of(body) for body in bodies},
    }


def scene_mismatch(model: ControllerModel, scene: Scene) -> tuple[list[str], list[str]]:
    """(errors, warnings) of running `model` in `scene`: other bodies or streams are errors (a
    controller learned for another set-up); other topics only a warning (a live driver may
    publish the same bodies elsewhere than the recording did)."""
    if model.scene is None:
        return [], ["the controller file names no scene (learned before files were bound)"]
    learned, now = model.scene, scene_record(scene)
    errors, warnings = [], []
    for key in ("end_effector", "objects"):
        if learned.get(key) != now[key]:
            errors.append(f"{key}: learned with {learned.get(key)!r}, the scene has {now[key]!r}")
    for key in ("wrench_topic", "tactile_topic"):
        if bool(learned.get(key)) != bool(now[key]):
            errors.append(f"{key}: learned with {learned.get(key)!r}, the scene has {now[key]!r}")
        elif learned.get(key) != now[key]:
            warnings.append(f"{key}: learned on {learned.get(key)!r}, now {now[key]!r}")
    for body, topic in now["topics"].items():
        if learned.get("topics", {}).get(body, topic) != topic:
            warnings.append(f"{body}: learned on {learned['topics'][body]!r}, now {topic!r}")
    return errors, warnings


def model_from_learned(
    learned: Learned,
    reference_name: str,
    scene: Scene | None = None,
    reaching: dict[int, SedsModel] | None = None,
    reference_path: FloatArray | None = None,
) -> ControllerModel:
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
        scene=scene_record(scene) if scene is not None else None,
        reaching=dict(reaching or {}),
        reference_path=reference_path,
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

    def number(value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise field_error(source, where, f"expected a number, got {value!r}")
        if not np.isfinite(value):
            raise field_error(source, where, "must be finite")
        return float(value)

    def sequence(
        value: Any, where: str, length: int | None = None, at_most: int | None = None
    ) -> list[Any]:
        """A JSON list, its length checked before numpy sees it."""
        if not isinstance(value, list):
            raise field_error(source, where, "expected a list")
        if length is not None and len(value) != length:
            raise field_error(source, where, f"expected {length} rows, got {len(value)}")
        if at_most is not None and len(value) > at_most:
            raise field_error(source, where, f"more than {at_most} entries")
        return value

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise field_error(source, "format", f"not a controller file (expected {FORMAT!r})")
    if data.get("version") != VERSION:
        raise field_error(source, "version", f"unsupported version {data.get('version')!r}")
    try:
        settings = ControlSettings.from_dict(need(data, "settings", ""))
    except (TypeError, ValueError) as error:
        raise field_error(source, "settings", str(error)) from None
    if not 0.0 < settings.rate_hz <= 1000.0:
        raise field_error(source, "settings.rate_hz", "must be in (0, 1000]")
    references = tuple(str(r) for r in sequence(need(data, "references", ""), "references"))
    base = need(data, "time_base", "")
    n = number(need(base, "n_frames", "time_base"), "time_base.n_frames")
    rate = number(need(base, "rate_hz", "time_base"), "time_base.rate_hz")
    t0 = number(need(base, "t0", "time_base"), "time_base.t0")
    if n != int(n) or not 2 <= n <= MAX_FRAMES:
        raise field_error(source, "time_base.n_frames", f"must be an integer in [2, {MAX_FRAMES}]")
    n = int(n)
    if not np.isclose(rate, settings.rate_hz):
        raise field_error(source, "time_base.rate_hz", "must equal settings.rate_hz")
    times = t0 + np.arange(n) / rate
    alignment = need(data, "alignment", "")
    objects = tuple(str(o) for o in sequence(need(alignment, "objects", "alignment"), "objects"))
    n_features = 1 + (len(objects) if objects else 3) + 1
    mean = array(need(alignment, "mean", "alignment"), "alignment.mean")
    scale = array(need(alignment, "scale", "alignment"), "alignment.scale")
    rows_raw = sequence(need(alignment, "features", "alignment"), "alignment.features", n)
    rows = array(rows_raw, "alignment.features", (n_features,))
    if len(mean) != n_features or len(scale) != n_features or (scale <= 0).any():
        raise field_error(source, "alignment", f"mean/scale need {n_features} values, scale > 0")
    segments: list[Segment] = []
    raw_segments = sequence(need(data, "segments", ""), "segments", None, MAX_SEGMENTS)
    for i, raw in enumerate(raw_segments):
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
        if not ((values > 0) & (values <= np.asarray(STIFFNESS_BOUNDS))).all():
            raise field_error(
                source, where + ".stiffness", "must be > 0 and <= 1e5 N/m, 1e4 Nm/rad"
            )
        t_start = number(need(raw, "t_start", where), where + ".t_start")
        t_end = number(need(raw, "t_end", where), where + ".t_end")
        if t_start > t_end:
            raise field_error(source, where, f"t_start {t_start} > t_end {t_end}")
        if segments and t_start < segments[-1].t_end - 1e-6:
            raise field_error(source, where, f"starts at {t_start}, before segment {i - 1} ends")
        segments.append(
            Segment(
                t_start,
                t_end,
                reference,
                {str(k): str(v) for k, v in axes.items()},
                dict(zip(ALL_AXES, values.tolist(), strict=True)),
            )
        )
    if not segments:
        raise field_error(source, "segments", "no segments")
    profile_raw = sequence(need(data, "stiffness_profile", ""), "stiffness_profile", n)
    profile = array(profile_raw, "stiffness_profile", (6,))
    try:
        force_models = [ForceModel.from_dict(m) for m in need(data, "force_models", "")]
    except (KeyError, TypeError, ValueError) as error:
        raise field_error(source, "force_models", str(error)) from None
    scene = data.get("scene")
    if scene is not None and not (
        isinstance(scene, dict)
        and isinstance(scene.get("objects"), list)
        and isinstance(scene.get("topics"), dict)
    ):
        raise field_error(source, "scene", "expected end_effector, objects, streams and topics")
    reaching: dict[int, SedsModel] = {}
    for i, raw in enumerate(sequence(data.get("reaching", []), "reaching", None, MAX_SEGMENTS)):
        where = f"reaching[{i}]"
        index = number(need(raw, "segment_index", where), where + ".segment_index")
        if index != int(index) or not 0 <= index < len(segments) or int(index) in reaching:
            raise field_error(source, where, f"segment_index {index}: no such segment, or twice")
        try:
            reaching[int(index)] = SedsModel.from_dict(raw)
        except SedsError as error:
            raise field_error(source, where, str(error)) from None
    path = None
    if "reference_path" in data:
        path_raw = sequence(data["reference_path"], "reference_path", n)
        path = array(path_raw, "reference_path", (3,))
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
        scene=scene,
        reaching=reaching,
        reference_path=path,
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
