# Real EuRoC MH_04_difficult flight (machine hall) with its RECORDED 200 Hz ADIS16448 IMU
# (real vibration, noise and bias drift) and its real cam0 image times;
# images rendered along the ground truth. 60 s from about 1.5 s before
# take-off; constant offset td = 0.060 s (recorded image stamp = true
# capture time - td).
description: "MH_04_difficult real IMU, EuRoC cam0 global shutter, td +60 ms"
trajectory:
  type: euroc
  sequence: MH_04_difficult
  start: 17.3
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
  value: 0.060
