#!/usr/bin/env python3
"""Copies a bag with a burst of wrong IMU data: from `start` s after the first
message, for `duration` s, every /imu0 reading gets `acc` m/s^2 on x and
`gyr` rad/s on z (a loose IMU connector, a saturated sensor).

    make_fault_bag.py <in.bag> <out.bag> [--start 10] [--duration 0.5] [--acc 30] [--gyr 3]"""
import argparse

import rosbag


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--topic", default="/imu0")
    ap.add_argument("--start", type=float, default=10.0)
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--acc", type=float, default=30.0)
    ap.add_argument("--gyr", type=float, default=3.0)
    a = ap.parse_args()
    first = None
    changed = 0
    with rosbag.Bag(a.src) as bag, rosbag.Bag(a.dst + ".tmp", "w") as out:
        for topic, msg, t in bag.read_messages():
            if first is None:
                first = t.to_sec()
            if topic == a.topic and a.start <= t.to_sec() - first < a.start + a.duration:
                msg.linear_acceleration.x += a.acc
                msg.angular_velocity.z += a.gyr
                changed += 1
            out.write(topic, msg, t)
    if changed == 0:
        raise SystemExit("%s: no %s readings in the burst window" % (a.src, a.topic))
    import os
    os.replace(a.dst + ".tmp", a.dst)
    print("%s: %d IMU readings corrupted from %.1f s for %.1f s" % (a.dst, changed, a.start, a.duration))


if __name__ == "__main__":
    main()
