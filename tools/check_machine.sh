#!/usr/bin/env bash
# Check what the machine must provide before tools/setup.sh can build anything.
# Prints one line naming the first missing piece and how to install it, and exits 1; silent on success.
# Usage: tools/check_machine.sh PYTHON
set -u
py=${1:-python3}
fail() { echo "setup: $*" >&2; exit 1; }

command -v "$py" >/dev/null 2>&1 || fail "$py not found: install CPython 3.10-3.13 (apt-get install python3) or set PYTHON=/path/to/python3"
ver=$("$py" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null) || fail "$py does not run"
case "$ver" in
  3.10|3.11|3.12|3.13) ;;
  *) fail "$py is Python $ver; the ROS 2 Jazzy wheels need CPython 3.10-3.13: set PYTHON=/path/to/python3.11" ;;
esac
"$py" -c 'import venv, ensurepip' >/dev/null 2>&1 || fail "$py has no venv/ensurepip module: apt-get install python$ver-venv"
"$py" - <<'PY' >/dev/null 2>&1 || fail "Python headers (Python.h) for $py are missing: apt-get install python$ver-dev"
import os, sys, sysconfig
sys.exit(0 if os.path.isfile(os.path.join(sysconfig.get_paths()['include'], 'Python.h')) else 1)
PY
command -v cmake >/dev/null 2>&1 || fail "cmake not found: apt-get install cmake (3.16 or newer)"
cmv=$(cmake --version | sed -n 's/^cmake version \([0-9]*\)\.\([0-9]*\).*/\1 \2/p')
set -- $cmv
{ [ "${1:-0}" -gt 3 ] || { [ "${1:-0}" -eq 3 ] && [ "${2:-0}" -ge 16 ]; }; } || fail "cmake $1.$2 is too old: 3.16 or newer is needed (apt-get install cmake)"
command -v make >/dev/null 2>&1 || fail "make not found: apt-get install make"
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || fail "no C compiler (cc/gcc) found: apt-get install build-essential"
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || fail "no C++ compiler (c++/g++) found: apt-get install build-essential"
exit 0
