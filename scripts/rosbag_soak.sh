#!/usr/bin/env bash
# rosbag records the node's ~state for DURATION seconds (default 300: five minutes) and the test
# checks that no header.seq is missing and that the node kept its ~state rate (rostest
# rosbag.test, test/ros/test_rosbag.py; CI runs the same test for 30 s). Prints the figures.
# Needs the workspace built (scripts/setup.sh). The bag (about 2 MB per second on the default
# cloth) is written to a temporary directory and removed afterwards.
#
#   scripts/rosbag_soak.sh [DURATION]
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
DURATION="${1:-300}"
case "${DURATION}" in
  '' | *[!0-9.]*) echo "usage: scripts/rosbag_soak.sh [DURATION in seconds]" >&2; exit 2 ;;
esac
WS="${ROOT}/.ws"
if [ ! -f "${WS}/devel/setup.bash" ]; then
  echo "no workspace in .ws: run scripts/setup.sh first" >&2
  exit 2
fi
set +u
# shellcheck disable=SC1091
source "${WS}/devel/setup.bash"
set -u
export ROS_HOME="${ROS_HOME:-${WS}/ros_home}"
mkdir -p "${ROS_HOME}"
log="$(mktemp)"
rc=0
rostest --text mass_spring_sim rosbag.test duration:="${DURATION}" > "${log}" 2>&1 || rc=$?
grep -E "^\[rosbag\]|RESULT|FAILURE|Error" "${log}" || true
rm -f "${log}"
exit ${rc}
