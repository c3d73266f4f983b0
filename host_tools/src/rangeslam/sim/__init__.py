"""The simulator: worlds (map_server maps, procedural floor plans), a trajectory planner, LiDAR and iToF
sensor models, wheel odometry, and the writer of CARMEN logs with ground truth."""
