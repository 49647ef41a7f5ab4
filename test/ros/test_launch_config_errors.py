"""euroc.launch with a broken VINS-Mono YAML stops with a message naming the
file and the key (or the missing file) instead of running without a pose.
The required manager takes the launch down (roslaunch itself exits 0 then,
as it does whenever a required process ends; td_vio_run exits 1)."""
import os
import socket
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SETUP = os.path.join(REPO, ".ws", "devel", "setup.bash")
EUROC = os.path.join(REPO, "config", "euroc", "euroc_config.yaml")


def free_port():
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def launch(config, timeout=60, use_nodelets=True):
    assert os.path.exists(SETUP), "build td_vio first (scripts/setup.sh): " + SETUP
    port = free_port()
    cmd = ("source %s && export ROS_MASTER_URI=http://localhost:%d && "
           "exec roslaunch -p %d td_vio euroc.launch config_path:=%s use_nodelets:=%s"
           % (SETUP, port, port, config, "true" if use_nodelets else "false"))
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    # Ends by itself when the required manager stops; the timeout catches a launch that runs on.
    return subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=timeout, env=env)


@pytest.mark.parametrize("key", ["image_topic", "imu_topic", "extrinsicRotation", "acc_n"])
def test_missing_required_key_is_named(tmp_path, key):
    bad = tmp_path / ("without_%s.yaml" % key)
    lines = open(EUROC).read().splitlines(True)
    kept = []
    skipping = False
    for line in lines:
        # A matrix key spans the lines up to its data row.
        if line.startswith(key + ":"):
            skipping = "!!opencv-matrix" in line
            continue
        if skipping:
            if line.startswith(" ") or line.startswith("\t"):
                continue
            skipping = False
        kept.append(line)
    bad.write_text("".join(kept))
    r = launch(str(bad))
    out = r.stdout + r.stderr
    assert "missing required key '%s'" % key in out, out[-3000:]
    assert str(bad) in out
    assert "REQUIRED process" in out  # the launch stopped, not just one nodelet


def test_plain_nodes_stop_on_a_missing_key(tmp_path):
    # use_nodelets:=false: the node that cannot start is required too.
    bad = tmp_path / "without_imu_topic.yaml"
    bad.write_text("".join(l for l in open(EUROC).read().splitlines(True) if not l.startswith("imu_topic:")))
    r = launch(str(bad), use_nodelets=False)
    out = r.stdout + r.stderr
    assert "missing required key 'imu_topic'" in out, out[-3000:]
    assert str(bad) in out
    assert "REQUIRED process" in out


def test_missing_config_file_is_named(tmp_path):
    missing = tmp_path / "no_such.yaml"
    r = launch(str(missing))
    out = r.stdout + r.stderr
    assert str(missing) in out, out[-3000:]
    assert "REQUIRED process" in out


def replaced(tmp_path, name, key, value):
    """The EuRoC YAML with `key: value` instead of its own line for key."""
    bad = tmp_path / name
    lines = [("%s: %s\n" % (key, value)) if line.startswith(key + ":") else line
             for line in open(EUROC).read().splitlines(True)]
    bad.write_text("".join(lines))
    return bad


@pytest.mark.parametrize("key,value,expected", [
    ("image_width", "wide", "image_width"),
    ("acc_n", "[0.08]", "acc_n"),
    ("max_cnt", "many", "max_cnt"),
])
def test_wrong_type_is_named(tmp_path, key, value, expected):
    bad = replaced(tmp_path, "wrong_%s.yaml" % key, key, value)
    r = launch(str(bad))
    out = r.stdout + r.stderr
    assert "'%s'" % expected in out, out[-3000:]
    assert str(bad) in out
    assert "REQUIRED process" in out


def test_unknown_camera_model_is_named(tmp_path):
    bad = replaced(tmp_path, "unknown_model.yaml", "model_type", "FISHEYE_9000")
    r = launch(str(bad))
    out = r.stdout + r.stderr
    assert "FISHEYE_9000" in out, out[-3000:]
    assert "model_type" in out
    assert str(bad) in out
    assert "REQUIRED process" in out
