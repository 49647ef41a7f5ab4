# Real EuRoC V1_03_difficult flight (Vicon room) with its RECORDED 200 Hz ADIS16448 IMU
# (real vibration, noise and bias drift) and its real cam0 image times;
# images rendered along the ground truth. 60 s from about 1.5 s before
# take-off; constant offset td = 0.060 s (recorded image stamp = true
# capture time - td).
description: "V1_03_difficult real IMU, EuRoC cam0 global shutter, td +60 ms"
trajectory:
  type: euroc
  sequence: V1_03_difficult
  start: 3.3
  duration: 60.0
camera:
  shutter: global
imu:
  source: recorded
td:
  profile: constant
  value: 0.060
