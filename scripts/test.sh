#!/usr/bin/env bash
# Sets up (if needed), lints, and runs the whole test suite; extra arguments go to pytest.
# One pytest worker per core (the closed-loop tests are single-threaded simulations); tests
# that share a module fixture carry an xdist_group mark and run on one worker. `-n 0` after
# this command runs everything in one process.
source "$(dirname "$0")/env.sh"
"$PY" -m ruff check --quiet .
exec "$PY" -m pytest -n auto --dist loadgroup "$@"
