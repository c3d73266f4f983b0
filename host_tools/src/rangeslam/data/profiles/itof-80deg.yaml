# A hand-made starting profile for an 80-degree iToF camera at 10 Hz (narrow view, small steps
# between frames, phase-wrap ghosts beyond ~7.5 m at 20 MHz). tune-profile improves on it.
sensor: itof-80deg
parameters:
  min_range: 0.1
  max_range: 6.0
  filter.min_amplitude: 20          # ghosts from past the unambiguous range come back darker than this
  filter.flying_pixel_max_jump: 0.15
  real_time_correlative_scan_matcher:
    linear_search_window: 0.1
    angular_search_window: 0.15
    translation_delta_cost_weight: 10.0
    rotation_delta_cost_weight: 2.0
  ceres_scan_matcher.translation_weight: 10.0
