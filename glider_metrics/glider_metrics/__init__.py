"""The indicators of one mission run (core: no rclpy).

``series``: a run's time series (positions, modes, leader, comms) as typed arrays, from the
engine's arrays or the simulator's log. ``metrics``: the Table 4 indicators of Lu et al. (2026)
and the diagnostics beside them, defined in docs/metrics.md. Both the mission commands (which
print a run's indicators) and the evaluation (which aggregates many runs) use them.
"""
