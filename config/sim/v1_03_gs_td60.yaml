# Global-shutter twin of v1_03_rs30_td60: EuRoC V1_03_difficult (up to
# 2 m/s and 2 rad/s), global shutter, constant
# +60 ms offset, some exposure changes.
description: "V1_03-like, global shutter, td +60 ms (twin of v1_03_rs30_td60)"
trajectory:
  type: euroc
  sequence: V1_03_difficult
  start: 5.0
  duration: 60.0
camera:
  shutter: global
  exposure_variation: 0.15
  exposure_period: 7.0
td:
  profile: constant
  value: 0.060
