"""td_vio_run as the pipeline tests call it: the repository's build on one
bag, its summary.json, and a failure that shows the run's output."""
import json
import subprocess
from pathlib import Path

import pytest

from td_vio_eval.runner import find_runner

RUNNER = Path(find_runner())


def run_td_vio(config, bag, out, gt, *extra, timeout=600):
    """td_vio_run --config config --bag bag --out out --gt gt [extra...]:
    (summary.json as a dict, the finished process)."""
    if not RUNNER.exists():
        pytest.fail("td_vio_run not built (%s): run scripts/setup.sh first" % RUNNER)
    p = subprocess.run([str(RUNNER), "--config", str(config), "--bag", str(bag), "--out", str(out), "--gt", str(gt)]
                       + [str(e) for e in extra], capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, p.stdout + p.stderr
    return json.loads((Path(out) / "summary.json").read_text()), p
