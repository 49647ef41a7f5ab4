# Linear clock drift: td starts at +20 ms and grows by 1 ms per second
# (reaching ~80 ms after 60 s), V1_01-like global shutter.
description: "V1_01-like, global shutter, td 20 ms + 1 ms/s drift"
trajectory:
  type: euroc
  sequence: V1_01_easy
  start: 1.0
  duration: 60.0
td:
  profile: linear
  value: 0.020
  rate: 0.001
