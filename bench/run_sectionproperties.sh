#!/usr/bin/env bash
# Side-by-side timing of the Python `sectionproperties` package on the seed square.
# Creates a virtual environment under bench/.venv (once), pip-installs sectionproperties into it, runs
# bench/sectionproperties_compare.py. Not part of the test suite (the README test command needs no Python).
#
# Usage: bench/run_sectionproperties.sh [--ours OURS.md] [--nu NU] [--max-elements N] [--runs R]
#   --ours: the output of `section-service bench` (release), to report time at matched error.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --upgrade pip
    "$venv/bin/python" -m pip install --quiet "sectionproperties>=3.3,<4"
fi
"$venv/bin/python" -c "import importlib.metadata as m, sys; print('sectionproperties', m.version('sectionproperties'), 'python', sys.version.split()[0])"
exec "$venv/bin/python" "$here/sectionproperties_compare.py" "$@"
