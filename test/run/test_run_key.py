"""A run's control-path key (launcher.RunKey) is in memory only: the node processes read it through the
descriptor they inherit, and nothing of it is on a disk during the run, after it, or after a crash."""

import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from movingmass_ros.auth import KEY_BYTES, load_key
from movingmass_ros.run.launcher import RunKey

READ_AND_WAIT = ('import sys; from movingmass_ros.auth import load_key; '
                 'sys.stdout.write(load_key(sys.argv[1]).hex() + "\\n"); sys.stdout.flush(); sys.stdin.read()')


def _files_holding(key: bytes, roots) -> list[str]:
    found = []
    for root in roots:
        for path in root.rglob('*'):
            if path.is_file() and not path.is_symlink():
                try:
                    if key in path.read_bytes():
                        found.append(str(path))
                except OSError:
                    pass
    return found


def test_a_child_reads_the_key_it_inherits_and_a_killed_run_leaves_no_copy(tmp_path):
    key = RunKey()
    secret = load_key(key.path)
    assert len(secret) == KEY_BYTES
    child = subprocess.Popen([sys.executable, '-c', READ_AND_WAIT, key.path], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, pass_fds=(key.fd,), cwd=tmp_path)
    try:
        assert child.stdout.readline().strip() == secret.hex(), 'the child read another key'
        assert Path(f'/proc/{child.pid}/fd/{key.fd}').read_bytes() == secret
    finally:
        child.send_signal(signal.SIGKILL)       # a crashed run
        child.wait(timeout=10)
    key.close()
    assert key.fd == -1
    runs = list(Path(tempfile.gettempdir()).glob('movingmass-run-*'))     # sim-run's run directories
    assert not _files_holding(secret, [tmp_path, *runs]), 'the key is on the disk'
