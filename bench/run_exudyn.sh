#!/usr/bin/env bash
# Side-by-side peer run: the four-bar mechanism in Exudyn (PyPI `exudyn`), same mesh and accuracy
# target as scenes/four-bar.json. Creates a venv under bench/.venv on first use.
#   bash bench/run_exudyn.sh            # runs bench/exudyn_four_bar.py, prints a table row
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --upgrade pip
  "$venv/bin/pip" install --quiet "exudyn==1.13.6" numpy
fi
"$venv/bin/python" "$here/exudyn_four_bar.py" "$@"
