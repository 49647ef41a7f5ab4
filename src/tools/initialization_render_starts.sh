#!/usr/bin/env bash
# Renders the start times of the initialiser's success table and runs
# td_vio_initialization_table on them: 5 starts spread over each of 8 EuRoC
# trajectories (from 20 s after the start to 20 s before the end), 8 s each
# (the initialiser may wait for enough motion).
#
# Default: global shutter at td 0 only; the table relabels the image stamps for
# the other offsets (the same images and IMU in every column).
# --independent: every offset of the table (0, +60, +120, -120, +180 ms) is its
# own render with its own simulator seed, plus rolling-shutter renders (30 ms
# readout) of 2 of the 5 starts per trajectory at every offset; the table then
# replays each folder at its rendered offset (--as-rendered).
#
#   src/tools/initialization_render_starts.sh [--independent] [--jobs N] <out dir> [table binary] [table options]
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
INDEPENDENT=0
JOBS=1
while [ $# -gt 0 ]; do
  case "$1" in
    --independent) INDEPENDENT=1; shift ;;
    --jobs) JOBS="${2:?--jobs needs a number}"; shift 2 ;;
    *) break ;;
  esac
done
OUT="${1:?usage: $0 [--independent] [--jobs N] <out dir> [td_vio_initialization_table] [table options]}"
TABLE="${2:-}"
shift $(( $# < 2 ? $# : 2 ))
export PATH=/usr/bin:/bin:$PATH
mkdir -p "$OUT/scenarios"
# sequence and its ground-truth length [s]
SEQUENCES="V1_01_easy:144.7 V1_02_medium:83.5 V1_03_difficult:104.7 V2_01_easy:112.0
V2_02_medium:115.5 MH_01_easy:181.9 MH_03_medium:131.5 MH_05_difficult:111.1"
if [ "$INDEPENDENT" = 1 ]; then TDS="0.0 0.06 0.12 -0.12 0.18"; else TDS="0.0"; fi
DIRS=()
JOBLIST="$OUT/scenarios/render_jobs.txt"
: > "$JOBLIST"
seed=0
for entry in $SEQUENCES; do
  seq="${entry%%:*}"; len="${entry##*:}"
  for i in 0 1 2 3 4; do
    start=$(python3 -c "print(round(20 + $i * ($len - 48) / 4, 1))")
    shutters="global"
    if [ "$INDEPENDENT" = 1 ] && { [ "$i" = 1 ] || [ "$i" = 3 ]; }; then shutters="global rolling"; fi
    for shutter in $shutters; do
      for td in $TDS; do
        if [ "$INDEPENDENT" = 1 ]; then
          seed=$((seed + 1))
          name="init_${seq}_s${start}_${shutter:0:1}s_td$(python3 -c "print('%+04d' % round($td * 1000))")"
        else
          name="init_${seq}_s${start}"
        fi
        camera="{shutter: global}"
        [ "$shutter" = rolling ] && camera="{shutter: rolling, readout_time: 0.030}"
        yaml="$OUT/scenarios/$name.yaml"
        cat > "$yaml" <<YAML
description: "initialiser success table: $seq from $start s, $shutter shutter, td $td s"
trajectory: {type: euroc, sequence: $seq, start: $start, duration: 8.0}
camera: $camera
td: {profile: constant, value: $td}
YAML
        # info.yaml is written last: a folder without it is an interrupted render.
        if [ ! -f "$OUT/$name/info.yaml" ]; then
          echo "$yaml $seed $OUT/$name" >> "$JOBLIST"
        fi
        DIRS+=("$OUT/$name")
      done
    done
  done
done
# Each render is independent of the others: --jobs of them at a time.
xargs -r -a "$JOBLIST" -P "$JOBS" -L 1 sh -c \
  'python3 "$0/scripts/td_vio_simulate" --scenario "$1" --seed "$2" --out "$3" --no-bag > "$3.render.log" 2>&1 || { echo "render failed: $3.render.log" >&2; exit 255; }' "$REPO"
if [ -n "$TABLE" ]; then
  extra=()
  [ "$INDEPENDENT" = 1 ] && extra+=(--as-rendered)
  "$TABLE" "${extra[@]}" "$@" "${DIRS[@]}"
else
  printf '%s\n' "${DIRS[@]}"
fi
