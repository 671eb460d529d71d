#!/usr/bin/env bash
# The ros-python-wheels builds bake their build machine's Python paths (/opt/python/cpXY-cpXY/...)
# into share/<msg_pkg>/cmake/export_*__rosidl_generator_pyExport.cmake; cmake then refuses to
# generate ("includes non-existent path"). Rewrite them to this venv's include dir and site-packages.
# Idempotent; must run after every pip install that (re)installs a ROS message wheel.
# Usage: tools/fix_prefix.sh VENV
set -euo pipefail
V=${1:?usage: fix_prefix.sh VENV}
PYINC=$("$V/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
SITE=$("$V/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
grep -rlZ --include='*.cmake' '/opt/python/cp3' "$V/share" 2>/dev/null \
  | xargs -0 -r sed -i -E \
      -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/include/python3\.[0-9]+#${PYINC}#g" \
      -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/lib/python3\.[0-9]+/site-packages#${SITE}#g" || true
left=$( { grep -rl --include='*.cmake' '/opt/python' "$V/share" 2>/dev/null || true; } | wc -l)
[ "$left" -eq 0 ] || { echo "setup: $left cmake export files in $V/share still name /opt/python" >&2; exit 1; }
