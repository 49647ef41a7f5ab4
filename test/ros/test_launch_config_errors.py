"""euroc.launch with a broken VINS-Mono YAML stops with a message naming the
file and the key (or the missing file) instead of running without a pose.
The required manager takes the launch down (roslaunch itself exits 0 then,
as it does whenever a required process ends; td_vio_launch, the roslaunch
wrapper, exits 1, as td_vio_run does)."""
import os
import signal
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


def launch_command(config, use_nodelets=True, wrapper=False, extra=""):
    assert os.path.exists(SETUP), "build td_vio first (scripts/setup.sh): " + SETUP
    port = free_port()
    return ("source %s && export ROS_MASTER_URI=http://localhost:%d && "
            "exec %s -p %d td_vio euroc.launch config_path:=%s use_nodelets:=%s %s"
            % (SETUP, port, "td_vio_launch" if wrapper else "roslaunch", port, config,
               "true" if use_nodelets else "false", extra))


def launch(config, timeout=60, use_nodelets=True, wrapper=False):
    cmd = launch_command(config, use_nodelets, wrapper)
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


def test_wrapper_exits_1_when_a_required_node_dies(tmp_path):
    bad = tmp_path / "without_imu_topic.yaml"
    bad.write_text("".join(l for l in open(EUROC).read().splitlines(True) if not l.startswith("imu_topic:")))
    r = launch(str(bad), wrapper=True)
    assert r.returncode == 1, (r.returncode, (r.stdout + r.stderr)[-3000:])
    assert "missing required key 'imu_topic'" in r.stdout
    assert "td_vio_launch: REQUIRED process [" in r.stderr


def test_wrapper_exits_0_when_interrupted(tmp_path):
    # A launch that runs (waiting for data) and is stopped by Ctrl-C.
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    cmd = launch_command(EUROC, wrapper=True, extra="output_path:=%s" % tmp_path)
    p = subprocess.Popen(["bash", "-c", cmd], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, env=env)
    seen = []
    for line in p.stdout:
        seen.append(line)
        if "estimator on" in line:  # the estimator nodelet is up
            break
    assert any("estimator on" in l for l in seen), "".join(seen)[-3000:]
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 0, (p.returncode, out[-3000:])
    assert "REQUIRED process" not in out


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
