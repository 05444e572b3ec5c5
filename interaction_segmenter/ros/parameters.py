"""Declaring a node's `Param` table (interaction_segmenter.common.params) with descriptors.

`declare_all` declares every parameter read-only with its description (shown by
`ros2 param describe`) and validates all values at once, so a misconfigured node stops at
start with one clear message instead of misbehaving later.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node

from interaction_segmenter.common.params import Param, ParameterError, validate


def declare_all(node: Node, params: Sequence[Param]) -> dict[str, Any]:
    values = {}
    for param in params:
        descriptor = ParameterDescriptor(description=param.description, read_only=True)
        try:
            declared = node.declare_parameter(param.name, param.default, descriptor)
        except InvalidParameterTypeException as error:
            kind = type(param.default).__name__
            raise ParameterError(
                f"{node.get_name()}: parameter {param.name} must be a {kind} "
                f"(e.g. {param.default!r}): {error}"
            ) from error
        values[param.name] = declared.value
    return validate(node.get_name(), params, values)
