# Sourced by main.sh and test.sh: use the active virtual environment, else make one in .venv,
# and install m2v2 (editable) with its test extras into it. Safe to run again: pip skips
# what is already installed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
if [ -z "${VIRTUAL_ENV:-}" ]; then
  if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
  fi
  PY=.venv/bin/python
else
  PY=python
fi
if ! "$PY" -c "import m2v2, pydrake, shapely, pytest, hypothesis, xdist, nbclient, ruff" 2>/dev/null \
   || [ pyproject.toml -nt .venv/.m2v2-installed ]; then
  "$PY" -m pip install --quiet --upgrade pip
  "$PY" -m pip install --quiet -e ".[test]"
  mkdir -p .venv && touch .venv/.m2v2-installed
fi
export MPLBACKEND=Agg
