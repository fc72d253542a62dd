#!/usr/bin/env bash
# End-to-end test with the real rviz under Xvfb (test/e2e/test_rviz_e2e.py); writes
# OUTDIR/e2e-rviz.xml (JUnit) and OUTDIR/e2e-rviz/ (screenshots, logs).
#
#   test/e2e/run_e2e.sh OUTDIR [WORKSPACE_SETUP_BASH]
#   MSS_SETUP=... : the workspace's devel/setup.bash (default: .ws/devel/setup.bash of the checkout)
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
OUT="${1:-${MSS_E2E_RESULTS:-}}"
if [ -z "${OUT}" ]; then
  echo "usage: test/e2e/run_e2e.sh OUTDIR [WORKSPACE_SETUP_BASH]" >&2
  exit 2
fi
SETUP="${2:-${MSS_SETUP:-${ROOT}/.ws/devel/setup.bash}}"
set +u
# shellcheck disable=SC1090
source "${SETUP}" || { echo "cannot source ${SETUP}" >&2; exit 2; }
set -u
# A hard stop in case the test itself hangs: its own budget is under 3 minutes.
exec timeout -k 10 175 nice /usr/bin/python3 "${ROOT}/test/e2e/test_rviz_e2e.py" "${OUT}"
