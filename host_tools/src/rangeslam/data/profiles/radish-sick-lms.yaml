# The public Radish logs (SICK LMS, 180 degrees, scans about 1 m and 20 degrees apart) with their
# simulated wheel odometry, which is off by up to 0.4 m and 17 degrees per scan (one scan of seattle by
# 82 degrees, several of aces and csail by 40). So: the local search looks +-0.6 m / +-40 degrees on a
# smooth likelihood field of the last 10 scans without a rotation penalty, the refinement is not pulled
# toward the odometry prediction, and the odometry edges of the pose graph are weak (sigma 0.2 m and
# 8.6 degrees instead of 0.1 m / 1.3), so they cannot drag the trajectory toward the drift. The final
# sweep matches every node the loop-closure sampler skipped once the whole trajectory is known.
sensor: sick-lms-radish
parameters:
  ceres_scan_matcher.translation_anchor: 0
  real_time_correlative_scan_matcher.recent_scans: 10
  real_time_correlative_scan_matcher.linear_search_window: 0.6
  real_time_correlative_scan_matcher.angular_search_window: 0.7
  real_time_correlative_scan_matcher.translation_delta_cost_weight: 1
  real_time_correlative_scan_matcher.rotation_delta_cost_weight: 0
  optimization_problem.odometry_translation_weight: 25
  optimization_problem.odometry_rotation_weight: 44
  constraint_builder.chain_half_length: 15
  constraint_builder.final_sweep: 1
