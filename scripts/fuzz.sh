#!/usr/bin/env bash
# Fuzzes the scene loader (fuzz/fuzz_scene.cpp: parse_scene + build_model + a few World steps)
# with libFuzzer under AddressSanitizer and UndefinedBehaviorSanitizer, for MINUTES minutes
# (a decimal is fine: 0.5 = 30 s). Builds with clang in its own directory, outside catkin.
#
#   scripts/fuzz.sh MINUTES [libFuzzer options...]    e.g. scripts/fuzz.sh 10 -jobs=2
#   scripts/fuzz.sh --junit FILE MINUTES              also writes a one-testcase JUnit XML
#
# Seeds: test/fuzz_corpus/ (read only). Inputs that find new coverage go to
# BUILD/fuzz_corpus/, findings (crash-*, leak-*, timeout-*, oom-*) to BUILD/fuzz_artifacts/;
# reproduce one with `BUILD/fuzz_scene FILE`, then add it to test/core/test_fuzz_regressions.cpp.
# BUILD is .ws/sanitize (gitignored), or $MSS_SANITIZE_BUILD.
# Exit status: 0 when nothing was found, 1 on a finding or a failed build.
set -uo pipefail

# ROOT, PATH and clang_build.
# shellcheck source-path=SCRIPTDIR source=lib/clang_build.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/clang_build.sh"
BUILD="${MSS_SANITIZE_BUILD:-${ROOT}/.ws/sanitize}"

junit=""
if [ "${1:-}" = "--junit" ]; then
  junit="$2"
  shift 2
fi
if [ $# -lt 1 ]; then
  sed -n '2,14p' "${BASH_SOURCE[0]}"
  exit 2
fi
minutes="$1"
shift
seconds="$(awk -v m="${minutes}" 'BEGIN { s = int(m * 60); print (s < 1 ? 1 : s) }')"

# One testcase, classname mass_spring_sim.fuzz: pass, or failure with the tail of the log.
write_junit() {  # ok(0/1) seconds message logfile
  [ -n "${junit}" ] || return 0
  mkdir -p "$(dirname "${junit}")"
  python3 - "$junit" "$1" "$2" "$3" "${4:-}" <<'PY'
import sys
from xml.sax.saxutils import escape, quoteattr
path, ok, secs, msg, log = sys.argv[1:6]
tail = ""
if log:
    try:
        with open(log, errors="replace") as f:
            tail = "".join(f.readlines()[-60:])
    except OSError:
        pass
case = '<testcase classname="mass_spring_sim.fuzz" name="fuzz_scene_burst" time=%s>' % quoteattr(secs)
if ok != "0":
    case += '<failure message=%s>%s</failure>' % (quoteattr(msg), escape(tail))
else:
    case += '<system-out>%s</system-out>' % escape(msg)
case += "</testcase>"
with open(path, "w") as f:
    f.write('<?xml version="1.0" encoding="UTF-8"?>\n<testsuite name="fuzz" tests="1" '
            'failures="%d" errors="0">%s</testsuite>\n' % (1 if ok != "0" else 0, case))
PY
}

mkdir -p "${BUILD}"
echo "[fuzz] building fuzz_scene (clang, ASan + UBSan + libFuzzer) in ${BUILD#"${ROOT}/"}"
if ! clang_build "${ROOT}/fuzz" "${BUILD}" RelWithDebInfo "${BUILD}/fuzz_build.log" fuzz_scene; then
  tail -n 30 "${BUILD}/fuzz_build.log"
  echo "[fuzz] build failed (log: ${BUILD}/fuzz_build.log)"
  write_junit 1 0 "building fuzz_scene failed" "${BUILD}/fuzz_build.log"
  exit 1
fi

corpus="${BUILD}/fuzz_corpus"
artifacts="${BUILD}/fuzz_artifacts"
mkdir -p "${corpus}" "${artifacts}"
log="${BUILD}/fuzz.log"
echo "[fuzz] fuzzing the scene loader for ${seconds} s (log: ${log#"${ROOT}/"})"
# -timeout: one input may take at most 10 s (a hang); -rss_limit_mb / -malloc_limit_mb: a scene
# that makes the loader ask for more memory is a finding. Leak detection is on (libFuzzer's
# default with ASan). The dictionary holds the format's keys and a few tricky values.
# A smaller ASan quarantine than the default 256 MB keeps the resident size of a long run low
# (the run's memory limit is 2 GB); ASAN_OPTIONS from the caller come last and win.
export ASAN_OPTIONS="quarantine_size_mb=64${ASAN_OPTIONS:+:${ASAN_OPTIONS}}"
start=$(date +%s)
nice "${BUILD}/fuzz_scene" "${corpus}" "${ROOT}/test/fuzz_corpus" \
  -dict="${ROOT}/fuzz/scene.dict" -max_len=4096 -timeout=10 -rss_limit_mb=2048 \
  -malloc_limit_mb=1024 -max_total_time="${seconds}" -print_final_stats=1 \
  -artifact_prefix="${artifacts}/" "$@" > "${log}" 2>&1
rc=$?
elapsed=$(( $(date +%s) - start ))

runs="$(sed -n 's/^stat::number_of_executed_units: *//p' "${log}" | tail -n 1)"
rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "${log}" | tail -n 1)"
last="$(grep -E '^#[0-9]+' "${log}" | tail -n 1)"
cov="$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<< "${last}")"
ft="$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<< "${last}")"
units="$(find "${corpus}" -type f | wc -l)"
summary="${runs:-?} runs in ${elapsed} s (${rate:-?} exec/s), coverage ${cov:-?} edges / ${ft:-?} features, corpus ${units} units"
if [ ${rc} -eq 0 ]; then
  echo "[fuzz] no finding: ${summary}"
  write_junit 0 "${elapsed}" "no finding: ${summary}"
  exit 0
fi
grep -E "ERROR|SUMMARY|runtime error|invariant broken|Test unit written" "${log}" | head -n 20
echo "[fuzz] FINDING (libFuzzer exit ${rc}): ${summary}; inputs in ${artifacts#"${ROOT}/"}"
write_junit 1 "${elapsed}" "libFuzzer found a crash, leak, hang or huge allocation" "${log}"
exit 1
