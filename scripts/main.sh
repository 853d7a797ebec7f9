#!/usr/bin/env bash
# Sets up (if needed) and runs the headline scenario; extra arguments go to `m2v2 simulate`.
source "$(dirname "$0")/env.sh"
exec "$PY" -m m2v2 simulate diagrams/stand.yaml --out out/stand --meshcat-html "$@"
