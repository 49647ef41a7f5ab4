# Real EuRoC MH_03_medium flight (machine hall) with its RECORDED 200 Hz ADIS16448 IMU
# (real vibration, noise and bias drift) and its real cam0 image times;
# images rendered along the ground truth. 60 s from about 1.5 s before
# take-off; constant offset td = 0.000 s (recorded image stamp = true
# capture time - td).
description: "MH_03_medium real IMU, EuRoC cam0 global shutter, td 0"
trajectory:
  type: euroc
  sequence: MH_03_medium
  start: 15.1
  duration: 60.0
scene:
  min_size: [16.0, 12.0, 7.0]
  margin: 2.5
  boxes: 18
  pillars: 6
  texture_tile_m: 2.5
camera:
  shutter: global
imu:
  source: recorded
td:
  profile: constant
  value: 0.000
