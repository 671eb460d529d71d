"""The benchmark scripts (bench/) still import and parse their arguments: they run outside make test, so a
renamed function they use would otherwise break them unseen (bench/run.py and bench/realtime_preview.py
imported a function of run/launcher.py that had moved)."""

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / 'bench'


@pytest.mark.parametrize('script', sorted(p.name for p in BENCH.glob('*.py')))
def test_a_bench_script_answers_help(script):
    out = subprocess.run([sys.executable, str(BENCH / script), '--help'], capture_output=True, text=True,
                         timeout=120, cwd=BENCH.parent)
    assert out.returncode == 0 and 'usage' in out.stdout, f'{script} --help: exit {out.returncode}\n{out.stderr}'
