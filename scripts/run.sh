#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the default scene (config/cloth.yaml).
#   - with a display ($DISPLAY set): the ROS node and rviz (roslaunch mass_spring_sim cloth.launch);
#   - without one: the scene runs headless, and its results and a picture go to output/.
#
#   scripts/run.sh [SCENE.yaml]
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
cd "${ROOT}"
scripts/setup.sh || exit 1

SCENE="${1:-${ROOT}/config/cloth.yaml}"
WS="${ROOT}/.ws"
BIN="${WS}/devel/lib/mass_spring_sim"
export ROS_HOME="${WS}/ros_home"
mkdir -p "${ROS_HOME}"
set +u
# shellcheck disable=SC1091
source "${WS}/devel/setup.bash"
set -u

if [ -n "${DISPLAY:-}" ] && command -v rviz >/dev/null 2>&1 && [ -x "${BIN}/mass_spring_node" ]; then
  echo "[run] starting the node and rviz on ${SCENE} (Ctrl-C to stop)"
  exec roslaunch mass_spring_sim cloth.launch scene:="${SCENE}"
fi

OUT="${ROOT}/output"
mkdir -p "${OUT}"
name="$(basename "${SCENE}" .yaml)"
echo "[run] no display: running ${name} headless for 5 s of simulated time"
"${BIN}/mass_spring_run" "${SCENE}" --duration 5 \
  --trajectory "${OUT}/${name}_trajectory.csv" --every 200 \
  --final "${OUT}/${name}_final.csv" | tee "${OUT}/${name}_summary.json"
rc=${PIPESTATUS[0]}
python3 scripts/render_trajectory.py "${OUT}/${name}_trajectory.csv" "${OUT}/${name}.png" \
  --title "${name}: $(basename "${SCENE}")"
echo "[run] results in output/: ${name}_summary.json, ${name}_trajectory.csv, ${name}_final.csv, ${name}.png"
exit ${rc}
