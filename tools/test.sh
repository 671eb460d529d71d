#!/usr/bin/env bash
# make test: the suite in two phases. First every test whose verdict a loaded machine cannot change
# (numerics, lockstep graphs, bags, CLI), on TEST_JOBS pytest-xdist workers (default 2, one per core);
# then the tests marked `realtime` (66.7 Hz wall-clock runs, ticks to 0 V), one at a time on an
# otherwise idle machine. Arguments go to both phases (e.g. a file, -k EXPR); a phase that the
# arguments leave without a test counts as passed unless both are empty.
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${VENV:-.venv}/bin/python
"$PY" -m pytest -n "${TEST_JOBS:-2}" --dist loadfile --no-loadscope-reorder -m "not realtime" "$@"
first=$?
# Phase 1 writes about half a GB (the colcon build's venv and workspace, bags): flush it now, so its
# writeback does not run beside the real-time tests.
sync
"$PY" -m pytest -m realtime "$@"
second=$?
if [ "$first" -eq 5 ] && [ "$second" -eq 5 ]; then exit 5; fi      # 5: pytest selected no test
[ "$first" -eq 5 ] && first=0
[ "$second" -eq 5 ] && second=0
[ "$first" -ne 0 ] && exit "$first"
exit "$second"
