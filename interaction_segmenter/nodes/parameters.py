"""Declaring node parameters with descriptors and validating them once at start.

Every parameter of a node is one `Param` entry: its default, a description shown by
`ros2 param describe`, and a check. `declare_all` declares them all read-only and returns
their values, raising `ParameterError` with one message listing every bad value, so a
misconfigured node stops at start with a clear message instead of misbehaving later.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from interaction_segmenter.errors import UserFacingError


class ParameterError(UserFacingError):
    """One or more parameters have values the node cannot run with."""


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


def declare_all(node: Node, params: Sequence[Param]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    problems: list[str] = []
    for param in params:
        descriptor = ParameterDescriptor(description=param.description, read_only=True)
        value = node.declare_parameter(param.name, param.default, descriptor).value
        complaint = param.check(value) if param.check is not None else None
        if complaint is not None:
            problems.append(f"{param.name} = {value!r}: {complaint}")
        values[param.name] = value
    if problems:
        raise ParameterError(f"{node.get_name()}: invalid parameters: " + "; ".join(problems))
    return values
