#!/usr/bin/env bash
# Sets td_vio up and runs its main job on the default dataset shipped in
# test/data (real EuRoC V1_01_easy IMU and ground truth), printing the result.
# Until the estimator exists, the main job is the IMU core replay: it says so.
#
#   bash scripts/run_default.sh [output folder, default ./output/default]
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
OUT="${1:-$REPO/output/default}"

bash "$REPO/scripts/setup.sh"
mkdir -p "$OUT"
"$REPO/.ws/devel/lib/td_vio/td_vio_imu_replay" \
  --config "$REPO/config/euroc/euroc_config.yaml" \
  --imu "$REPO/test/data/euroc_v1_01/imu0.csv" \
  --gt "$REPO/test/data/euroc_v1_01/state_groundtruth.csv" \
  --out "$OUT"
