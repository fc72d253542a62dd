#!/usr/bin/env bash
# The trade study: every reference problem under every integrator at exact halvings of T / n
# (mass_spring_trade, on one core), then diagrams and a summary:
#   docs/trade/trade.csv (+ .problems.csv, .orders.csv), docs/trade/<problem>.png,
#   docs/trade_study.md
# The tool exits 1 when a reference is not accurate enough (nothing is plotted), 3 when an order
# check fails (plotted, marked, and the script exits 3).
#
#   scripts/trade_study.sh [--quick]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
cd "${ROOT}"
scripts/setup.sh
mkdir -p docs/trade
rm -f docs/trade/trade.csv.descriptions
status=0
.ws/devel/lib/mass_spring_sim/mass_spring_trade --out docs/trade/trade.csv "$@" || status=$?
# 3: an order check failed; the files are complete and the summary marks it.
if [ "${status}" -ne 0 ] && [ "${status}" -ne 3 ]; then exit "${status}"; fi
python3 scripts/plot_trade.py docs/trade/trade.csv docs/trade docs/trade_study.md \
  --command "scripts/trade_study.sh${*:+ $*}" --commit "$(git rev-parse --short HEAD)"
exit "${status}"
