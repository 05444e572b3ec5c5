"""Node parameters as data: names, defaults, descriptions and checks, without ROS.

A node declares its `Param` table through `ros.parameters.declare_all` (descriptors,
validation at start). Offline commands read the same table from the same
`--params-file` YAML (`node_name: {ros__parameters: ...}`) with `load_params_file`, so
`analyze` runs with exactly the settings the live node would use.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from interaction_segmenter.common.errors import UserFacingError


class ParameterError(UserFacingError):
    """One or more parameters have values a node cannot run with."""


Check = Callable[[Any], str | None]  # returns a complaint, or None when the value is fine


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str
    check: Check | None = None


def one_of(*choices: str) -> Check:
    return lambda value: None if value in choices else f"must be one of {', '.join(choices)}"


def at_least(minimum: float) -> Check:
    return lambda value: None if value >= minimum else f"must be >= {minimum}"


def positive(value: float) -> str | None:
    return None if value > 0 else "must be > 0"


def _type_complaint(param: Param, value: Any) -> str | None:
    expected = type(param.default)
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return None
    if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
        return f"must be of type {expected.__name__}"
    return None


def validate(owner: str, params: Sequence[Param], values: Mapping[str, Any]) -> dict[str, Any]:
    """Check every value; raise one ParameterError listing all problems."""
    problems: list[str] = []
    checked: dict[str, Any] = {}
    for param in params:
        value = values.get(param.name, param.default)
        complaint = _type_complaint(param, value)
        if complaint is None and param.check is not None:
            complaint = param.check(value)
        if complaint is not None:
            problems.append(f"{param.name} = {value!r}: {complaint}")
        checked[param.name] = float(value) if isinstance(param.default, float) else value
    if problems:
        raise ParameterError(f"{owner}: invalid parameters: " + "; ".join(problems))
    return checked


def load_params_file(path: str | Path, node_name: str, params: Sequence[Param]) -> dict[str, Any]:
    """The node's parameters from a ROS params file, defaults for the missing ones."""
    source = Path(path)
    try:
        data = yaml.safe_load(source.read_text(encoding="utf-8")) or {}
    except OSError as error:
        raise ParameterError(f"{source}: cannot read parameters file: {error}") from error
    except yaml.YAMLError as error:
        raise ParameterError(f"{source}: malformed YAML: {error}") from error
    section = data.get(node_name, data.get(f"/{node_name}", {})) if isinstance(data, dict) else None
    if not isinstance(section, dict):
        raise ParameterError(f"{source}: {node_name}: expected a mapping")
    values = section.get("ros__parameters", {})
    if not isinstance(values, dict):
        raise ParameterError(f"{source}: {node_name}.ros__parameters: expected a mapping")
    known = {p.name for p in params} | {"use_sim_time"}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(f"{source}: {node_name}: unknown parameters: {', '.join(unknown)}")
    return validate(f"{source}: {node_name}", params, values)
