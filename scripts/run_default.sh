#!/usr/bin/env bash
# Sets td_vio up and runs its main job on the default dataset: a 20 s EuRoC
# V1_01-like flight rendered by td_vio's simulator with a +60 ms camera-IMU
# time offset (generated on first use into output/default/), processed from
# images by the offline runner (tracker, initialiser, estimator), and compared
# with ground truth.
#
#   bash scripts/run_default.sh [output folder, default ./output/default]
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
OUT="${1:-$REPO/output/default}"
SIM="$OUT/sim_ci_v1_01_gs_tdp060"

bash "$REPO/scripts/setup.sh"
mkdir -p "$OUT"
if [ ! -f "$SIM/sim.bag" ]; then
  echo "td_vio: rendering the default dataset (20 s, +60 ms offset) into $SIM"
  /usr/bin/python3 "$REPO/scripts/td_vio_simulate" --scenario "$REPO/config/sim/ci_v1_01_gs_tdp060.yaml" \
    --seed 0 --out "$SIM" --quiet
fi
echo "td_vio: running tracker, initialiser and estimator on $SIM/sim.bag (ground truth only for the ATE)"
"$REPO/.ws/devel/lib/td_vio/td_vio_run" --config "$SIM/vins_config.yaml" --bag "$SIM/sim.bag" \
  --out "$OUT/result" --gt "$SIM/mav0/state_groundtruth_estimate0/data.csv"
