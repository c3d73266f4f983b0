# The HIL tests' good profile: coarse cells and a short range, so the map after the switch shows it.
format: rangeslam-profile/1
sensor: sim_lidar
params:
  submaps.resolution: 0.1
  max_range: 3.0
