# Phone-like hand-held motion (synthetic): 1.2 m/s and 1.5 rad/s RMS, 30 ms
# rolling-shutter readout, 8 ms motion blur, auto-exposure changes, +60 ms offset.
description: "synthetic phone motion, rolling shutter tr 30 ms, motion blur, td +60 ms"
trajectory:
  type: synthetic
  duration: 60.0
  speed: 1.2
  rotation_rate: 1.5
  center: [0.0, 0.0, 1.4]
  extent: [2.0, 2.0, 0.5]
camera:
  shutter: rolling
  readout_time: 0.030
  motion_blur_time: 0.008
  motion_blur_samples: 3
  exposure_variation: 0.2
  exposure_period: 5.0
td:
  profile: constant
  value: 0.060
