import os
import subprocess

import pytest

from eval_helpers import REPO, RUNNER, SIM_CASE, SIM_SECONDS
from td_vio_eval import benchmark as tbm


def require_runner():
    if not RUNNER.exists():
        pytest.fail(f"td_vio_run not built ({RUNNER}): run scripts/setup.sh first")


@pytest.fixture(scope="session")
def sim_run(tmp_path_factory):
    """A simulated flight (bag, ASL ground truth, td.csv) and td_vio_run's output on it."""
    require_runner()
    root = tmp_path_factory.mktemp("eval_sim")
    # The seed the benchmark gives this case (sweep seed 0), so that it takes the render as its own.
    seed = tbm.render_seed(SIM_CASE, 0)
    data = root / "cache" / f"{SIM_CASE}_seed{seed}"
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    subprocess.run(["/usr/bin/python3", str(REPO / "scripts" / "td_vio_simulate"), "--scenario",
                    str(REPO / "config" / "sim" / (SIM_CASE + ".yaml")), "--seed", str(seed), "--out", str(data),
                    "--duration", str(SIM_SECONDS), "--quiet"], check=True, env=env)
    out = root / "run"
    gt = data / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    p = subprocess.run([str(RUNNER), "--config", str(data / "vins_config.yaml"), "--bag", str(data / "sim.bag"),
                        "--out", str(out), "--gt", str(gt), "--td-mode", "per-frame"],
                       check=True, capture_output=True, text=True)
    return {"data": data, "cache": root / "cache", "out": out, "gt": gt, "log": p.stdout, "root": root}
