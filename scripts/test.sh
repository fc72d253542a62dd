#!/usr/bin/env bash
# Runs every test: installs what is missing, builds, runs the core gtests (no roscore) and the
# rostest integration tests, then prints 'N passed, N failed' and exits non-zero on a failure.
#
#   scripts/test.sh
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
cd "${ROOT}"

if ! scripts/setup.sh; then
  echo "0 passed, 1 failed"
  exit 1
fi

WS="${ROOT}/.ws"
RESULTS="${WS}/build/test_results"
rm -rf "${RESULTS}"
# ROS logs and rostest's own files stay inside the workspace.
export ROS_HOME="${WS}/ros_home"
mkdir -p "${ROS_HOME}"
# shellcheck disable=SC1091
set +u
source "${WS}/devel/setup.bash"
set -u

echo "[test] building the tests, then running them one at a time (catkin_make run_tests -j1)"
# Built in parallel, run one at a time: rostests measure rates and would compete for the cores.
(cd "${WS}" && catkin_make tests -j"$(nproc)" \
  -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 &&
  catkin_make run_tests -j1) > "${WS}/test.log" 2>&1
build_rc=$?
grep -E "^\[ +(RUN|OK|FAILED) +\]|^\[ROSTEST\]|^\[ROSUNIT\]|FAILURE|Ran [0-9]+ test|tests? (passed|failed)" \
  "${WS}/test.log" | grep -vE "^\[ +(RUN|OK) +\]" | tail -n 60 || true

if [ ${build_rc} -ne 0 ]; then
  tail -n 40 "${WS}/test.log"
  echo "[test] building or running the tests failed (log: .ws/test.log)"
fi
# catkin_lint -W2 on the package (docs/reliability.md): one case, failed when it reports anything.
/usr/bin/python3 scripts/catkin_lint.py --junit "${RESULTS}/mass_spring_sim/lint-catkin_lint.xml" || true
# Core tests under ASan + UBSan and a 60 s fuzz burst of the scene loader (clang, plain CMake in
# .ws/sanitize): their JUnit XML goes beside the catkin results and is counted with them.
scripts/sanitize.sh "${RESULTS}" || echo "[test] sanitizer tests or fuzz burst failed (see above)"
# ThreadSanitizer: the threaded core tests and the node under load (docs/reliability.md).
scripts/tsan.sh "${RESULTS}" || echo "[test] ThreadSanitizer runs failed (see above)"
# End to end: the node and the real rviz under Xvfb, driven with the mouse (test/e2e/), and the
# README's commands. A run killed by its time limit writes no result: counted as a failure.
e2e_rc=0
echo "[test] end-to-end: rviz under Xvfb"
test/e2e/run_e2e.sh "${RESULTS}/e2e" "${WS}/devel/setup.bash" || e2e_rc=$?
if [ ${e2e_rc} -ne 0 ] && [ ! -s "${RESULTS}/e2e/e2e-rviz.xml" ]; then
  echo "[test] the end-to-end test ended without a result (exit ${e2e_rc})"
  build_rc=1
fi
/usr/bin/python3 test/e2e/test_readme_commands.py "${RESULTS}/e2e" || true
# The closing line 'N passed, N failed' comes last.
python3 scripts/count_results.py "${RESULTS}" --build-failed ${build_rc}
