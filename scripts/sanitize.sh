#!/usr/bin/env bash
# Builds td_vio's tests with AddressSanitizer (leaks included) and
# UndefinedBehaviorSanitizer in .ws_sanitize/ (git-ignored) and runs every
# gtest that needs no ROS master: the IMU, camera, front end, initialiser,
# estimator, pipeline and input-fault tests and the bag readers. Any report
# stops the test that made it (-fno-sanitize-recover) and fails the run.
#
#   bash scripts/sanitize.sh        # after scripts/setup.sh (packages)
set -uo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
WS="$REPO/.ws_sanitize"
mkdir -p "$WS/src"
[ -L "$WS/src/td_vio" ] || ln -sfn "$REPO" "$WS/src/td_vio"
start=$(date +%s)

flags="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g"
echo "td_vio sanitize: building the tests with ASan + UBSan in $WS"
if ! (cd "$WS" && catkin_make tests -j2 -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
        -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
        -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" > "$WS/build.log" 2>&1); then
  tail -n 60 "$WS/build.log"
  echo "td_vio sanitize: build failed (log: $WS/build.log)"
  exit 1
fi

# The nodelet tests run under rostest in a manager process that is not
# instrumented; everything else runs here.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$REPO/scripts/lsan.supp:print_suppressions=0"
set +u  # the ROS setup scripts read unset variables
source "$WS/devel/setup.bash"
set -u
passed=0
failed=0
failures=""
for t in "$WS"/devel/lib/td_vio/test_*; do
  name=$(basename "$t")
  case "$name" in test_tracker_nodelet|test_initializer_nodelet) continue ;; esac
  t0=$(date +%s)
  if (cd "$WS" && "$t" > "$WS/$name.log" 2>&1); then
    passed=$((passed + 1))
    echo "td_vio sanitize: $name ok ($(( $(date +%s) - t0 )) s)"
  else
    failed=$((failed + 1))
    failures="$failures $name"
    grep -E "ERROR: AddressSanitizer|runtime error|ERROR: LeakSanitizer|FAILED" "$WS/$name.log" | head -n 5
    echo "td_vio sanitize: $name FAILED (log: $WS/$name.log)"
  fi
done
echo "td_vio sanitize: $(( $(date +%s) - start )) s${failures:+; failed:$failures}"
echo "td_vio sanitize: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
