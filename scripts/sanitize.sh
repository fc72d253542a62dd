#!/usr/bin/env bash
# The core tests (test/core, the same sources as test_core) under AddressSanitizer and
# UndefinedBehaviorSanitizer with no recovery (the first report fails the run), built with clang
# and plain CMake (fuzz/CMakeLists.txt) in .ws/sanitize (or $MSS_SANITIZE_BUILD), outside catkin;
# then a short fuzz burst of the scene loader (scripts/fuzz.sh). Both write JUnit XML into
# RESULTS/mass_spring_sim/ (gtest-test_core_asan.xml, fuzz-scene_burst.xml), where
# scripts/count_results.py counts them with the catkin results.
#
#   scripts/sanitize.sh [RESULTS]     RESULTS defaults to .ws/build/test_results
#   MSS_FUZZ_SECONDS=60               length of the fuzz burst (0 skips it)
# Exit status: non-zero when anything failed.
set -uo pipefail

# ROOT, PATH and clang_build.
# shellcheck source-path=SCRIPTDIR source=lib/clang_build.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/clang_build.sh"
BUILD="${MSS_SANITIZE_BUILD:-${ROOT}/.ws/sanitize}"
RESULTS="${1:-${ROOT}/.ws/build/test_results}"
OUT="${RESULTS}/mass_spring_sim"
FUZZ_SECONDS="${MSS_FUZZ_SECONDS:-60}"
mkdir -p "${BUILD}" "${OUT}"

# A one-testcase JUnit file for a step that failed before it could write its own results.
fail_xml() {  # file name message logfile
  python3 - "$1" "$2" "$3" "$4" <<'PY'
import sys
from xml.sax.saxutils import escape, quoteattr
path, name, msg, log = sys.argv[1:5]
try:
    with open(log, errors="replace") as f:
        tail = "".join(f.readlines()[-60:])
except OSError:
    tail = ""
with open(path, "w") as f:
    f.write('<?xml version="1.0" encoding="UTF-8"?>\n<testsuite name="sanitize" tests="1" '
            'failures="1" errors="0"><testcase classname="mass_spring_sim.sanitize" name=%s>'
            '<failure message=%s>%s</failure></testcase></testsuite>\n'
            % (quoteattr(name), quoteattr(msg), escape(tail)))
PY
}

status=0
# Left out under the sanitizers, run in Release by test_core only: the trade study's quick form
# (23 s in Release; over 5 minutes at -O1 with ASan + UBSan) and the 16^3 free cube's modes
# (54 s in Release, mostly a sparse factorisation), which would push CI past its time budget.
ASAN_SKIP="TradeStudy.QuickStudyChecksItself:Lumping.FreeCubeLowestFrequencyConvergesAtSecondOrder"
log="${BUILD}/sanitize_build.log"
echo "[sanitize] building the core tests with clang, ASan + UBSan (in ${BUILD#"${ROOT}/"})"
if clang_build "${ROOT}/fuzz" "${BUILD}" RelWithDebInfo "${log}" test_core_asan; then
  xml="${OUT}/gtest-test_core_asan.xml"
  rm -f "${xml}"
  run_log="${BUILD}/test_core_asan.log"
  echo "[sanitize] running test_core_asan (log: ${run_log#"${ROOT}/"})"
  # halt_on_error + -fno-sanitize-recover: any report aborts the run. detect_leaks: LeakSanitizer
  # checks at exit. A sanitizer abort leaves no gtest XML: that is caught below.
  ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1" \
  LSAN_OPTIONS="suppressions=${ROOT}/scripts/lsan.supp:print_suppressions=1" \
  UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    "${BUILD}/test_core_asan" --gtest_output="xml:${xml}" --gtest_filter="-${ASAN_SKIP}" \
    > "${run_log}" 2>&1
  rc=$?
  grep -E "^\[  (PASSED|FAILED) |^\[ +FAILED +\]|ERROR: |runtime error|SUMMARY" "${run_log}" | head -n 20
  if [ ${rc} -ne 0 ]; then
    status=1
    # The tests passed (or never finished) but the process failed: a sanitizer report, a leak at
    # exit or a crash. Count it as a failed case of its own.
    if [ ! -s "${xml}" ] || ! grep -q "<failure" "${xml}"; then
      fail_xml "${OUT}/gtest-test_core_asan_process.xml" "test_core_asan_exit" \
        "test_core_asan exited with ${rc} (sanitizer report, leak or crash)" "${run_log}"
    fi
    echo "[sanitize] test_core_asan failed (exit ${rc}); log: ${run_log#"${ROOT}/"}"
  fi
else
  status=1
  tail -n 30 "${log}"
  fail_xml "${OUT}/gtest-test_core_asan_build.xml" "test_core_asan_build" \
    "building the sanitizer tests failed" "${log}"
  echo "[sanitize] build failed (log: ${log#"${ROOT}/"})"
fi

if [ "${FUZZ_SECONDS}" != "0" ]; then
  minutes="$(awk -v s="${FUZZ_SECONDS}" 'BEGIN { print s / 60 }')"
  MSS_SANITIZE_BUILD="${BUILD}" "${ROOT}/scripts/fuzz.sh" --junit "${OUT}/fuzz-scene_burst.xml" \
    "${minutes}" || status=1
fi
exit ${status}
