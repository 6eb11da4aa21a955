"""Refuse misspelled parameters: rclpy silently ignores overrides (params file or -p) for names a
node never declares, so a typo would leave a default in force without a word."""

from __future__ import annotations


def check_unknown_parameters(node) -> None:
    """Raise ValueError naming every override the node did not declare, and what is allowed.

    Call after every ``declare_parameter``. The overrides are the node's own (``-p``,
    ``--params-file`` sections matching the node: ``/**``, its fully qualified name).
    """
    overrides = set(getattr(node, "_parameter_overrides", {}) or {})
    declared = set(node._parameters)  # noqa: SLF001 -- rclpy has no public listing before Jazzy's
    unknown = sorted(overrides - declared)
    if unknown:
        allowed = ", ".join(sorted(declared))
        raise ValueError(f"node {node.get_fully_qualified_name()}: unknown parameter(s) {', '.join(unknown)}; "
                         f"allowed: {allowed}")
