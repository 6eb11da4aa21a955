# Variant of default.yaml with the 'extreme' current preset: the paper's Section 5 setting (Lu et al. 2026), made coherent.
# Reasoning and timeline: docs/reproduction.md, "Ocean environment and scenarios (issue 3)".
# Every field: docs/ocean_env.md. Units are in the key names.
name: paper_section5_extreme
seed: 20260101
description: >-
  Same geometry as default.yaml; current: a random realisation of the 'extreme' preset drawn
  from the seed (docs/ocean_env.md, "Presets"). The timeline differs from default.yaml.
mission:
  duration_s: 90000.0      # 25 h
  dt_s: 10.0
  start_time_s: 0.0
domain: {x_min_m: -3500.0, x_max_m: 10000.0, y_min_m: -2000.0, y_max_m: 2000.0}
formation:
  glider_count: 5
  shape: v
  along_track_spacing_m: 400.0
  cross_track_spacing_m: 400.0
  leader_index: 0
track:
  start_x_m: -2500.0
  start_y_m: 0.0
  heading_rad: 0.0         # due east
silent_zones:
  - {name: paper_zone, x_min_m: -500.0, x_max_m: 500.0}
current:
  preset: extreme
glider:
  nominal_speed_mps: 0.35
  dive_depth_m: 1000.0
  surface_depth_m: 5.0
  battery_capacity_kj: 10800.0
  initial_battery_fraction: 1.0
controller:
  type: enhanced_dmpc
