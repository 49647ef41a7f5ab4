# Random-walk offset around +50 ms (2 ms/sqrt(s)), V1_01-like global shutter.
description: "V1_01-like, global shutter, td random walk from 50 ms"
trajectory:
  type: euroc
  sequence: V1_01_easy
  start: 1.0
  duration: 60.0
td:
  profile: random_walk
  value: 0.050
  sigma: 0.002
