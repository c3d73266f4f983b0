# A hand-made starting profile for an 80-degree iToF camera at 10 Hz (narrow view, small steps
# between frames, phase-wrap ghosts beyond ~7.5 m at 20 MHz). tune-profile improves on it.
sensor: itof-80deg
parameters:
  min_range: 0.1
  max_range: 6.0
  # No filter.min_amplitude: an amplitude is in each camera's own units (raw counts here, real
  # remissions in another logger's files), so a fixed threshold drops every beam of the next
  # sensor. Leave-one-log-out over four iToF logs from two simulators chose no threshold (held-out
  # ATE 0.066-0.161 m; a threshold of 20 counts failed both logs of the other simulator).
  # Set one in your log's units (rangeslam log-info LOG) or tune it (low: 0, high: data).
  filter.flying_pixel_max_jump: 0.15
  real_time_correlative_scan_matcher:
    linear_search_window: 0.1
    angular_search_window: 0.15
    translation_delta_cost_weight: 10.0
    rotation_delta_cost_weight: 2.0
  ceres_scan_matcher.translation_weight: 10.0
