#!/usr/bin/env bash
# Builds the package (scripts/setup.sh) and runs the benchmarks once: our World::step, the limit
# probe and Bullet in one process (mss_bench_step), the allocation count (mss_bench_alloc) and
# the peak memory of a 10^6-spring cloth and its growth from 10^3 springs (mss_bench_memory).
# Writes docs/benchmarks.md, docs/bench_ns_per_spring.png, docs/bench_rounds.png and
# docs/bench_memory.png; the raw results stay in .ws/bench/. Benchmarks are not tests:
# scripts/test.sh never runs them.
#
#   scripts/bench.sh                       build + run everything (a few minutes)
#   MSS_SKIP_BUILD=1 scripts/bench.sh      run what is built
#   MSS_BENCH_BIN=dir scripts/bench.sh     take the executables from dir
#   MSS_BENCH_COMMIT=hash ...              the commit those executables were built from
#   MSS_BENCH_MIN_TIME=0.2 ...             seconds per benchmark (default 0.5)
#   scripts/bench.sh --benchmark_filter=cloth128    extra arguments go to mss_bench_step
# Run it on a quiet machine: wall-clock figures (two-thread runs) suffer from other jobs.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
cd "${ROOT}"

if [ -z "${MSS_SKIP_BUILD:-}" ]; then
  # The limit probe for this machine's vector units (cmake/bench.cmake); the core dispatches by
  # itself (include/mass_spring_sim/core/isa.h).
  scripts/setup.sh -DMASS_SPRING_SIM_BENCH_NATIVE=ON
fi
BIN="${MSS_BENCH_BIN:-${ROOT}/.ws/devel/lib/mass_spring_sim}"
for exe in mss_bench_step mss_bench_alloc mss_bench_memory; do
  if [ ! -x "${BIN}/${exe}" ]; then
    echo "[bench] ${exe} not found in ${BIN} (is cmake/bench.cmake included?)" >&2
    exit 1
  fi
done
OUT="${ROOT}/.ws/bench"
mkdir -p "${OUT}" docs
MIN_TIME="${MSS_BENCH_MIN_TIME:-0.5}"

load() { cut -d' ' -f1-3 /proc/loadavg; }
commit="$(git rev-parse HEAD 2>/dev/null || echo unknown)"
git diff --quiet HEAD -- bench src/core include/mass_spring_sim/core 2>/dev/null || commit="${commit} (with local changes)"
# Executables built elsewhere (MSS_BENCH_BIN) from a known commit: say which.
commit="${MSS_BENCH_COMMIT:-${commit}}"
{
  echo "cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
  echo "cores=$(nproc)"
  echo "threads_per_core=$(lscpu 2>/dev/null | awk -F: '/Thread\(s\) per core/ {gsub(/ /, "", $2); print $2}')"
  echo "flags=$(grep -m1 '^flags' /proc/cpuinfo | tr ' ' '\n' | grep -E '^(avx2|avx512f|fma)$' | tr '\n' ' ')"
  echo "compiler=$(c++ --version | head -n1)"
  echo "commit=${commit}"
  echo "date=$(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "load_before=$(load)"
} > "${OUT}/machine.txt"

STEP_CMD=(mss_bench_step --benchmark_min_time="${MIN_TIME}" --benchmark_out=step.json
          --benchmark_out_format=json --benchmark_counters_tabular=true --rounds_out=rounds.csv
          "$@")
echo "[bench] ${STEP_CMD[*]}"
(cd "${OUT}" && "${BIN}/${STEP_CMD[0]}" "${STEP_CMD[@]:1}") | tee "${OUT}/step.txt"
echo "[bench] mss_bench_alloc 1000"
"${BIN}/mss_bench_alloc" 1000 | tee "${OUT}/alloc.txt" || true
echo "[bench] mss_bench_memory 500 100"
"${BIN}/mss_bench_memory" 500 100 | tee "${OUT}/memory.txt"
# Memory against size, 10^3 to 10^6 springs: one process per size (the peak RSS is per process).
MEMORY_ROWS="17 23 32 45 64 90 128 181 256 362 500"
echo "[bench] mss_bench_memory ROWS 10, ROWS in ${MEMORY_ROWS}"
for rows in ${MEMORY_ROWS}; do "${BIN}/mss_bench_memory" "${rows}" 10; done > "${OUT}/memory_curve.txt"
# What the dispatch costs (docs/benchmarks.md, "The dispatch's cost"): the central-difference rows
# of this build beside a build of the same sources for this CPU alone (-march=native on
# everything, the kernels too; .ws/bench_native) and beside this build forced to the baseline
# level, alternated DISPATCH_ROUNDS times. MSS_BENCH_DISPATCH=0 leaves it out.
DISPATCH_FILTER='^ours_cd/(cloth32|cloth128|cube8|cube16)$'
DISPATCH_ROUNDS=3
NATIVE="${ROOT}/.ws/bench_native"
if [ "${MSS_BENCH_DISPATCH:-1}" != "0" ]; then
  if [ -z "${MSS_SKIP_BUILD:-}" ] || [ ! -x "${NATIVE}/devel/lib/mass_spring_sim/mss_bench_step" ]; then
    echo "[bench] building the package for this CPU alone in ${NATIVE} (the dispatch's cost)"
    cmake -S "${ROOT}" -B "${NATIVE}" -DCMAKE_BUILD_TYPE=Release -DMASS_SPRING_SIM_WITH_ROS=OFF \
      -DMASS_SPRING_SIM_BENCHMARKS=ON -DMASS_SPRING_SIM_BENCH_NATIVE=ON \
      -DCMAKE_CXX_FLAGS=-march=native -DMASS_SPRING_SIM_AVX512_MARCH=native \
      -DCATKIN_DEVEL_PREFIX="${NATIVE}/devel" -DPYTHON_EXECUTABLE=/usr/bin/python3 \
      > "${OUT}/native_build.log" 2>&1
    make -C "${NATIVE}" -j"$(nproc)" mss_bench_step >> "${OUT}/native_build.log" 2>&1
  fi
  rm -f "${OUT}"/dispatch_*.json
  for round in $(seq 1 "${DISPATCH_ROUNDS}"); do
    for side in dispatched native baseline; do
      exe="${BIN}/mss_bench_step"
      [ "${side}" = native ] && exe="${NATIVE}/devel/lib/mass_spring_sim/mss_bench_step"
      echo "[bench] dispatch's cost, round ${round}: ${side}"
      (cd "${OUT}" && env $([ "${side}" = baseline ] && echo MASS_SPRING_SIM_ISA=baseline) \
        "${exe}" --benchmark_filter="${DISPATCH_FILTER}" --benchmark_min_time="${MIN_TIME}" \
        --benchmark_out="dispatch_${side}_${round}.json" --benchmark_out_format=json > /dev/null)
    done
  done
fi
echo "load_after=$(load)" >> "${OUT}/machine.txt"

cat > "${OUT}/commands.txt" <<CMDS
scripts/bench.sh $*
# which runs, from the build's executables:
${STEP_CMD[*]}
mss_bench_alloc 1000
mss_bench_memory 500 100
for rows in ${MEMORY_ROWS}; do mss_bench_memory \$rows 10; done
# the dispatch's cost, ${DISPATCH_ROUNDS} rounds of (this build, the build for this CPU alone,
# this build with MASS_SPRING_SIM_ISA=baseline):
mss_bench_step --benchmark_filter='${DISPATCH_FILTER}' --benchmark_min_time=${MIN_TIME}
CMDS
python3 bench/report.py --results "${OUT}" --docs docs --commands "${OUT}/commands.txt"
echo "[bench] wrote docs/benchmarks.md, docs/bench_ns_per_spring.png, docs/bench_rounds.png and docs/bench_memory.png"
