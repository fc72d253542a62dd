#!/usr/bin/env bash
# The paper's four figures (README, "The paper's figures"): builds what is missing, then runs
# the node and the real rviz under a virtual display (Xvfb, always, so that every run has the
# same screen), performs each figure's interaction with the mouse (test/e2e/paper_figures.py),
# checks what each figure shows and writes FIGURE_DIR/fig1.png ... fig4.png.
#
#   scripts/paper_figures.sh [FIGURE_DIR]    (default docs/paper; panels, logs: output/paper/)
#   MSS_SKIP_INSTALL=1 ...                   build only, install nothing
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
cd "${ROOT}"
FIGURES="${1:-${ROOT}/docs/paper}"
scripts/setup.sh || exit 1
WS="${ROOT}/.ws"
set +u
# shellcheck disable=SC1091
source "${WS}/devel/setup.bash"
set -u
exec /usr/bin/python3 "${ROOT}/test/e2e/paper_figures.py" "${ROOT}/output/paper" \
  --figures "${FIGURES}"
