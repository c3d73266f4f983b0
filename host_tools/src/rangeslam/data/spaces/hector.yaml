# The Hector front-end: grid resolution and pyramid depth, the log-odds update factors, the map
# update thresholds, and the range filter. hector.map_size stays fixed (a capacity): at 2048 cells
# the coarsest resolution below still covers 41 m, the finest 205 m.
name: hector
fixed:
  algorithm: 1
parameters:
  - {name: hector.resolution, low: 0.02, high: 0.1, type: real, log: true}
  - {name: hector.map_multi_res_levels, low: 1, high: 4, type: int}
  - {name: hector.update_factor_free, low: 0.2, high: 0.49, type: real}
  - {name: hector.update_factor_occupied, low: 0.55, high: 0.95, type: real}
  - {name: hector.map_update_distance_thresh, low: 0.05, high: 1.0, type: real, log: true}
  - {name: hector.map_update_angle_thresh, low: 0.05, high: 1.5, type: real, log: true}
  - {name: max_range, low: 1.0, high: 15.0, type: real}
  - {name: min_range, low: 0.01, high: 0.1, type: real}
