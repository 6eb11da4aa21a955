"""Refuse misspelled parameters and non-finite values: rclpy silently ignores overrides (params file
or -p) for names a node never declares, so a typo would leave a default in force without a word; and
rclpy's own checks let NaN or inf into a double parameter that has no range."""

from __future__ import annotations

import math


def check_unknown_parameters(node) -> None:
    """Raise ValueError naming every override the node did not declare, and what is allowed.

    Call after every ``declare_parameter``. The overrides are the node's own (``-p``,
    ``--params-file`` sections matching the node: ``/**``, its fully qualified name).
    Also installs :func:`refuse_non_finite` for later changes (``SetParameters``).
    """
    overrides = set(getattr(node, "_parameter_overrides", {}) or {})
    declared = set(node._parameters)  # noqa: SLF001 -- rclpy has no public listing before Jazzy's
    unknown = sorted(overrides - declared)
    if unknown:
        allowed = ", ".join(sorted(declared))
        raise ValueError(f"node {node.get_fully_qualified_name()}: unknown parameter(s) {', '.join(unknown)}; "
                         f"allowed: {allowed}")
    guard_parameter_changes(node)


def non_finite_reason(parameters) -> str:
    """'' if every double (or double array) value is finite, else why not (names, values, allowed)."""
    bad = []
    for p in parameters:
        value = p.value
        values = value if isinstance(value, (list, tuple)) or type(value).__name__ == "array" else [value]
        if any(isinstance(v, float) and not math.isfinite(v) for v in values):
            bad.append(f"{p.name} = {value!r}")
    if not bad:
        return ""
    return f"non-finite value(s): {', '.join(bad)}; allowed: finite numbers"


def refuse_non_finite(parameters):
    """on-set-parameters callback: refuse NaN/inf with the reason (rclpy's range check refuses them
    only where a floating_point_range is declared)."""
    from rcl_interfaces.msg import SetParametersResult

    reason = non_finite_reason(parameters)
    return SetParametersResult(successful=not reason, reason=reason)


def guard_parameter_changes(node) -> None:
    """Install refuse_non_finite on ``node`` once (idempotent)."""
    if getattr(node, "_glider_non_finite_guard", False):
        return
    node.add_on_set_parameters_callback(refuse_non_finite)
    node._glider_non_finite_guard = True  # noqa: SLF001
