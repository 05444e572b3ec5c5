"""Labels and results files (JSON): phases, constraints, assembly order.

API
---
``load_results(path) -> Results``
    Read and validate a labels or results file. A label file may hold only ``phases``.
    Every error is a `FileFormatError` naming the file and the field path
    (``labels.json: phases[2].intervals[0]: t0 > t1``); malformed JSON names line and column.
    Unknown keys issue a `FileFormatWarning` each.
``read_results(path) -> (Results, list[str])``
    The same, returning the warnings instead of issuing them.
``parse_results(data, source) -> (Results, list[str])``
    Validate an already parsed JSON value.
``check_against_scene(results, scene, source)``
    Every name must exist in the scene: a phase's ``a`` is a hand, finger or object and its
    ``b`` an object; constraint parents / children and the assembly order are objects. Raises
    `FileFormatError` naming the file and the field (``labels.json: phases[0].b: 'handel' is
    not an object of the scene``); the loaders cannot check this alone (files do not name
    their scene).
``labels_for_scene(results, scene, source) -> (Results, list[str])``
    For training and scoring: the phases whose pair the scene has (a hand, finger or object
    with an object), and one warning listing the pairs it does not have. A name the scene does
    not have at all is an error with a "did you mean". A file that
    matches no pair of the scene, or that has no phase at all, is a `FileFormatError`.
``check_label_times(results, first, last, source)``
    Every interval must lie within the recording's time span [first, last] (plus
    `LABEL_TIME_TOLERANCE_S`): labels on another clock (relative times for a bag stamped on
    an absolute clock) are a `FileFormatError`, not silently empty phases.
``results_metadata(t0, **sources) -> dict``
    The metadata block `analyze` and `make demo` write: ``schema_version``, ``t0``, ``units``.
``save_results(results, path)`` / ``results_to_dict(results)``
    Write (or build) the JSON; `load_results` reads it back to equal values (floats round-trip
    exactly because `json` writes the shortest repr).

Format (times in seconds on the bag / header clock)
------
.. code-block:: json

    {"metadata": {"schema_version": 1, "t0": 1700000000.0, "units": {...}, "bag": "..."},
     "phases": [{"a": "right_hand", "b": "handle", "intervals": [[t0, t1], ...]}],
     "constraints": [{"parent": "long_side_1", "child": "handle",
                      "translation": [x, y, z], "rotation": [x, y, z, w],
                      "translation_spread": 0.001, "rotation_spread": 0.01,
                      "sample_count": 240, "time_established": 12.5}],
     "assembly_order": ["long_side_1", "handle"]}

Within a pair the intervals must be in increasing order and must not overlap (touching is
allowed); a pair may be listed only once. ``metadata`` (results files) is free-form apart from
``schema_version`` (a file newer than this reader is refused) and ``t0`` (the first frame's
time: tables and plots show times as t - t0; the file itself keeps the bag clock, like labels).
Rotations are normalised on load; one whose norm is
further than 1 % from 1 is rejected as a typo rather than silently rescaled.
"""

from __future__ import annotations

import difflib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from interaction_segmenter.common.errors import (
    FileFormatError,
    field_error,
    issue_warnings,
    load_json_file,
)
from interaction_segmenter.common.types import (
    ConstraintEstimate,
    PairPhases,
    Results,
    Scene,
    pair_name,
)
from interaction_segmenter.io.outputs import write_text_atomic

TOP_LEVEL_KEYS = ("metadata", "phases", "constraints", "assembly_order")
# Version of the results format written here; a file of a newer version is refused rather than
# half understood. 1: phases, constraints, assembly_order and this metadata block.
SCHEMA_VERSION = 1
# How to read a results file, written into its metadata (the conventions of common.types).
UNITS = {
    "time": "s on the bag's header clock (t0: the first frame; tables and plots show t - t0)",
    "translation": "m, child origin in the parent frame",
    "rotation": "unit quaternion, order x y z w, child orientation in the parent frame",
    "translation_spread": "m (RMS)",
    "rotation_spread": "rad (RMS)",
}
PHASE_KEYS = ("a", "b", "intervals")
CONSTRAINT_KEYS = (
    "parent",
    "child",
    "translation",
    "rotation",
    "translation_spread",
    "rotation_spread",
    "sample_count",
    "time_established",
)
UNIT_NORM_TOLERANCE = 0.01


def _name(value: object, source: str, field_path: str) -> str:
    if not isinstance(value, str) or not value:
        raise field_error(source, field_path, f"expected a non-empty name, got {value!r}")
    return value


def _number(value: object, source: str, field_path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise field_error(source, field_path, f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise field_error(source, field_path, f"expected a finite number, got {value!r}")
    return float(value)


def _vector(value: object, length: int, source: str, field_path: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != length:
        raise field_error(source, field_path, f"expected a list of {length} numbers")
    return np.array([_number(v, source, f"{field_path}[{i}]") for i, v in enumerate(value)])


def _mapping(value: object, source: str, field_path: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise field_error(source, field_path, f"expected an object, got {type(value).__name__}")
    return value


def _unknown_keys(
    data: dict[str, Any], known: tuple[str, ...], source: str, field_path: str
) -> list[str]:
    prefix = f"{field_path}." if field_path else ""
    return [f"{source}: {prefix}{key}: unknown key ignored" for key in data if key not in known]


def _parse_phase(value: object, source: str, field_path: str, notes: list[str]) -> PairPhases:
    data = _mapping(value, source, field_path)
    notes += _unknown_keys(data, PHASE_KEYS, source, field_path)
    for key in PHASE_KEYS:
        if key not in data:
            raise field_error(source, f"{field_path}.{key}", "missing")
    a = _name(data["a"], source, f"{field_path}.a")
    b = _name(data["b"], source, f"{field_path}.b")
    if a == b:
        raise field_error(source, field_path, f"a and b are the same body {a!r}")
    intervals_data = data["intervals"]
    if not isinstance(intervals_data, list):
        raise field_error(source, f"{field_path}.intervals", "expected a list of [t0, t1]")
    intervals: list[tuple[float, float]] = []
    for i, interval in enumerate(intervals_data):
        where = f"{field_path}.intervals[{i}]"
        if not isinstance(interval, list) or len(interval) != 2:
            raise field_error(source, where, f"expected [t0, t1], got {interval!r}")
        t0 = _number(interval[0], source, f"{where}[0]")
        t1 = _number(interval[1], source, f"{where}[1]")
        if t0 > t1:
            raise field_error(source, where, f"t0 > t1 ({t0} > {t1})")
        if intervals and t0 < intervals[-1][1]:
            raise field_error(
                source,
                where,
                f"starts at {t0} before intervals[{i - 1}] ends at {intervals[-1][1]} "
                "(intervals must be sorted and must not overlap)",
            )
        intervals.append((t0, t1))
    return PairPhases(a=a, b=b, intervals=intervals)


def _parse_constraint(
    value: object, source: str, field_path: str, notes: list[str]
) -> ConstraintEstimate:
    data = _mapping(value, source, field_path)
    notes += _unknown_keys(data, CONSTRAINT_KEYS, source, field_path)
    for key in ("parent", "child", "translation", "rotation"):
        if key not in data:
            raise field_error(source, f"{field_path}.{key}", "missing")
    parent = _name(data["parent"], source, f"{field_path}.parent")
    child = _name(data["child"], source, f"{field_path}.child")
    if parent == child:
        raise field_error(source, field_path, f"parent and child are the same body {parent!r}")
    translation = _vector(data["translation"], 3, source, f"{field_path}.translation")
    rotation = _vector(data["rotation"], 4, source, f"{field_path}.rotation")
    norm = float(np.linalg.norm(rotation))
    if abs(norm - 1.0) > UNIT_NORM_TOLERANCE:
        raise field_error(
            source,
            f"{field_path}.rotation",
            f"not a unit quaternion [x, y, z, w] (norm {norm:.6g})",
        )
    extras: dict[str, Any] = {}
    for key in ("translation_spread", "rotation_spread"):
        if key in data:
            spread = _number(data[key], source, f"{field_path}.{key}")
            if spread < 0:
                raise field_error(source, f"{field_path}.{key}", f"negative ({spread})")
            extras[key] = spread
    if "sample_count" in data:
        count = data["sample_count"]
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise field_error(
                source, f"{field_path}.sample_count", f"expected a count >= 0, got {count!r}"
            )
        extras["sample_count"] = count
    if "time_established" in data:
        extras["time_established"] = _number(
            data["time_established"], source, f"{field_path}.time_established"
        )
    return ConstraintEstimate(
        parent=parent,
        child=child,
        translation=translation,
        rotation=rotation / norm,
        **extras,
    )


def _parse_metadata(value: object, source: str) -> dict[str, Any]:
    """The metadata block: free-form, except `schema_version` (1 to SCHEMA_VERSION) and `t0`
    (a finite number of seconds)."""
    metadata = dict(_mapping(value, source, "metadata"))
    if "schema_version" in metadata:
        version = metadata["schema_version"]
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise field_error(
                source, "metadata.schema_version", f"expected a positive integer, got {version!r}"
            )
        if version > SCHEMA_VERSION:
            raise field_error(
                source,
                "metadata.schema_version",
                f"{version} is newer than this interaction_segmenter reads ({SCHEMA_VERSION}); "
                "update it to read this file",
            )
    if "t0" in metadata:
        metadata["t0"] = _number(metadata["t0"], source, "metadata.t0")
    return metadata


def results_metadata(t0: float, **sources: str) -> dict[str, Any]:
    """The metadata of a results file: schema version, time origin, units and where the
    results came from (`sources`: e.g. bag, scene and model file names)."""
    from interaction_segmenter import __version__

    return {
        "schema_version": SCHEMA_VERSION,
        "generator": f"interaction_segmenter {__version__}",
        "t0": float(t0),
        "units": dict(UNITS),
        **sources,
    }


def parse_results(data: object, source: str) -> tuple[Results, list[str]]:
    """Validate a parsed labels / results JSON value; returns it and the warnings."""
    top = _mapping(data, source, "")
    notes = _unknown_keys(top, TOP_LEVEL_KEYS, source, "")
    if not any(key in top for key in TOP_LEVEL_KEYS):
        raise FileFormatError(f"{source}: holds none of {', '.join(TOP_LEVEL_KEYS)}")

    results = Results(metadata=_parse_metadata(top.get("metadata", {}), source))
    phases_data = top.get("phases", [])
    if not isinstance(phases_data, list):
        raise field_error(source, "phases", "expected a list of phases")
    pairs_seen: dict[tuple[str, str], int] = {}
    for i, phase_data in enumerate(phases_data):
        phase = _parse_phase(phase_data, source, f"phases[{i}]", notes)
        pair = (phase.a, phase.b)
        if pair in pairs_seen:
            raise field_error(
                source,
                f"phases[{i}]",
                f"pair {pair_name(phase.a, phase.b)} is listed twice "
                f"(first at phases[{pairs_seen[pair]}])",
            )
        pairs_seen[pair] = i
        results.phases.append(phase)

    constraints_data = top.get("constraints", [])
    if not isinstance(constraints_data, list):
        raise field_error(source, "constraints", "expected a list of constraints")
    for i, constraint_data in enumerate(constraints_data):
        results.constraints.append(
            _parse_constraint(constraint_data, source, f"constraints[{i}]", notes)
        )

    order_data = top.get("assembly_order", [])
    if not isinstance(order_data, list):
        raise field_error(source, "assembly_order", "expected a list of body names")
    for i, name in enumerate(order_data):
        name = _name(name, source, f"assembly_order[{i}]")
        if name in results.assembly_order:
            raise field_error(source, f"assembly_order[{i}]", f"{name!r} is listed twice")
        results.assembly_order.append(name)
    return results, notes


def check_against_scene(results: Results, scene: Scene, source: str) -> None:
    """Raise `FileFormatError` if `results` names a body or hand `scene` does not have."""
    objects = set(scene.objects)
    actors = objects | set(scene.hands) | set(scene.fingers)

    def require(name: str, allowed: set[str], field_path: str, kind: str) -> None:
        if name not in allowed:
            raise field_error(source, field_path, f"{name!r} is not {kind} of the scene")

    for i, phase in enumerate(results.phases):
        require(phase.a, actors, f"phases[{i}].a", "a hand, finger or object")
        require(phase.b, objects, f"phases[{i}].b", "an object")
    for i, constraint in enumerate(results.constraints):
        require(constraint.parent, objects, f"constraints[{i}].parent", "an object")
        require(constraint.child, objects, f"constraints[{i}].child", "an object")
    for i, name in enumerate(results.assembly_order):
        require(name, objects, f"assembly_order[{i}]", "an object")


LABEL_TIME_TOLERANCE_S = 1.0


def labels_for_scene(results: Results, scene: Scene, source: str) -> tuple[Results, list[str]]:
    """The labelled phases of pairs the scene has, and a warning naming those it has not.

    A name that is no hand or body of the scene at all is an error (with a suggestion: a typo
    would otherwise count as a missed phase); a pair of known names that the scene does not
    pair (a hand with a hand, a finger as `b`) is only left out, with the warning."""
    objects = set(scene.objects)
    actors = objects | set(scene.hands) | set(scene.fingers)
    known = sorted(actors | set(scene.tracked_bodies))
    for i, phase in enumerate(results.phases):
        for key, name in (("a", phase.a), ("b", phase.b)):
            if name not in known:
                close = difflib.get_close_matches(name, known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise field_error(
                    source, f"phases[{i}].{key}", f"{name!r} is no hand or body of the scene{hint}"
                )
    kept: list[PairPhases] = []
    missing: list[str] = []
    for phase in results.phases:
        if phase.a in actors and phase.b in objects:
            kept.append(phase)
        else:
            missing.append(pair_name(phase.a, phase.b))
    if not results.phases:
        raise FileFormatError(f"{source}: phases: no phase is labelled")
    if not kept:
        raise FileFormatError(
            f"{source}: phases: no labelled pair is a pair of the scene ({', '.join(missing)})"
        )
    if not any(phase.intervals for phase in kept):
        raise FileFormatError(f"{source}: phases: no pair of the scene has a labelled interval")
    notes = []
    if missing:
        notes.append(
            f"{source}: {len(missing)} labelled pair(s) not in the scene, ignored: "
            + ", ".join(missing)
        )
    return Results(kept, results.constraints, results.assembly_order), notes


def check_label_times(results: Results, first: float, last: float, source: str) -> None:
    """Raise `FileFormatError` if an interval lies outside the recording's span."""
    low, high = first - LABEL_TIME_TOLERANCE_S, last + LABEL_TIME_TOLERANCE_S
    for i, phase in enumerate(results.phases):
        for j, (t0, t1) in enumerate(phase.intervals):
            if t0 < low or t1 > high:
                raise field_error(
                    source,
                    f"phases[{i}].intervals[{j}]",
                    f"[{t0:.3f}, {t1:.3f}] ({pair_name(phase.a, phase.b)}) lies outside the "
                    f"recording [{first:.3f}, {last:.3f}] s (labels on another clock?)",
                )


def read_results(path: str | Path) -> tuple[Results, list[str]]:
    """Load a labels / results file; return it with the warnings instead of issuing them."""
    source = str(path)
    data = load_json_file(path)
    return parse_results(data, source)


def holds_phase_labels(path: Path) -> bool:
    """Whether a JSON file found next to a bag is meant as phase labels / results: it holds
    one of `TOP_LEVEL_KEYS`. A file that cannot be read or parsed counts as meant (its reader
    then says what is wrong with it); other methods' labels (the action segmenter's times /
    labels) do not."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return True
    return not isinstance(data, dict) or any(key in data for key in TOP_LEVEL_KEYS)


def load_results(path: str | Path) -> Results:
    """Load and validate a labels / results file; unknown keys issue a warning each."""
    results, notes = read_results(path)
    issue_warnings(notes)
    return results


def results_to_dict(results: Results) -> dict[str, Any]:
    """The JSON value of `results` (all optional constraint fields included; the metadata
    block only when there is one: label files need none)."""
    metadata = {"metadata": dict(results.metadata)} if results.metadata else {}
    return {
        **metadata,
        "phases": [
            {"a": p.a, "b": p.b, "intervals": [[float(t0), float(t1)] for t0, t1 in p.intervals]}
            for p in results.phases
        ],
        "constraints": [
            {
                "parent": c.parent,
                "child": c.child,
                "translation": [float(v) for v in c.translation],
                "rotation": [float(v) for v in c.rotation],
                "translation_spread": float(c.translation_spread),
                "rotation_spread": float(c.rotation_spread),
                "sample_count": int(c.sample_count),
                "time_established": float(c.time_established),
            }
            for c in results.constraints
        ],
        "assembly_order": list(results.assembly_order),
    }


def save_results(results: Results, path: str | Path) -> None:
    """Write `results` as JSON (validated first, so we never write a file we cannot read)."""
    data = results_to_dict(results)
    parse_results(data, str(path))
    write_text_atomic(path, format_results_json(data))


def format_results_json(data: dict[str, Any]) -> str:
    """JSON with one phase / constraint per line: readable and diff-friendly for labels."""
    sections = []
    for key, value in data.items():
        if isinstance(value, list) and value and isinstance(value[0], dict):
            items = ",\n".join(f"    {json.dumps(item, allow_nan=False)}" for item in value)
            sections.append(f"  {json.dumps(key)}: [\n{items}\n  ]")
        else:
            sections.append(f"  {json.dumps(key)}: {json.dumps(value, allow_nan=False)}")
    return "{\n" + ",\n".join(sections) + "\n}\n"
