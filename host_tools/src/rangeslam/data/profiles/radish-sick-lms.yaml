# The public Radish logs (SICK LMS, 180 degrees, scans about 1 m and 20 degrees apart) with their
# simulated wheel odometry, which is off by up to 0.4 m and 17 degrees per scan (one scan of seattle by
# 82 degrees). The refinement then must not be pulled toward the odometry prediction.
sensor: sick-lms-radish
parameters:
  ceres_scan_matcher.translation_anchor: 0
