#!/usr/bin/env bash
# Sets up (if needed), lints, and runs the whole test suite; extra arguments go to pytest.
source "$(dirname "$0")/env.sh"
"$PY" -m ruff check --quiet .
exec "$PY" -m pytest "$@"
