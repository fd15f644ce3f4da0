"""Parameter descriptors and checks shared by the project's ROS 2 nodes.

Every node declares its parameters with a ParameterDescriptor (description, read-only flag,
range) and refuses bad values at start-up with a message that names the parameter; these
helpers keep that declaration short and the messages uniform across nodes.
"""
from __future__ import annotations

import difflib
import math
from typing import Any, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def describe(text: str, *, read_only: bool = True, int_range: tuple[int, int] | None = None,
             float_range: tuple[float, float] | None = None) -> ParameterDescriptor:
    """A descriptor with an optional inclusive integer or floating-point range."""
    desc = ParameterDescriptor(description=text, read_only=read_only)
    if int_range is not None:
        desc.integer_range = [IntegerRange(from_value=int_range[0], to_value=int_range[1], step=1)]
    if float_range is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=float(float_range[0]),
                                                        to_value=float(float_range[1]), step=0.0)]
    return desc


def require_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """value if it is one of choices, else ValueError naming the parameter."""
    if value not in choices:
        raise ValueError(f"parameter '{name}' must be one of {tuple(choices)} (got {value!r})")
    return value


def require_xy(name: str, value: Sequence[float]) -> tuple[float, float]:
    """A point [x, y] of two finite numbers, else ValueError naming the parameter."""
    xy = list(value)
    if len(xy) != 2 or not all(math.isfinite(float(v)) for v in xy):
        raise ValueError(f"parameter '{name}' must be two finite numbers [x, y] (got {xy!r})")
    return float(xy[0]), float(xy[1])


ALLOW_UNKNOWN_PARAM = "allow_unknown_parameters"


def refuse_unknown_parameters(node: Any) -> None:
    """ValueError naming every ``-p name:=value`` given to `node` that it did not declare.

    rclpy drops such overrides without a word, so a misspelt or removed parameter would leave
    the node running on its default. Call it after the node declared all its parameters.
    ``-p allow_unknown_parameters:=true`` turns the refusal into a warning (for a shared
    parameter file that also holds other nodes' parameters).
    """
    node.declare_parameter(ALLOW_UNKNOWN_PARAM, False, describe(
        "start even if -p gives parameters this node does not declare (they are then only "
        "warned about); default: refuse them, exit 2"))
    # rclpy keeps the overrides of the command line and of the constructor in this dict (the
    # public API has no getter); a missing attribute only skips the check.
    overrides = getattr(node, "_parameter_overrides", None) or {}
    unknown = sorted(name for name in overrides if not node.has_parameter(name))
    if not unknown:
        return
    declared = sorted(node.list_parameters([], 0).names)
    hints = [f"{name!r} -> {close[0]!r}?" for name in unknown
             if (close := difflib.get_close_matches(name, declared, n=1))]
    text = (f"unknown parameter(s) {unknown} for node {node.get_fully_qualified_name()}"
            + (f" (did you mean {', '.join(hints)})" if hints else "") + f"; it declares {declared}")
    if node.get_parameter(ALLOW_UNKNOWN_PARAM).value:
        node.get_logger().warning(f"{text}: ignored ({ALLOW_UNKNOWN_PARAM} is true)")
        return
    raise ValueError(f"{text} (-p {ALLOW_UNKNOWN_PARAM}:=true to start anyway)")
