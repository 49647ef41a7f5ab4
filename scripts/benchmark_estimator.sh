#!/usr/bin/env bash
# The estimator's experiments on the simulator bench: 60 s flights rendered
# from images with constant, varying and rolling-shutter offsets, each run with
# a per-frame td, a single td and td estimation off. Prints one table.
#
#   bash scripts/benchmark_estimator.sh [work folder, default ./output/bench]
#   TD_VIO_BENCH_SCENARIOS="v1_01_gs_td0 v1_01_gs_tdp060" TD_VIO_BENCH_MODES=per-frame  (subsets)
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
WORK="${1:-$REPO/output/bench}"
RUN="${TD_VIO_RUN:-$REPO/.ws/devel/lib/td_vio/td_vio_run}"  # e.g. another workspace's build
SCENARIOS="${TD_VIO_BENCH_SCENARIOS:-v1_01_gs_td0 v1_01_gs_tdp030 v1_01_gs_tdp060 v1_01_gs_tdp090 v1_01_gs_tdp120 v1_01_gs_tdm060 v1_01_gs_td_sin40 v1_03_gs_td60 v1_03_rs30_td60}"
mkdir -p "$WORK"
printf "%-22s %-10s %10s %12s %10s %12s\n" scenario td-mode "ATE [m]" "final td[ms]" "resets" "solve p50"
for s in $SCENARIOS; do
  dir="$WORK/$s"
  if [ ! -f "$dir/sim.bag" ]; then
    /usr/bin/python3 "$REPO/scripts/td_vio_simulate" --scenario "$REPO/config/sim/$s.yaml" --seed 0 --out "$dir" --quiet > "$dir.render.log" 2>&1
  fi
  for mode in ${TD_VIO_BENCH_MODES:-per-frame single off}; do
    log="$WORK/$s.$mode.log"
    "$RUN" --config "$dir/vins_config.yaml" --bag "$dir/sim.bag" --out "$WORK/$s.$mode" \
      --gt "$dir/mav0/state_groundtruth_estimate0/data.csv" --td-mode "$mode" > "$log" 2>/dev/null || true
    ate=$(sed -n 's/.*ATE (SE(3)-aligned, [0-9]* poses): \([0-9.e+-]*\) m.*/\1/p' "$log")
    td=$(sed -n 's/.*final td \([0-9.e+-]*\) ms.*/\1/p' "$log")
    resets=$(sed -n 's/.* estimated, \([0-9]*\) resets.*/\1/p' "$log")
    solve=$(sed -n 's/.*solve p50 \([0-9.]*\) ms.*/\1/p' "$log")
    printf "%-22s %-10s %10s %12s %10s %12s\n" "$s" "$mode" "${ate:-fail}" "${td:--}" "${resets:--}" "${solve:--}"
  done
done
