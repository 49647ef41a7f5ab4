# Real EuRoC V1_01_easy flight (Vicon room) with its RECORDED 200 Hz ADIS16448 IMU
# (real vibration, noise and bias drift) and its real cam0 image times;
# images rendered along the ground truth. 60 s from about 1.5 s before
# take-off; constant offset td = 0.000 s (recorded image stamp = true
# capture time - td).
description: "V1_01_easy real IMU, EuRoC cam0 global shutter, td 0"
trajectory:
  type: euroc
  sequence: V1_01_easy
  start: 3.7
  duration: 60.0
camera:
  shutter: global
imu:
  source: recorded
td:
  profile: constant
  value: 0.000
