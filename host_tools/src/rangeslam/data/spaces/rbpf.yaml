# The GMapping-style particle filter: particle count, the four odometry error terms of the motion
# model, the update thresholds, selective resampling, and the scan matcher's sigmas, likelihood
# gain and step. Memory grows with rbpf.particles (a tile table and a node list each) and with
# the shared tile pool, rbpf.map_pool (see rbpf.c), so the upper bound is a budget as much as a
# search range. rbpf.delta, rbpf.map_size, rbpf.map_pool and rbpf.trajectory stay fixed.
name: rbpf
fixed:
  algorithm: 2
parameters:
  - {name: rbpf.particles, low: 5, high: 60, type: int, log: true}
  - {name: rbpf.srr, low: 0.01, high: 0.5, type: real, log: true}
  - {name: rbpf.srt, low: 0.01, high: 0.5, type: real, log: true}
  - {name: rbpf.str, low: 0.01, high: 0.5, type: real, log: true}
  - {name: rbpf.stt, low: 0.01, high: 0.5, type: real, log: true}
  - {name: rbpf.linearUpdate, low: 0.1, high: 2.0, type: real, log: true}
  - {name: rbpf.angularUpdate, low: 0.1, high: 1.0, type: real, log: true}
  - {name: rbpf.resampleThreshold, low: 0.2, high: 0.9, type: real}
  - {name: rbpf.sigma, low: 0.01, high: 0.2, type: real, log: true}
  - {name: rbpf.lsigma, low: 0.02, high: 0.5, type: real, log: true}
  - {name: rbpf.ogain, low: 0.5, high: 20.0, type: real, log: true}
  - {name: rbpf.kernelSize, low: 0, high: 3, type: int}
  - {name: rbpf.lstep, low: 0.01, high: 0.2, type: real, log: true}
