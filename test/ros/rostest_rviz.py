#!/usr/bin/env python3
"""rostest: rviz with rviz/td_vio.rviz under Xvfb while euroc.launch runs on a
simulated bag. Keeps two screenshots in the test output (before any estimate
and after the flight) and checks that the estimate was drawn: the path and
the camera frustum are the only green things in the view."""
import os
import shutil
import subprocess
import time
import unittest

import cv2
import numpy as np
import rospkg
import rospy
import rostest

from vio_launch_checks import EstimatorRecorder


def free_display():
    for n in range(90, 200):
        if not os.path.exists("/tmp/.X%d-lock" % n) and not os.path.exists("/tmp/.X11-unix/X%d" % n):
            return ":%d" % n
    raise RuntimeError("no free X display number")


def green_pixels(png):
    img = cv2.imread(png)  # BGR
    b, g, r = (img[:, :, i].astype(int) for i in range(3))
    return int(np.count_nonzero((g > 200) & (r < 80) & (b < 80))), img


class RvizTest(unittest.TestCase):
    def test_screenshot_shows_the_estimate(self):
        rospy.init_node("test_rviz")
        out = rospy.get_param("~output_dir")
        os.makedirs(out, exist_ok=True)
        for tool in ("Xvfb", "rviz", "import"):
            self.assertIsNotNone(shutil.which(tool), tool + " is not installed (scripts/setup.sh installs it)")
        display = free_display()
        env = dict(os.environ, DISPLAY=display)
        xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rviz = None
        try:
            time.sleep(1.0)
            config = os.path.join(rospkg.RosPack().get_path("td_vio"), "rviz", "td_vio.rviz")
            rviz = subprocess.Popen(["rviz", "-d", config], env=env, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
            rec = EstimatorRecorder()
            time.sleep(6.0)  # rviz up, the bag not yet estimated
            before = os.path.join(out, "rviz_before.png")
            subprocess.check_call(["import", "-display", display, "-window", "root", before])
            self.assertTrue(rec.wait_for_odometry(100, 90.0), "fewer than 100 odometry messages")
            time.sleep(2.0)
            after = os.path.join(out, "rviz_after.png")
            subprocess.check_call(["import", "-display", display, "-window", "root", after])
            self.assertIsNone(rviz.poll(), "rviz exited")
            g0, _ = green_pixels(before)
            g1, img = green_pixels(after)
            rospy.loginfo("rviz screenshots in %s: %d green pixels before, %d after", out, g0, g1)
            self.assertEqual(img.shape[:2], (800, 1280))
            self.assertGreater(g1, g0 + 300)
        finally:
            for p in (rviz, xvfb):
                if p is not None:
                    p.terminate()
                    try:
                        p.wait(10)
                    except subprocess.TimeoutExpired:
                        p.kill()


if __name__ == "__main__":
    rostest.rosrun("td_vio", "test_rviz", RvizTest)
