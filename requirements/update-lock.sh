#!/usr/bin/env bash
# Rewrite requirements/lock.txt: the exact version of every package that a
# fresh venv gets today for `pip install -e '.[test,dev]'` (cageopt itself left out).
# Run from anywhere: bash requirements/update-lock.sh   (a few minutes: a full install)
# Then run the tests against the new lock (bash .ci/run) before committing it.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
"$python" -m venv "$scratch/venv"
# A machine-wide pip constraints file (PIP_CONSTRAINT or pip.conf `constraint`)
# must not shape the lock: /dev/null replaces it for these two commands.
export PIP_CONSTRAINT=/dev/null
"$scratch/venv/bin/pip" install -q -e '.[test,dev]'
{
    echo "# Exact versions that CI tests: pip install -e '.[test]' -c requirements/lock.txt"
    echo "# (and the dev extra's: pip install -e '.[test,dev]' -c requirements/lock.txt)"
    echo "# Made by requirements/update-lock.sh with $("$scratch/venv/bin/python" --version)" \
         "on $(date -u +%Y-%m-%d); pyproject.toml keeps the ranges."
    "$scratch/venv/bin/pip" freeze --exclude-editable --all \
        | grep -v '^#' | grep -viE '^(cageopt|pip|setuptools|wheel)[ =@]' | LC_ALL=C sort -f
} > requirements/lock.txt.new
mv requirements/lock.txt.new requirements/lock.txt
echo "requirements/lock.txt: $(grep -vc '^#' requirements/lock.txt) packages"
