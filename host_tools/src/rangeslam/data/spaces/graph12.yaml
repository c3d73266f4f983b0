# The paper's five plus the local matcher (correlative search windows and odometry costs,
# Gauss-Newton refinement weights) and the motion filter: twelve parameters of the graph front-end.
name: graph12
fixed:
  algorithm: 0
parameters:
  - {name: constraint_builder.min_score, low: 0.5, high: 0.99, type: real}
  - {name: optimize_every_n_nodes, low: 50, high: 2000, type: int, log: true}
  - {name: max_range, low: 1.0, high: 15.0, type: real}
  - {name: min_range, low: 0.01, high: 0.1, type: real}
  - {name: submaps.num_range_data, low: 50, high: 400, type: int}
  - {name: real_time_correlative_scan_matcher.linear_search_window, low: 0.05, high: 0.5, type: real}
  - {name: real_time_correlative_scan_matcher.angular_search_window, low: 0.02, high: 0.5, type: real, log: true}
  - {name: real_time_correlative_scan_matcher.translation_delta_cost_weight, low: 0.01, high: 100.0, type: real, log: true}
  - {name: real_time_correlative_scan_matcher.rotation_delta_cost_weight, low: 0.01, high: 100.0, type: real, log: true}
  - {name: ceres_scan_matcher.translation_weight, low: 0.1, high: 100.0, type: real, log: true}
  - {name: ceres_scan_matcher.rotation_weight, low: 0.1, high: 400.0, type: real, log: true}
  - {name: motion_filter.max_distance_meters, low: 0.05, high: 0.5, type: real}
