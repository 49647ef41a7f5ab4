#!/usr/bin/env bash
# Renders the 40 start times of the initialiser's success table: 5 starts spread
# over each of 8 EuRoC trajectories (from 20 s after the start to 20 s before
# the end), 8 s each (the initialiser may wait for enough motion), global
# shutter, td 0 (the table relabels the image stamps for the other offsets).
# Then runs td_vio_initialization_table on them.
#
#   src/tools/initialization_render_starts.sh <out dir> [table binary]
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OUT="${1:?usage: $0 <out dir> [td_vio_initialization_table]}"
TABLE="${2:-}"
export PATH=/usr/bin:/bin:$PATH
mkdir -p "$OUT/scenarios"
# sequence and its ground-truth length [s]
SEQUENCES="V1_01_easy:144.7 V1_02_medium:83.5 V1_03_difficult:104.7 V2_01_easy:112.0
V2_02_medium:115.5 MH_01_easy:181.9 MH_03_medium:131.5 MH_05_difficult:111.1"
DIRS=()
for entry in $SEQUENCES; do
  seq="${entry%%:*}"; len="${entry##*:}"
  for i in 0 1 2 3 4; do
    start=$(python3 -c "print(round(20 + $i * ($len - 48) / 4, 1))")
    name="init_${seq}_s${start}"
    yaml="$OUT/scenarios/$name.yaml"
    cat > "$yaml" <<YAML
description: "initialiser success table: $seq from $start s"
trajectory: {type: euroc, sequence: $seq, start: $start, duration: 8.0}
camera: {shutter: global}
td: {profile: constant, value: 0.0}
YAML
    if [ ! -f "$OUT/$name/td.csv" ]; then
      python3 "$REPO/scripts/td_vio_simulate" --scenario "$yaml" --seed 0 --out "$OUT/$name" --no-bag >/dev/null
    fi
    DIRS+=("$OUT/$name")
  done
done
if [ -n "$TABLE" ]; then "$TABLE" "${DIRS[@]}"; else printf '%s\n' "${DIRS[@]}"; fi
