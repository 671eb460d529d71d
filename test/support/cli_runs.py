"""`movingmass` commands as the tests run them: child processes, in a given environment."""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path


def movingmass(env, *args, timeout=600, check=True):
    """Run ``python -m movingmass_ros.cli ARGS``; the CompletedProcess (exit 0 asserted with ``check``)."""
    res = subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', *map(str, args)], env=env, capture_output=True,
                         text=True, timeout=timeout, check=False)
    if check:
        assert res.returncode == 0, res.stderr[-2000:]
    return res


def sim_run(env, runs_root: Path, *args):
    """``movingmass sim-run ARGS --json`` with bags under ``runs_root`` and the run directory (parameters,
    node logs) beside it, where pytest cleans up; its JSON result."""
    runs_root.parent.mkdir(parents=True, exist_ok=True)
    run_dir = tempfile.mkdtemp(prefix='run-', dir=runs_root.parent)
    cache = ['--schedule-cache', os.environ['MOVINGMASS_TEST_SCHEDULE_CACHE']] \
        if os.environ.get('MOVINGMASS_TEST_SCHEDULE_CACHE') else []      # the session's schedules (conftest)
    return json.loads(movingmass(env, 'sim-run', '--runs-root', runs_root, '--run-dir', run_dir, *cache, *args,
                                 '--json').stdout)
