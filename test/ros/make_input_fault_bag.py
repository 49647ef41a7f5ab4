#!/usr/bin/env python3
"""Copies a simulated bag with the input faults a driver or a user produces,
then appends the first part of the flight again with its old stamps (a
looped bag: both streams jump back in time):

  - IMU starts `--imu-late` s after the first image (images before any IMU)
  - images from 4 to 6 s arrive as rgb8, from 6 to 7 s as bgr8 (converted)
  - 5 images at 7 s arrive as 16UC1 (rejected: encoding)
  - 5 images at 8 s arrive cropped to 640x480 (rejected: size)
  - at 9 s: 10 IMU readings duplicated, 10 with NaN, 10 arrive out of order
  - then the first `--loop` s again, stamps unchanged

    make_input_fault_bag.py <in.bag> <out.bag> [--imu-late 1.0] [--loop 12]"""
import argparse
import copy
import math
import os

import rosbag
import rospy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--imu", default="/imu0")
    ap.add_argument("--image", default="/cam0/image_raw")
    ap.add_argument("--imu-late", type=float, default=1.0)
    ap.add_argument("--loop", type=float, default=12.0)
    a = ap.parse_args()
    with rosbag.Bag(a.src) as bag:
        msgs = list(bag.read_messages(topics=[a.imu, a.image]))
        start, end = bag.get_start_time(), bag.get_end_time()
    count = {"rgb8": 0, "bgr8": 0, "16UC1": 0, "cropped": 0, "dup": 0, "nan": 0, "swap": 0}
    out_msgs = []
    held = None  # an IMU reading that arrives after its successor
    for topic, msg, t in msgs:
        rel = t.to_sec() - start
        if topic == a.imu:
            if rel < a.imu_late:
                continue
            if 9.0 <= rel < 9.5:
                k = count["dup"] + count["nan"] + count["swap"]
                if k % 3 == 0 and count["dup"] < 10:
                    out_msgs.append((topic, msg, t))
                    out_msgs.append((topic, copy.deepcopy(msg), t))
                    count["dup"] += 1
                    continue
                if k % 3 == 1 and count["nan"] < 10:
                    bad = copy.deepcopy(msg)
                    bad.angular_velocity.x = math.nan
                    out_msgs.append((topic, bad, t))
                    count["nan"] += 1
                    continue
                if k % 3 == 2 and count["swap"] < 10 and held is None:
                    held = (topic, msg, t)
                    count["swap"] += 1
                    continue
            out_msgs.append((topic, msg, t))
            if held is not None:
                out_msgs.append((held[0], held[1], t))
                held = None
            continue
        img = msg
        if 4.0 <= rel < 7.0:
            img = copy.deepcopy(msg)
            img.encoding = "rgb8" if rel < 6.0 else "bgr8"
            img.data = bytes(b for b in msg.data for _ in range(3))
            img.step = msg.step * 3
            count[img.encoding] += 1
        elif 7.0 <= rel and count["16UC1"] < 5:
            img = copy.deepcopy(msg)
            img.encoding = "16UC1"
            img.data = bytes(b for b in msg.data for _ in range(2))
            img.step = msg.step * 2
            count["16UC1"] += 1
        elif 8.0 <= rel and count["cropped"] < 5:
            img = copy.deepcopy(msg)
            img.width = 640
            img.step = 640
            img.data = b"".join(msg.data[r * msg.step:r * msg.step + 640] for r in range(msg.height))
            count["cropped"] += 1
        out_msgs.append((topic, img, t))
    # The loop: recorded (bag) time goes on, the header stamps go back.
    shift = rospy.Duration.from_sec(end - start + 1.0)
    for topic, msg, t in msgs:
        if t.to_sec() - start >= a.loop:
            break
        out_msgs.append((topic, msg, t + shift))
    with rosbag.Bag(a.dst + ".tmp", "w") as out:
        for topic, msg, t in out_msgs:
            out.write(topic, msg, t)
    os.replace(a.dst + ".tmp", a.dst)
    print("%s: %s, then the first %.0f s again" % (a.dst, count, a.loop))


if __name__ == "__main__":
    main()
