# Initialiser tests: 5 s of EuRoC V1_02_medium in flight, global shutter, td 0.
# Other offsets are made by relabelling the image stamps (stamp = true time - td).
description: "initialiser: V1_02 in flight, global shutter, td 0"
trajectory:
  type: euroc
  sequence: V1_02_medium
  start: 10.0
  duration: 5.0
camera:
  shutter: global
td:
  profile: constant
  value: 0.0
