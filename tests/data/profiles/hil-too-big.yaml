# The HIL tests' profile whose capacities do not fit the device's arena (NO_MEMORY).
format: rangeslam-profile/1
sensor: sim_lidar
params:
  capacity.max_nodes: 900000
