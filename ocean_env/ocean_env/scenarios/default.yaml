# Default scenario: the paper's Section 5 setting (Lu et al. 2026), made coherent.
# Reasoning and timeline: docs/reproduction.md, "Ocean environment and scenarios (issue 3)".
# Every field: docs/ocean_env.md. Units are in the key names.
name: paper_section5
seed: 20260101
description: >-
  Five gliders in a V cross the silent zone x in [-500, 500] m heading east against a
  0.17 m/s westward background current, through four Lamb-Oseen vortices placed on the
  track around the zone, with a wind-driven surface current and an M2 tide.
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
comms:                     # the inter-glider channel (ocean_env.comms); these are the defaults
  range_limit_m: 8000.0    # farther apart (horizontally): dropped, REASON_RANGE
  loss_probability: 0.0    # independent random loss per message, REASON_RANDOM_LOSS
  silent_zone_blocks: true # a glider inside a silent zone neither sends nor receives
  seed_offset: 1           # loss draws seeded from (seed, seed_offset), apart from the current's
current:
  uniform: {east_mps: -0.17, north_mps: 0.0}
  wind:
    surface_speed_mps: 0.08
    direction_rad: 3.0     # towards the west, slightly north
    ekman_depth_m: 50.0
    hemisphere: north
    modulation_fraction: 0.2
    modulation_period_s: 86400.0
    modulation_phase_rad: 0.0
  tides:
    - {amplitude_mps: 0.04, direction_rad: 0.5, period_s: 44714.16432, phase_rad: 0.0}
  vortices:
    # Before the zone: clockwise, peak 0.12 m/s at 785 m from the centre.
    - {center_x_m: -2000.0, center_y_m: 300.0, circulation_m2_per_s: -827.0, core_radius_m: 700.0,
       depth_scale_m: 1500.0}
    # In the zone: counter-clockwise, peak 0.12 m/s, grows x1.31 over 25 h.
    - {center_x_m: 0.0, center_y_m: -200.0, circulation_m2_per_s: 945.0, core_radius_m: 800.0,
       growth_rate_per_s: 3.0e-6, depth_scale_m: 1500.0}
    # After the exit: clockwise, peak 0.096 m/s, decays, drifts west at 2 cm/s.
    - {center_x_m: 1800.0, center_y_m: 200.0, circulation_m2_per_s: -662.0, core_radius_m: 700.0,
       drift_east_mps: -0.02, growth_rate_per_s: -4.0e-6, depth_scale_m: 1500.0}
    # Reconfiguration leg: counter-clockwise, peak 0.08 m/s, wide.
    - {center_x_m: 6000.0, center_y_m: -300.0, circulation_m2_per_s: 945.0, core_radius_m: 1200.0,
       depth_scale_m: 1500.0}
glider:
  nominal_speed_mps: 0.35
  dive_depth_m: 1000.0
  surface_depth_m: 5.0
  battery_capacity_kj: 10800.0
  initial_battery_fraction: 1.0
controller:
  type: enhanced_dmpc
