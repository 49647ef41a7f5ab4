# Rolling-shutter phone case: 30 ms readout, +60 ms offset, on EuRoC V1_03's
# fast flight (up to 2 m/s and 2 rad/s).
description: V1_03-like rolling shutter (tr 30 ms) with a constant +60 ms time offset
trajectory:
  type: euroc
  sequence: V1_03_difficult
  start: 5.0
  duration: 60.0
camera:
  shutter: rolling
  readout_time: 0.030
td:
  profile: constant
  value: 0.060
