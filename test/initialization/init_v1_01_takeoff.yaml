# Initialiser tests: EuRoC V1_01_easy from 2 s, standing still until take-off
# (about 5 s into the sequence), then flying; global shutter, td 0.
description: "initialiser: V1_01 standstill then take-off, global shutter, td 0"
trajectory:
  type: euroc
  sequence: V1_01_easy
  start: 2.0
  duration: 6.0
camera:
  shutter: global
td:
  profile: constant
  value: 0.0
