#!/usr/bin/env bash
# Sets up (if needed) and runs the whole test suite; extra arguments go to pytest.
source "$(dirname "$0")/env.sh"
exec "$PY" -m pytest "$@"
