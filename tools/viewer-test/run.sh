#!/usr/bin/env bash
# Run every viewer test: node unit tests, then the Chromium end-to-end test on
# a normal plan, a plan without checks, a handplan.plan/2 finger gait (34
# phases) and a 20 s x 1 kHz plan. Needs node, python3 and
# /usr/bin/chromium (installed from Debian's packages when missing).
#   bash tools/viewer-test/run.sh [--screenshot FILE]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"

if [ ! -x /usr/bin/chromium ]; then
  apt-get update -qq && apt-get install -y -qq chromium >/dev/null
fi
if [ ! -d node_modules/playwright-core ]; then
  npm ci --no-audit --no-fund --silent
fi

node --test "$here"/

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 make_plan.py "$work/plan.json"
python3 make_page.py "$work/plan.json" "$work/plan.html"
python3 make_plan.py "$work/big.json" --duration 20 --rate 1000 --interference
python3 make_page.py "$work/big.json" "$work/big.html"
python3 make_plan.py "$work/nochecks.json" --no-checks --duration 2 --rate 50
python3 make_page.py "$work/nochecks.json" "$work/nochecks.html"
python3 make_plan.py "$work/gait.json" --gait
python3 make_page.py "$work/gait.json" "$work/gait.html"

node e2e.mjs "$work/plan.html" "$@"
node e2e.mjs "$work/nochecks.html"
node e2e.mjs "$work/gait.html" --gait
node e2e.mjs "$work/big.html" --big
