#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the default scene (config/cloth.yaml).
#   - with a display ($DISPLAY set): the ROS node and rviz (roslaunch mass_spring_sim cloth.launch);
#   - without one: the same under a virtual display, scripted, with pictures and a bag in output/.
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
export MSS_SETUP="${WS}/devel/setup.bash"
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

# No display: the same node and rviz under a virtual display (Xvfb), a short scripted session
# (drag a corner, pin it, cut a slit), screenshots, an animation and a bag, in output/.
exec scripts/main_headless.sh "${ROOT}/output" "${SCENE}"
