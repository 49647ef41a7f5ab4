"""td_vio_run with bad input: a missing or broken YAML, a missing bag, a bag
without the configured topics or with the wrong type on them. Each one ends
with exit code 1 and a message that names the file and what is wrong."""
import os
import subprocess

import pytest

from td_vio_eval.runner import find_runner

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RUN = find_runner()
EUROC = os.path.join(REPO, "config", "euroc", "euroc_config.yaml")


def run(config, bag, tmp_path):
    assert os.path.exists(RUN), "build td_vio first (scripts/setup.sh): " + RUN
    return subprocess.run([RUN, "--config", str(config), "--bag", str(bag), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=60)


def write_bag(path, topics):
    """A small bag: {topic: [messages]} written at 1 s steps."""
    import rosbag
    import rospy
    with rosbag.Bag(str(path), "w") as bag:
        for topic, msgs in topics.items():
            for i, m in enumerate(msgs):
                bag.write(topic, m, rospy.Time(1000 + i))


def imu_msgs(n):
    from sensor_msgs.msg import Imu
    out = []
    for i in range(n):
        m = Imu()
        m.header.stamp.secs = 1000 + i
        m.linear_acceleration.z = 9.81
        out.append(m)
    return out


def test_missing_config(tmp_path):
    r = run(tmp_path / "none.yaml", tmp_path / "none.bag", tmp_path)
    assert r.returncode == 1
    assert str(tmp_path / "none.yaml") in r.stderr


def test_missing_key(tmp_path):
    bad = tmp_path / "no_imu_topic.yaml"
    bad.write_text("".join(l for l in open(EUROC) if not l.startswith("imu_topic:")))
    r = run(bad, tmp_path / "none.bag", tmp_path)
    assert r.returncode == 1
    assert "missing required key 'imu_topic'" in r.stderr and str(bad) in r.stderr, r.stderr


@pytest.mark.parametrize("line, message", [
    ("td_anchor_sigma: -0.01", "key 'td_anchor_sigma' must be a finite number >= 0"),
    ("prior_landmarks: -1", "key 'prior_landmarks' must be >= 0"),
    ("onset_td_searches: -1", "key 'onset_td_searches' must be >= 0"),
    ("landmark_copy_min_parallax: -1", "key 'landmark_copy_min_parallax' must be a finite number >= 0"),
    ("landmark_copy_delay: -1", "key 'landmark_copy_delay' must be a finite number >= 0"),
])
def test_negative_estimator_option_is_named(tmp_path, line, message):
    bad = tmp_path / "negative.yaml"
    bad.write_text(open(EUROC).read().rstrip("\n") + "\n" + line + "\n")
    r = run(bad, tmp_path / "none.bag", tmp_path)
    assert r.returncode == 1
    assert message in r.stderr and str(bad) in r.stderr, r.stderr


def test_missing_bag(tmp_path):
    r = run(EUROC, tmp_path / "none.bag", tmp_path)
    assert r.returncode == 1
    assert str(tmp_path / "none.bag") in r.stderr, r.stderr


def test_bag_without_the_configured_topics(tmp_path):
    from std_msgs.msg import String
    bag = tmp_path / "other_topics.bag"
    write_bag(bag, {"/chatter": [String(data="hello")]})
    r = run(EUROC, bag, tmp_path)
    assert r.returncode == 1
    assert "no messages on imu_topic '/imu0'" in r.stderr and str(bag) in r.stderr, r.stderr


def test_bag_with_imu_but_no_images(tmp_path):
    bag = tmp_path / "imu_only.bag"
    write_bag(bag, {"/imu0": imu_msgs(3)})
    r = run(EUROC, bag, tmp_path)
    assert r.returncode == 1
    # Without images the runner looks for an external front end's features.
    assert "no messages on '/feature_tracker/feature'" in r.stderr and str(bag) in r.stderr, r.stderr


def test_wrong_message_type_on_the_imu_topic(tmp_path):
    from sensor_msgs.msg import Image
    bag = tmp_path / "wrong_type.bag"
    write_bag(bag, {"/imu0": [Image()], "/cam0/image_raw": [Image()]})
    r = run(EUROC, bag, tmp_path)
    assert r.returncode == 1
    assert "'/imu0' holds sensor_msgs/Image, expected sensor_msgs/Imu" in r.stderr, r.stderr


def test_help_prints_usage_and_exits_0():
    assert os.path.exists(RUN), "build td_vio first (scripts/setup.sh): " + RUN
    r = subprocess.run([RUN, "--help"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: td_vio_run --config"), r.stdout
    for option in ("--bag", "--out", "--gt", "--init", "--td-mode", "--loop", "--init-error", "--init-after",
                   "summary.json"):
        assert option in r.stdout, option


def test_unknown_argument_is_named(tmp_path):
    r = subprocess.run([RUN, "--config", EUROC, "stray"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert "unexpected argument 'stray'" in r.stderr and "usage:" in r.stderr, r.stderr


@pytest.mark.parametrize("value", ["-1", "soon", "nan"])
def test_bad_init_after_is_named(tmp_path, value):
    r = subprocess.run([RUN, "--config", EUROC, "--bag", str(tmp_path / "none.bag"), "--out", str(tmp_path / "out"),
                        "--init-after", value], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert "--init-after takes a number of seconds >= 0" in r.stderr, r.stderr
