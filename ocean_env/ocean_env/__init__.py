"""Ocean environment of the glider formation simulation.

Core modules (no ROS): ``current_field`` (Lamb-Oseen vortices, wind-driven,
uniform and tidal currents, presets), ``seawater`` (TEOS-10 density of a
stratified water column), ``silent_zones``, ``geometry`` (the domain),
``comms`` (the acoustic link model: range, silent zones, loss), ``scenario``
(validated YAML scenarios and their schema) and ``scenario_cli``. No ROS layer here: the
nodes' shared ROS code is the ``glider_ros`` package. See
docs/ocean_env.md.
"""
