#!/usr/bin/env bash
# Regenerate requirements/constraints.txt from a fresh venv built from requirements/*.txt alone.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
"${PYTHON:-python3}" -m venv "$tmp/v"
"$tmp/v/bin/pip" install -q -r requirements/setup.txt -r requirements/build.txt -r requirements/ros.txt -r requirements/python.txt -r requirements/test.txt
{ echo "# Full lock of the venv (pip freeze of a fresh 'make setup'); regenerate with tools/lock.sh."
  "$tmp/v/bin/pip" freeze --exclude-editable; } > requirements/constraints.txt
rm -rf "$tmp"
echo "requirements/constraints.txt: $(grep -vc '^#' requirements/constraints.txt) pins"
