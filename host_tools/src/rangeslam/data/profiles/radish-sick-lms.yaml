# The public Radish logs (SICK LMS, 180 degrees, scans about 1 m and 20 degrees apart, up to 1.8 m
# and 80 degrees) with simulated drifting wheel odometry (per step a few per cent of the motion).
# The local search looks +-0.6 m / +-40 degrees on a smooth likelihood field of the last 10 scans
# with a mild motion penalty, and the refinement is not pulled toward the odometry prediction: the
# steps are long, so a prediction error is worth less than the scan's own evidence. The odometry
# edges of the pose graph are weaker in rotation than the defaults (sigma 2.9 degrees instead of 1.3).
# The final sweep matches every node the loop-closure sampler skipped once the whole trajectory is
# known. The RBPF front-end's maps must span these buildings (seattle reaches 50 m from its start),
# and its particles must keep apart over loops of up to 170 m of corridor (aces): at GMapping's 30
# particles every particle descends from one over the first two thirds of aces, at 100 with a
# flatter likelihood they stay apart to the start (docs/frontends.md). Their shared map tiles
# need a larger pool (peak use 10.5 full maps on aces).
sensor: sick-lms-radish
parameters:
  ceres_scan_matcher.translation_anchor: 0
  real_time_correlative_scan_matcher.recent_scans: 10
  real_time_correlative_scan_matcher.linear_search_window: 0.6
  real_time_correlative_scan_matcher.angular_search_window: 0.7
  real_time_correlative_scan_matcher.translation_delta_cost_weight: 1
  real_time_correlative_scan_matcher.rotation_delta_cost_weight: 1
  optimization_problem.odometry_rotation_weight: 400
  constraint_builder.chain_half_length: 15
  constraint_builder.final_sweep: 1
  rbpf.map_size: 2400
  rbpf.particles: 100
  rbpf.lsigma: 0.2
  rbpf.map_pool: 16
