"""td_vio_run for the benchmarks and tests: where the binary is, and its summary.json."""
import json
import os
import shutil

REPO = os.path.realpath(os.path.join(os.path.dirname(__file__), "..", ".."))
ENV = "TD_VIO_RUNNER"
# The repository's own catkin workspace, which scripts/setup.sh builds.
DEVEL_RUNNER = os.path.join(REPO, ".ws", "devel", "lib", "td_vio", "td_vio_run")


def is_runner(path):
    return os.path.isfile(path) and os.access(path, os.X_OK)


def find_runner():
    """td_vio_run: $TD_VIO_RUNNER when set, else the repository's devel space (.ws), else the
    workspaces on CMAKE_PREFIX_PATH (as catkin_find searches them), else PATH. When none has it:
    the devel space's path, so that the error names what scripts/setup.sh builds."""
    if os.environ.get(ENV):
        return os.environ[ENV]
    if is_runner(DEVEL_RUNNER):
        return DEVEL_RUNNER
    try:
        from catkin.find_in_workspaces import find_in_workspaces
        found = find_in_workspaces(["libexec"], project="td_vio", path="td_vio_run")
    except Exception:  # no catkin module, or no workspace: not an error here
        found = []
    for path in found + [shutil.which("td_vio_run") or ""]:
        if path and is_runner(path):
            return path
    return DEVEL_RUNNER


def missing_runner_message(path):
    return (f"td_vio_run not found at {path}: build td_vio's td_vio_run (scripts/setup.sh builds it into "
            f".ws/devel), or give one with --runner or {ENV}")


def read_summary(run_dir):
    """td_vio_run's summary.json in its --out folder as a dict; None when there is none (a run
    that failed early, or a build older than summary.json)."""
    path = os.path.join(run_dir, "summary.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)
