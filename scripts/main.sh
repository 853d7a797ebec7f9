#!/usr/bin/env bash
# Sets up (if needed) and runs the headline scenario -- one-leg balance, a 21 N s push, one
# recovery step (Sec. 5.1) -- and writes its logs, plots and Meshcat replay to
# out/balance_push/. Extra arguments go to `m2v2 simulate`.
source "$(dirname "$0")/env.sh"
exec "$PY" -m m2v2 simulate diagrams/balance_push.yaml --out out/balance_push --meshcat-html "$@"
