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
# The whole output goes to .ws/test.log; the terminal gets the progress (test_progress.py).
(cd "${WS}" && catkin_make tests -j"$(nproc)" \
  -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 &&
  catkin_make run_tests -j1) 2>&1 | tee "${WS}/test.log" |
  /usr/bin/python3 -u scripts/lib/test_progress.py
build_rc=${PIPESTATUS[0]}
grep -E "^\[ +(RUN|OK|FAILED) +\]|^\[ROSTEST\]|^\[ROSUNIT\]|FAILURE|Ran [0-9]+ test|tests? (passed|failed)" \
  "${WS}/test.log" | grep -vE "^\[ +(RUN|OK) +\]" | tail -n 60 || true

if [ ${build_rc} -ne 0 ]; then
  tail -n 40 "${WS}/test.log"
  echo "[test] building or running the tests failed (log: .ws/test.log)"
fi
# catkin_lint -W2 on the package (docs/reliability.md): one case, failed when it reports anything.
/usr/bin/python3 scripts/catkin_lint.py --junit "${RESULTS}/mass_spring_sim/lint-catkin_lint.xml" || true
# The code's shape (docs/architecture.md): line limit, citations, function lengths.
/usr/bin/python3 scripts/check_shape.py --junit "${RESULTS}/mass_spring_sim/lint-code_shape.xml" || true
# The judge of this run, count_results.py, is tested itself (test/tools/test_count_results.py).
/usr/bin/python3 test/tools/test_count_results.py "${RESULTS}/mass_spring_sim" || true
# Parameter sweeps (src/tools/mass_spring_sweep): local, restarted, and on a loopback Dask cluster.
echo "[test] parameter sweeps, locally and on a loopback Dask cluster"
timeout -k 10 300 /usr/bin/python3 test/tools/test_sweep.py "${RESULTS}/tools" || true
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
# The paper's four figures done with the mouse in the real rviz, each checked for what it shows
# (scripts/paper_figures.sh draws them into docs/paper/; here only the checks); about 2 min.
echo "[test] end-to-end: the paper's figures"
timeout -k 10 330 nice /usr/bin/python3 test/e2e/paper_figures.py "${RESULTS}/e2e" || true
/usr/bin/python3 test/e2e/test_readme_commands.py "${RESULTS}/e2e" || true
# The install space on its own (catkin_make install; the node launched from .ws/install).
echo "[test] the install space"
timeout -k 10 600 /usr/bin/python3 test/install/test_install_space.py "${RESULTS}/install" || true
# A package that builds on ours (test/downstream/), in a fresh workspace over .ws/install alone:
# default flags, the core linked and stepped, the messages and services from C++ and Python.
echo "[test] a package that builds on ours"
timeout -k 10 600 /usr/bin/python3 test/install/test_downstream.py "${RESULTS}/install" || true
# One binary on every x86-64: the batch runner at each level natively and under qemu-user as a CPU
# without AVX-512 and one without AVX (include/mass_spring_sim/core/isa.h); seconds.
echo "[test] the batch runner on emulated CPUs"
timeout -k 10 300 /usr/bin/python3 test/isa/test_emulated_cpus.py "${RESULTS}/isa" || true
# Every result file a complete run writes: a step that died without writing its own is counted
# as a failed case (count_results.py --expect). One per rostest and launch check declared in
# cmake/ros_tests.cmake, plus the gtests, the lint, the sanitizer runs and the end-to-end tests.
expected=(mass_spring_sim/gtest-test_core.xml mass_spring_sim/gtest-test_ros_layer.xml
          mass_spring_sim/lint-catkin_lint.xml mass_spring_sim/lint-code_shape.xml
          mass_spring_sim/tools-count_results.xml
          mass_spring_sim/gtest-test_core_asan.xml
          mass_spring_sim/tsan-canary.xml mass_spring_sim/gtest-test_core_tsan.xml
          e2e/e2e-rviz.xml e2e/paper-figures.xml e2e/readme-commands.xml
          install/install-space.xml install/downstream.xml isa/emulated-cpus.xml)
expected+=(tools/sweep.xml)
# (MSS_FUZZ_SECONDS=0 and MSS_TSAN_SECONDS=0 skip the fuzz burst and the node under TSan.)
[ "${MSS_FUZZ_SECONDS:-60}" != "0" ] && expected+=(mass_spring_sim/fuzz-scene_burst.xml)
[ "${MSS_TSAN_SECONDS:-20}" != "0" ] && expected+=(mass_spring_sim/tsan-node.xml)
while read -r t; do
  expected+=("mass_spring_sim/rostest-test_ros_${t}.xml")
done < <(sed -n 's|^ *add_rostest\(_gtest\)\?(.*test/ros/\([a-z_0-9]*\)\.test.*|\2|p' cmake/ros_tests.cmake)
while read -r l; do
  expected+=("mass_spring_sim/roslaunch-check_${l}.xml")
done < <(sed -n 's|^ *roslaunch_add_file_check(launch/\([a-z_0-9]*\.launch\) \([a-z]*\):=\([a-z]*\).*|\1__\2_\3.launch|p' cmake/ros_tests.cmake | sed 's/\.launch__/__/')
# The closing line 'N passed, N failed' comes last.
python3 scripts/count_results.py "${RESULTS}" --build-failed ${build_rc} --expect "${expected[@]}"
