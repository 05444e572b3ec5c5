"""Declaring a node's `Param` table (interaction_segmenter.common.params) with descriptors.

`declare_all` declares every parameter read-only with its description (shown by
`ros2 param describe`) and validates all values at once, so a misconfigured node stops at
start with one clear message instead of misbehaving later.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.common.params import (
    ROS_OWN_PARAMETERS,
    Param,
    ParameterError,
    check_value,
    unknown_names_error,
    validate,
)


def declare_all(node: Node, params: Sequence[Param]) -> dict[str, Any]:
    values = {}
    for param in params:
        descriptor = ParameterDescriptor(description=param.description, read_only=not param.live)
        try:
            declared = node.declare_parameter(param.name, param.default, descriptor)
        except InvalidParameterTypeException as error:
            kind = type(param.default).__name__
            raise ParameterError(
                f"{node.get_name()}: parameter {param.name} must be a {kind} "
                f"(e.g. {param.default!r}): {error}"
            ) from error
        values[param.name] = declared.value
    # rclpy ignores overrides (--params-file, -p) of names a node never declares: a typo would
    # silently run with the default. A name close to one of ours is taken for a typo and
    # refused; others may be meant for another node (a shared `/**` section): a warning.
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    known = [p.name for p in params]
    unknown = [
        name
        for name in overrides
        if name not in values
        and name not in ROS_OWN_PARAMETERS
        and not name.startswith("qos_overrides.")
    ]
    typos = [name for name in unknown if difflib.get_close_matches(name, known, n=1)]
    if typos:
        raise unknown_names_error(node.get_name(), typos, known)
    for name in unknown:
        node.get_logger().warning(f"parameter {name} is not one of this node's: ignored")
    return validate(node.get_name(), params, values)


def accept_live_changes(
    node: Node, params: Sequence[Param], apply: Callable[[dict[str, Any]], str]
) -> None:
    """Let `ros2 param set` change the `live` parameters while the node runs.

    A change is checked like a start value (type and range); a valid one is passed to
    `apply(changes)`, which returns what it did (logged). Read-only parameters are refused by
    rclpy itself with its own reason; a bad value is refused here, with the parameter's rule.
    """
    from rcl_interfaces.msg import SetParametersResult

    table = {p.name: p for p in params}

    def on_set(parameters: list[Any]) -> SetParametersResult:
        changes = {}
        for parameter in parameters:
            param = table.get(parameter.name)
            if param is None or not param.live:
                continue
            complaint = check_value(param, parameter.value)
            if complaint is not None:
                return SetParametersResult(
                    successful=False, reason=f"{parameter.name} = {parameter.value!r}: {complaint}"
                )
            changes[parameter.name] = (
                float(parameter.value) if isinstance(param.default, float) else parameter.value
            )
        if changes:
            try:
                done = apply(changes)
            except UserFacingError as error:
                return SetParametersResult(successful=False, reason=str(error))
            node.get_logger().warning(done)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
