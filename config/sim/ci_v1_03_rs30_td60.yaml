# Rolling-shutter phone case on a fast flight: EuRoC V1_03_difficult (up to
# 2 m/s and 2 rad/s), 30 ms readout (row r at t0 + r * 30 ms / 480), constant
# +60 ms offset, some exposure changes.
description: "CI: 20 s V1_03-like, rolling shutter tr 30 ms, td +60 ms"
trajectory:
  type: euroc
  sequence: V1_03_difficult
  start: 5.0
  duration: 20.0
camera:
  shutter: rolling
  readout_time: 0.030
  exposure_variation: 0.15
  exposure_period: 7.0
td:
  profile: constant
  value: 0.060
