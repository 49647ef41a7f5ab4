#!/usr/bin/env bash
# Sets td_vio up on Debian 12: Debian packages (ROS 1, Ceres, OpenCV, ...), a
# Python virtual environment with the pinned evaluation tools, and a catkin
# workspace in .ws/ (git-ignored) that links this repository, then builds it.
# Idempotent: when everything is in place it only rebuilds what changed.
#
#   bash scripts/setup.sh            # packages + venv + catkin_make build
#   TD_VIO_SKIP_BUILD=1 bash scripts/setup.sh
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Debian's ROS lives in /usr/bin; another python3 first on PATH (e.g. pyenv)
# lacks catkin_pkg and breaks CMake.
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH

APT_PACKAGES=(
  build-essential cmake git
  ros-core-dev rosbash libnodelet-dev libnodeletlib-dev libnodeletlib-tools python3-nodelet
  pluginlib-dev libtf2-ros-dev python3-tf2-ros libtf2-eigen-dev tf-tools
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure
  libcv-bridge-dev libimage-transport-dev libceres-dev libopencv-dev libeigen3-dev
  python3-rosbag python3-rostest python3-roslaunch libgtest-dev
  colcon python3-colcon-ros python3-colcon-cmake python3-colcon-test-result python3-colcon-output
  python3-colcon-parallel-executor python3-colcon-package-information
  python3-colcon-package-selection python3-colcon-recursive-crawl python3-colcon-bash
  python3-colcon-library-path python3-colcon-metadata python3-colcon-defaults
  python3-venv python3-pip python3-pytest python3-numpy python3-scipy python3-yaml python3-opencv
  python3-rospy python3-genpy python3-sensor-msgs
  python3-nav-msgs python3-visualization-msgs python3-tf2-geometry-msgs
  rviz xvfb imagemagick
)

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "td_vio setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  as_root apt-get update -q
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# Python tools (evo) in a venv from Debian's interpreter, seeing Debian's
# rosbag, cv2 and numpy through the system site packages.
VENV="$REPO/.venv"
REQ="$REPO/scripts/requirements.txt"
if [ ! -x "$VENV/bin/python" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$VENV"
fi
if ! cmp -s "$REQ" "$VENV/.td_vio_requirements" 2>/dev/null; then
  echo "td_vio setup: installing pinned Python tools from $REQ"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$REQ"
  cp "$REQ" "$VENV/.td_vio_requirements"
fi
# td_vio's own packages (setup.py: td_vio_eval, td_vio_sim) into the venv, editable so that
# they stay this checkout's files; offline: no dependencies, no build isolation.
if ! (cd / && env -u PYTHONPATH "$VENV/bin/python" -c 'import os, sys, td_vio_eval
sys.exit(os.path.dirname(os.path.realpath(td_vio_eval.__file__)) != os.path.realpath(sys.argv[1]))' \
      "$REPO/scripts/td_vio_eval") 2>/dev/null; then
  echo "td_vio setup: installing td_vio_eval and td_vio_sim into $VENV (pip install -e)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-index --no-deps --no-build-isolation \
    --use-pep517 -e "$REPO"
fi

# Catkin workspace: .ws/src/td_vio -> this repository.
WS="$REPO/.ws"
mkdir -p "$WS/src"
[ -L "$WS/src/td_vio" ] || ln -sfn "$REPO" "$WS/src/td_vio"

if [ "${TD_VIO_SKIP_BUILD:-0}" != "1" ]; then
  echo "td_vio setup: building in $WS (catkin_make, Release)"
  (cd "$WS" && catkin_make -j2 -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
     > "$WS/build.log" 2>&1) || { tail -n 60 "$WS/build.log"; echo "td_vio setup: build failed (log: $WS/build.log)"; exit 1; }
  echo "td_vio setup: build ok"
fi
