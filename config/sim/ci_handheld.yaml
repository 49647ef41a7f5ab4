# CI: 20 s of handheld_room with td = -45 ms, like a real RealSense hand-held
# recording: a person walks at 0.3-0.65 m/s through a plain room with pauses
# and slow pans, 640x360 pinhole, consumer IMU, 20 Hz irregular frames, 1 %
# duplicate IMU stamps and a few swapped neighbours in the bag
# (recorded image stamp = true capture time - td).
description: "CI: 20 s hand-held 640x360 pinhole, consumer IMU, plain room, td -45 ms"
trajectory:
  type: handheld
  duration: 20.0
  center: [0.0, 0.0, 1.4]
  walk_area: [1.8, 1.4]
  height: [1.2, 1.6]
scene:
  min_size: [7.0, 6.0, 2.7]
  margin: 1.5
  room_texture: plain
  posters: 30
  boxes: 10
  pillars: 0
  weak_texture_fraction: 0.3
  clearance: 0.6
camera:
  model: pinhole
  width: 640
  height: 360
  fx: 460.0
  fy: 460.0
  cx: 320.0
  cy: 180.0
  # camera to IMU (body), row major: IMU axes as the camera's to within a degree
  T_b_c: [0.999942311259, -0.006352358976, -0.008661506241, -0.030200000000,
          0.006247091272, 0.999906952030, -0.012126876466, 0.007400000000,
          0.008737734578, 0.012072067662, 0.999888952423, 0.016000000000,
          0.0, 0.0, 0.0, 1.0]
  rate_hz: 20.0
  # a RealSense-like sensor indoors: about 3.5 grey levels of noise at mid grey
  read_noise: 2.0
  shot_noise: 0.08
  interval_jitter: 0.010
  shutter: global
imu:
  noise_model: custom
  acc_n: 0.1
  gyr_n: 0.01
  acc_w: 0.001
  gyr_w: 1.0e-4
  bias_gyro: random
  bias_acc: random
  duplicate_fraction: 0.01
  reorder_fraction: 0.001
td:
  profile: constant
  value: -0.045
vins:
  max_cnt: 150
  td: 0.0
  estimate_td: 1
