#!/usr/bin/env bash
# Sets td_vio up and runs every test: the C++ gtests through catkin_make
# run_tests (judged by catkin_test_results, since run_tests exits 0 on
# failures), a colcon build of the package with colcon test on a cross-section,
# and the Python tests under test/
# with pytest. Exits non-zero when anything fails; the last line is the total.
#
#   bash scripts/test.sh
#   TD_VIO_SKIP_COLCON=1 bash scripts/test.sh   # skip the colcon build and test
set -uo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
start=$(date +%s)

bash "$REPO/scripts/setup.sh" || { echo "td_vio tests: setup failed"; exit 1; }

status=0
WS="$REPO/.ws"
rm -rf "$WS/build/test_results"
# The gtests' scratch files (::testing::TempDir()) in this checkout, not in a
# /tmp shared with another checkout's tests running at the same time.
export TEST_TMPDIR="$WS/test_tmp/"
rm -rf "$TEST_TMPDIR" && mkdir -p "$TEST_TMPDIR"
echo "td_vio tests: building and running the gtests (catkin_make run_tests)"
if ! (cd "$WS" && catkin_make run_tests -j2 -DPYTHON_EXECUTABLE=/usr/bin/python3 > "$WS/run_tests.log" 2>&1); then
  tail -n 60 "$WS/run_tests.log"
  echo "td_vio tests: building the tests failed (log: $WS/run_tests.log)"
  status=1
fi
grep -E '^\[( +OK|  FAILED|  PASSED) ' "$WS/run_tests.log" | grep -v '^\[       OK' || true
(cd "$WS" && catkin_test_results build/test_results) || status=1

if [ "${TD_VIO_SKIP_COLCON:-0}" != "1" ]; then
  echo "td_vio tests: colcon build"
  CWS="$REPO/.ws_colcon"
  mkdir -p "$CWS/src"
  [ -L "$CWS/src/td_vio" ] || ln -sfn "$REPO" "$CWS/src/td_vio"
  if (cd "$CWS" && colcon build --cmake-args -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
        > "$CWS/colcon.log" 2>&1); then
    echo "td_vio tests: colcon build ok"
    colcon_ok=1
    # colcon test on a cross-section (the full set ran above under catkin_make):
    # a core gtest, the factor Jacobians and the whole launch on a simulated
    # bag with the window resized mid-run, from the install space.
    echo "td_vio tests: colcon test (vins_config, estimator factors, euroc.launch with reconfigure)"
    rm -rf "$CWS/build/td_vio/test_results"
    (cd "$CWS" && set +u && source install/setup.bash && \
        colcon test --packages-select td_vio --return-code-on-test-failure \
        --ctest-args -R "gtest_test_vins_config|gtest_test_estimator_factors|rostest_reconfigure" \
        > "$CWS/colcon_test.log" 2>&1) || status=1
    if (cd "$CWS" && colcon test-result --test-result-base build/td_vio/test_results); then
      echo "td_vio tests: colcon test ok"
    else
      tail -n 40 "$CWS/colcon_test.log"
      echo "td_vio tests: colcon test failed (log: $CWS/colcon_test.log)"
      status=1
    fi
  else
    tail -n 40 "$CWS/colcon.log"
    echo "td_vio tests: colcon build failed (log: $CWS/colcon.log)"
    colcon_ok=0
    status=1
  fi
fi

py_passed=0
py_failed=0
if find "$REPO/test" -name 'test_*.py' | grep -q .; then
  echo "td_vio tests: pytest"
  "$REPO/.venv/bin/python" -m pytest "$REPO/test" -q -p no:cacheprovider --junitxml="$WS/pytest.xml"
  rc=$?
  # 5: no test collected, a broken test tree rather than a pass.
  if [ $rc -ne 0 ]; then status=1; fi
fi

# One total over all runners: gtest XML once per test case, a rostest's cases
# from its test node's XML (rosunit-*), and the rostest's own XML (rostest-*)
# only when it failed: it records a test node that crashed or timed out.
read -r passed failed skipped < <(/usr/bin/python3 - "$WS/build/test_results" "$WS/pytest.xml" <<'PY'
import glob, os, sys
import xml.etree.ElementTree as ET
files = glob.glob(os.path.join(sys.argv[1], "**", "gtest-*.xml"), recursive=True)
files += glob.glob(os.path.join(sys.argv[1], "**", "rosunit-*.xml"), recursive=True)
launches = glob.glob(os.path.join(sys.argv[1], "**", "rostest-*.xml"), recursive=True)
if os.path.exists(sys.argv[2]):
    files.append(sys.argv[2])
passed = failed = skipped = 0
def broken(case):
    return case.find("failure") is not None or case.find("error") is not None
for f in launches:
    try:
        failed += sum(1 for case in ET.parse(f).getroot().iter("testcase") if broken(case))
    except ET.ParseError:
        failed += 1
for f in files:
    try:
        root = ET.parse(f).getroot()
    except ET.ParseError:
        failed += 1
        continue
    for case in root.iter("testcase"):
        if broken(case):
            failed += 1
        elif case.find("skipped") is not None or case.get("status", "run") == "notrun":
            skipped += 1
        else:
            passed += 1
print(passed, failed, skipped)
PY
)
rm -f "$WS/pytest.xml"
if [ "${passed:-0}" -eq 0 ]; then
  echo "td_vio tests: no test ran"
  status=1
fi
[ "${failed:-0}" -eq 0 ] || status=1
echo "td_vio tests: finished in $(( $(date +%s) - start )) s, exit $status"
# A skipped test did not show that its behaviour works: it fails the run.
[ "${skipped:-0}" -eq 0 ] || status=1
echo "td_vio: ${passed:-0} passed, ${failed:-0} failed, ${skipped:-0} skipped"
exit $status
