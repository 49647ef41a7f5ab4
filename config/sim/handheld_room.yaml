# Hand-held RealSense-like recording in a plain room: a person walks at
# 0.3-0.65 m/s between points of a 3.6 x 2.8 m floor area, pans slowly, pauses
# (1-3 s) and starts standing still for 1-2 s; body 1.2-1.6 m above the floor.
# Painted walls and ceiling with posters and boxes (about 1.7 m or more away): sparse texture
# (a VINS-Mono-like tracker keeps 30-80 features tracked over 5 frames or more
# on 40-90 % of the frames, depending on the seed, and none on bare walls).
# Consumer sensors: 640x360 gray global-shutter pinhole at 20 Hz with frame
# intervals of 40-60 ms, consumer IMU noise and turn-on biases, 1 % of the IMU
# readings written twice into the bag and a few neighbours swapped, constant
# offset td = +35 ms (recorded image stamp = true capture time - td).
description: "hand-held 640x360 pinhole, consumer IMU, plain room, 20 Hz irregular, td +35 ms"
trajectory:
  type: handheld
  duration: 30.0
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
  value: 0.035
vins:
  max_cnt: 150
  td: 0.0
  estimate_td: 1
