"""Node parameters as data: names, defaults, descriptions and checks, without ROS.

A node declares its `Param` table through `ros.parameters.declare_all` (descriptors,
validation at start). Offline commands read the same table from the same
`--params-file` YAML (`node_name: {ros__parameters: ...}`) with `load_params_file`, so
`analyze` runs with exactly the settings the live node would use.
"""

from __future__ import annotations

import difflib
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
    live: bool = False  # may change while the node runs (else read-only: restart to change)


def check_value(param: Param, value: Any) -> str | None:
    """The complaint about one value of `param`, or None when it is fine."""
    complaint = _type_complaint(param, value)
    if complaint is None and param.check is not None:
        complaint = param.check(value)
    return complaint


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
        complaint = check_value(param, value)
        if complaint is not None:
            problems.append(f"{param.name} = {value!r}: {complaint}")
        checked[param.name] = float(value) if isinstance(param.default, float) else value
    if problems:
        raise ParameterError(f"{owner}: invalid parameters: " + "; ".join(problems))
    return checked


def unknown_names_error(owner: str, unknown: Sequence[str], known: Sequence[str]) -> ParameterError:
    """One error naming every unknown parameter, with the closest known name for each."""
    parts = []
    for name in sorted(unknown):
        close = difflib.get_close_matches(name, known, n=1)
        parts.append(f"{name} (did you mean {close[0]}?)" if close else name)
    return ParameterError(f"{owner}: unknown parameters: {', '.join(parts)}")


# Parameters rclpy itself gives every node; a params file may set them for any node.
ROS_OWN_PARAMETERS = ("use_sim_time", "start_type_description_service")


def load_params_file(path: str | Path, node_name: str, params: Sequence[Param]) -> dict[str, Any]:
    """The node's parameters from a ROS params file, defaults for the missing ones.

    Read as a node reads it: the wildcard sections (``/**:``, ``**:``) apply to every node and
    the node's own section (``node_name:`` or ``/node_name:``) overrides them. A name the node
    does not have is an error in its own section (with the closest name), and ignored in a
    wildcard section (it may be another node's).
    """
    source = Path(path)
    try:
        data = yaml.safe_load(source.read_text(encoding="utf-8")) or {}
    except OSError as error:
        raise ParameterError(f"{source}: cannot read parameters file: {error}") from error
    except yaml.YAMLError as error:
        raise ParameterError(f"{source}: malformed YAML: {error}") from error
    if not isinstance(data, dict):
        raise ParameterError(f"{source}: expected a mapping of node names")
    known = [p.name for p in params]
    values: dict[str, Any] = {}
    for section_name in ("/**", "**", node_name, f"/{node_name}"):
        if section_name not in data:
            continue
        section = data[section_name]
        if not isinstance(section, dict) or not isinstance(
            section.get("ros__parameters", {}), dict
        ):
            raise ParameterError(f"{source}: {section_name}.ros__parameters: expected a mapping")
        section_values = section.get("ros__parameters", {})
        if section_name.endswith("**"):
            section_values = {k: v for k, v in section_values.items() if k in known}
        else:
            unknown = set(section_values) - set(known) - set(ROS_OWN_PARAMETERS)
            if unknown:
                raise unknown_names_error(f"{source}: {section_name}", sorted(unknown), known)
        values.update(section_values)
    return validate(f"{source}: {node_name}", params, values)
