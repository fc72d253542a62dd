#!/usr/bin/env bash
# ThreadSanitizer on every thread we run: builds fuzz/tsan/ with clang and -fsanitize=thread
# (plain CMake in .ws/tsan, or $MSS_TSAN_BUILD, outside catkin), then
#   1. a deliberate race (tsan_canary, OpenMP and std::thread) must be reported: the check sees;
#   2. the core tests that run threads (test_core_tsan: the grid and lattice fast paths and the
#      general force pass on 2+ threads, determinism across thread counts) with zero reports;
#   3. the node (mass_spring_node_tsan, two OpenMP threads) under a client's load of service
#      calls, interactive-marker feedback, dynamic_reconfigure and tf for $MSS_TSAN_SECONDS s,
#      then SIGINT: zero reports and a clean exit (scripts/tsan_scenario.py).
# OpenMP runs with libarcher (OMP_TOOL_LIBRARIES): the OpenMP runtime is not instrumented and
# archer tells TSan about its barriers. Suppressions: scripts/tsan.supp. Writes JUnit XML into
# RESULTS/mass_spring_sim/ (tsan-canary.xml, gtest-test_core_tsan.xml, tsan-node.xml); a crash,
# a report or a failed build is a failed case.
#
#   scripts/tsan.sh [RESULTS]     RESULTS defaults to .ws/build/test_results
#   MSS_TSAN_SECONDS=20           length of the node's load (0 skips the node)
#   MSS_DEVEL=.ws/devel           catkin devel space (generated headers; the client's messages)
# Exit status: non-zero when anything failed.
set -uo pipefail

# ROOT, PATH and clang_build.
# shellcheck source-path=SCRIPTDIR source=lib/clang_build.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/clang_build.sh"
BUILD="${MSS_TSAN_BUILD:-${ROOT}/.ws/tsan}"
RESULTS="${1:-${ROOT}/.ws/build/test_results}"
OUT="${RESULTS}/mass_spring_sim"
DEVEL="${MSS_DEVEL:-${ROOT}/.ws/devel}"
NODE_SECONDS="${MSS_TSAN_SECONDS:-20}"
SUPP="${ROOT}/scripts/tsan.supp"
mkdir -p "${BUILD}" "${OUT}"
rm -f "${OUT}"/tsan-*.xml "${OUT}"/gtest-test_core_tsan*.xml

# JUnit file of one suite: junit FILE SUITE [NAME MESSAGE LOG]... (an empty MESSAGE passes).
junit() {
  python3 - "$@" <<'PY'
import sys
from xml.sax.saxutils import escape, quoteattr
path, suite, rest = sys.argv[1], sys.argv[2], sys.argv[3:]
cases = [rest[i:i + 3] for i in range(0, len(rest), 3)]
out = ['<?xml version="1.0" encoding="UTF-8"?>',
       '<testsuite name=%s tests="%d" failures="%d" errors="0">'
       % (quoteattr(suite), len(cases), sum(1 for c in cases if c[1]))]
for name, msg, log in cases:
    body = ''
    if msg:
        try:
            with open(log, errors='replace') as f:
                tail = ''.join(f.readlines()[-80:])
        except OSError:
            tail = ''
        body = '<failure message=%s>%s</failure>' % (quoteattr(msg), escape(tail))
    out.append('  <testcase classname="mass_spring_sim.tsan" name=%s>%s</testcase>'
               % (quoteattr(name), body))
out.append('</testsuite>')
with open(path, 'w') as f:
    f.write('\n'.join(out) + '\n')
PY
}

# Every report printed (halt_on_error=0), TSan's exit code 66 when there was one.
# ignore_noninstrumented_modules: see scripts/tsan.supp.
export TSAN_OPTIONS="suppressions=${SUPP}:print_suppressions=1:halt_on_error=0:exitcode=66:ignore_noninstrumented_modules=1:second_deadlock_stack=1:history_size=4"

status=0
generated=""
if [ "${NODE_SECONDS}" != "0" ]; then
  if [ -f "${DEVEL}/include/mass_spring_sim/Grab.h" ] && [ -f "${DEVEL}/setup.bash" ]; then
    generated="${DEVEL}/include"
  else
    echo "[tsan] no catkin devel space with the generated headers at ${DEVEL#"${ROOT}/"}: the node is not built"
  fi
fi
log="${BUILD}/tsan_build.log"
echo "[tsan] building with clang, -fsanitize=thread (in ${BUILD#"${ROOT}/"})"
if ! clang_build "${ROOT}/fuzz/tsan" "${BUILD}" Release "${log}" "" \
       -DMSS_GENERATED_INCLUDE="${generated}"; then
  tail -n 30 "${log}"
  junit "${OUT}/tsan-build.xml" tsan_build tsan_build "building the ThreadSanitizer targets failed" "${log}"
  echo "[tsan] build failed (log: ${log#"${ROOT}/"})"
  exit 1
fi

# libarcher.so is installed beside the libomp the binaries load.
libomp="$(ldd "${BUILD}/test_core_tsan" | awk '/libomp/ { print $3; exit }')"
archer=""
[ -n "${libomp}" ] && archer="$(dirname "$(readlink -f "${libomp}")")/libarcher.so"
if [ -z "${archer}" ] || [ ! -f "${archer}" ]; then
  junit "${OUT}/tsan-archer.xml" tsan_archer archer_found "libarcher.so not found beside '${libomp}'" /dev/null
  echo "[tsan] libarcher.so not found (libomp: '${libomp}')"
  exit 1
fi
export OMP_TOOL_LIBRARIES="${archer}"

# clang 14's TSan runtime refuses some kernels' address-space layouts ("unexpected memory
# mapping", with high mmap randomisation): then every run goes without address randomisation.
wrap=()
"${BUILD}/tsan_canary" threads > "${BUILD}/layout_probe.log" 2>&1
if grep -q "unexpected memory mapping" "${BUILD}/layout_probe.log"; then
  wrap=(setarch "$(uname -m)" -R)
  echo "[tsan] this kernel's address layout needs ${wrap[*]}"
fi

# 1. The canary: both races must be reported with these very options.
cases=()
for mode in openmp threads; do
  clog="${BUILD}/canary_${mode}.log"
  "${wrap[@]}" "${BUILD}/tsan_canary" "${mode}" > "${clog}" 2>&1
  rc=$?
  if [ ${rc} -eq 66 ] && grep -q "WARNING: ThreadSanitizer: data race" "${clog}"; then
    cases+=("canary_${mode}" "" "${clog}")
  else
    cases+=("canary_${mode}" "the deliberate ${mode} race was not reported (exit ${rc})" "${clog}")
    status=1
  fi
done
junit "${OUT}/tsan-canary.xml" tsan_canary "${cases[@]}"
echo "[tsan] canary: $(grep -c '<testcase' "${OUT}/tsan-canary.xml") cases, $(grep -c '<failure' "${OUT}/tsan-canary.xml") failed"

# 2. The core tests that run threads.
filter="FastPath.BitIdenticalOnAnyThreadCount:FastPath.BitIdenticalOnAnyRowSplit:FastPath.*Batch*:FastPath.Team*:LatticePath.BitIdentical*:LatticePath.TheTeams*:Determinism.*:Ladder.TwoThreadsGiveBitIdenticalResults"
xml="${OUT}/gtest-test_core_tsan.xml"
run_log="${BUILD}/test_core_tsan.log"
echo "[tsan] running test_core_tsan (${filter}); log: ${run_log#"${ROOT}/"}"
ARCHER_OPTIONS="verbose=1" "${wrap[@]}" "${BUILD}/test_core_tsan" --gtest_filter="${filter}" \
  --gtest_output="xml:${xml}" > "${run_log}" 2>&1
rc=$?
grep -E "^\[  (PASSED|FAILED) |^\[ +FAILED +\]|WARNING: ThreadSanitizer|SUMMARY" "${run_log}" | head -n 20
if [ ${rc} -ne 0 ] || grep -q "WARNING: ThreadSanitizer" "${run_log}"; then
  status=1
  if [ ! -s "${xml}" ] || ! grep -q "<failure" "${xml}"; then
    junit "${OUT}/gtest-test_core_tsan_process.xml" tsan_core test_core_tsan_reports \
      "test_core_tsan exited with ${rc}: $(grep -c 'WARNING: ThreadSanitizer' "${run_log}") ThreadSanitizer reports, or a crash" \
      "${run_log}"
  fi
  echo "[tsan] test_core_tsan failed (exit ${rc})"
elif ! grep -q "Archer detected OpenMP application with TSan" "${run_log}"; then
  status=1
  junit "${OUT}/gtest-test_core_tsan_process.xml" tsan_core test_core_tsan_archer \
    "libarcher.so was not loaded: the OpenMP regions were not checked" "${run_log}"
fi

# 3. The node under load.
if [ "${NODE_SECONDS}" != "0" ]; then
  if [ -z "${generated}" ]; then
    junit "${OUT}/tsan-node.xml" tsan_node node_built \
      "the node needs the catkin build first (generated headers in ${DEVEL#"${ROOT}/"}/include)" /dev/null
    status=1
  else
    set +u
    # shellcheck disable=SC1091
    source "${DEVEL}/setup.bash"
    set -u
    echo "[tsan] the node under load for ${NODE_SECONDS} s (logs in ${BUILD#"${ROOT}/"}/node/)"
    python3 "${ROOT}/scripts/tsan_scenario.py" --node "${BUILD}/mass_spring_node_tsan" \
      --work "${BUILD}/node" --results "${OUT}" --seconds "${NODE_SECONDS}" \
      --archer "${archer}" --wrapper "${wrap[*]}" || status=1
  fi
fi
exit ${status}
