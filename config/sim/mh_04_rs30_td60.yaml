# Rolling shutter in the machine hall: EuRoC MH_04_difficult (up to 3.7 m/s),
# hall sized to the flight (about 20 x 14 x 7 m), more and larger obstacles,
# 30 ms readout, +60 ms offset.
description: "MH_04-like, rolling shutter tr 30 ms, td +60 ms"
trajectory:
  type: euroc
  sequence: MH_04_difficult
  start: 15.0
  duration: 60.0
scene:
  min_size: [16.0, 12.0, 7.0]
  margin: 2.5
  boxes: 18
  pillars: 6
  texture_tile_m: 2.5
camera:
  shutter: rolling
  readout_time: 0.030
  exposure_variation: 0.15
  exposure_period: 6.0
td:
  profile: constant
  value: 0.060
