#!/usr/bin/env bash
# The trade study: every reference problem under every integrator at several time steps
# (mass_spring_trade, a few minutes on two cores), then work-precision diagrams and a summary:
#   docs/trade/trade.csv, docs/trade/<problem>.png, docs/trade_study.md
#
#   scripts/trade_study.sh [--quick]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
cd "${ROOT}"
scripts/setup.sh
mkdir -p docs/trade
.ws/devel/lib/mass_spring_sim/mass_spring_trade --out docs/trade/trade.csv "$@"
python3 scripts/plot_trade.py docs/trade/trade.csv docs/trade docs/trade_study.md \
  --command "scripts/trade_study.sh $*"
