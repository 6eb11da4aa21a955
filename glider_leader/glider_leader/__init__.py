"""Multi-objective leader evaluation and rotation of the formation (Section 4.3 of Lu et al., 2026) and the leader-election node.

Skeleton: this package is laid out and builds, but holds no working code yet; see the project's issues for what fills it.
"""
