# Initialiser tests: 8 s of EuRoC V1_03_difficult from 34.2 s, global shutter,
# td -120 ms, rendered with seed 79: a clip of the success table where the
# first attempt's offset search is inconclusive and the window aligned at the
# YAML's td (0) fits the images nowhere (BENCHMARKS.md, "Success table").
description: "initialiser: V1_03 in flight at -120 ms, an inconclusive first search"
trajectory: {type: euroc, sequence: V1_03_difficult, start: 34.2, duration: 8.0}
camera: {shutter: global}
td: {profile: constant, value: -0.12}
