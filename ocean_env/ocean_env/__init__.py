"""Ocean environment of the glider formation simulation.

Core modules (no ROS): ``current_field`` (Lamb-Oseen vortices, wind-driven,
uniform and tidal currents, presets), ``seawater`` (TEOS-10 density of a
stratified water column), ``silent_zones``, ``geometry`` (the domain),
``scenario`` (validated YAML scenarios) and ``scenario_cli``. See
docs/ocean_env.md.
"""
