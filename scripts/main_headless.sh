#!/usr/bin/env bash
# The main job without a display: the default cloth with the node and the real rviz under Xvfb,
# a scripted grab / drag / pin / cut through the node's services, a bag of ~state and ~events,
# screenshots of rviz and an animated GIF (scripts/main_headless.py).
#
#   scripts/main_headless.sh [OUTDIR [SCENE.yaml]]      (OUTDIR default: output/ of the checkout)
#   MSS_SETUP=... : the workspace's devel/setup.bash (default: .ws/devel/setup.bash of the checkout)
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
OUT="${1:-${ROOT}/output}"
SETUP="${MSS_SETUP:-${ROOT}/.ws/devel/setup.bash}"
set +u
# shellcheck disable=SC1090
source "${SETUP}" || { echo "cannot source ${SETUP}" >&2; exit 2; }
set -u
exec timeout -k 10 150 nice /usr/bin/python3 "${ROOT}/scripts/main_headless.py" "${OUT}" "${@:2}"
