#!/usr/bin/env bash
# Runs mass_spring_node on the benchmark cloths (bench/bench_scenes.h: 1 m, 0.2 kg, edges and
# shear at 500 N/m and 0.05 N s/m, two corners pinned) with markers at 30 Hz and state at
# 100 Hz, subscribes to ~markers, ~state and /diagnostics as rviz would (scripts/node_rtf.py),
# and reports the real-time factor achieved and the message rates. Not a test. The report also
# goes to .ws/bench/node_rtf.txt, which the next scripts/bench.sh puts into docs/benchmarks.md.
#
#   scripts/node_rtf.sh [seconds] [threads]     default 20 s per cloth, 1 thread
#   MSS_RTF_RUNS="64:central_difference 128:symplectic_euler:2" scripts/node_rtf.sh
#   MSS_RTF_RUNS="128:vbd:1:0.00347:3" scripts/node_rtf.sh     vbd, 3 iterations, 3.47 ms steps
# Each run is rows:integrator[:threads[:time_step[:vbd_iterations]]] (threads defaults to the
# second argument, the time step to auto, vbd's iterations to its default).
#   MSS_RTF_NODE_ARGS="_marker_springs:=false"   extra arguments for every node (e.g. lighter markers)
#
# Needs a built workspace (scripts/setup.sh: .ws) or a sourced one. Uses ROS_MASTER_URI's port
# when it is set, else 11311, and starts its own roscore there (fails if one already runs).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
SECONDS_PER_RUN="${1:-20}"
THREADS="${2:-1}"
RUNS="${MSS_RTF_RUNS:-64:central_difference 128:central_difference}"

if ! command -v rosrun >/dev/null || ! rospack find mass_spring_sim >/dev/null 2>&1; then
  set +u  # the ROS setup scripts read unset variables
  # shellcheck disable=SC1091
  source "${ROOT}/.ws/devel/setup.bash"
  set -u
fi
export ROS_MASTER_URI="${ROS_MASTER_URI:-http://localhost:11311}"
PORT="${ROS_MASTER_URI##*:}"
PORT="${PORT%%/*}"
TMP="$(mktemp -d)"
export ROS_HOME="${ROS_HOME:-${TMP}/ros_home}"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "${p}" 2>/dev/null || true; done
  # Only our own processes: a bare `wait` also waited for the tee below, which waits for this
  # script's output to end, and the script never exited.
  for p in "${pids[@]}"; do wait "${p}" 2>/dev/null || true; done
  rm -rf "${TMP}"
}
trap cleanup EXIT

roscore -p "${PORT}" >"${TMP}/roscore.log" 2>&1 &
pids+=("$!")
for _ in $(seq 1 100); do rostopic list >/dev/null 2>&1 && break; sleep 0.2; done

REPORT="${ROOT}/.ws/bench/node_rtf.txt"
mkdir -p "$(dirname "${REPORT}")"
exec > >(tee "${REPORT}")
echo "[node_rtf] scripts/node_rtf.sh $*  (MSS_RTF_RUNS=\"${RUNS}\"${MSS_RTF_NODE_ARGS:+, MSS_RTF_NODE_ARGS=\"${MSS_RTF_NODE_ARGS}\"})"
echo "[node_rtf] commit $(git -C "${ROOT}" rev-parse --short HEAD 2>/dev/null || echo unknown), $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "[node_rtf] load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for run in ${RUNS}; do
  IFS=: read -r n integrator run_threads time_step iterations <<<"${run}"
  run_threads="${run_threads:-${THREADS}}"
  time_step="${time_step:-auto}"
  scene="${TMP}/cloth${n}.yaml"
  cat >"${scene}" <<YAML
gravity: [0.0, 0.0, -9.81]
environment_damping: 0.0
integrator: ${integrator}
threads: ${run_threads}
time_step: ${time_step}
${iterations:+vbd_iterations: ${iterations}}
bodies:
  - {name: cloth, type: cloth, rows: ${n}, cols: ${n}, size: [1.0, 1.0], origin: [0.0, 0.0, 1.0],
     mass: 0.2, stiffness: 500, damping: 0.05, shear: {stiffness: 500, damping: 0.05},
     pinned: [0, $((n - 1))]}
YAML
  # shellcheck disable=SC2086  # MSS_RTF_NODE_ARGS is a list of words
  rosrun mass_spring_sim mass_spring_node __name:=mass_spring_node _scene:="${scene}" \
    _scene_dirs:="${TMP}" _markers_rate:=30.0 _state_rate:=100.0 _real_time_factor:=1.0 \
    ${MSS_RTF_NODE_ARGS:-} >"${TMP}/node${n}.log" 2>&1 &
  node_pid=$!
  pids+=("${node_pid}")
  for _ in $(seq 1 100); do rostopic list 2>/dev/null | grep -q /mass_spring_node/state && break; sleep 0.2; done
  "${ROOT}/scripts/node_rtf.py" --node /mass_spring_node --seconds "${SECONDS_PER_RUN}" \
    --label "cloth ${n}^2, ${integrator}${iterations:+ (${iterations} iterations)}, dt ${time_step}, ${run_threads} thread(s), target RTF 1, markers 30 Hz, state 100 Hz" \
    || { echo "[node_rtf] node log:"; tail -n 20 "${TMP}/node${n}.log"; }
  kill "${node_pid}" 2>/dev/null || true
  wait "${node_pid}" 2>/dev/null || true
done
echo "[node_rtf] load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
