# Varying offset: td = 40 ms +- 25 ms, sinusoid of period 12 s, plus 1 ms
# per-frame jitter, on the V1_01-like global-shutter sequence.
description: "V1_01-like, global shutter, td 40 +- 25 ms sinusoid (12 s) + 1 ms jitter"
trajectory:
  type: euroc
  sequence: V1_01_easy
  start: 1.0
  duration: 60.0
td:
  profile: sinusoid
  mean: 0.040
  amplitude: 0.025
  period: 12.0
  jitter: 0.001
