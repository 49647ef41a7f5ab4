# V1_01-like: EuRoC V1_01_easy flight (starts standing still), EuRoC cam0
# global shutter, constant camera-IMU time offset td = 0.0 s
# (recorded image stamp = true capture time - td).
description: "CI: 20 s V1_01-like, global shutter, td 0"
trajectory:
  type: euroc
  sequence: V1_01_easy
  start: 1.0
  duration: 20.0
camera:
  shutter: global
td:
  profile: constant
  value: 0.0
