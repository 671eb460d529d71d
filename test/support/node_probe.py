"""A stand-in node module for the node server's tests: ``main(argv)`` reports what its process was given."""

import json
import os
import sys
import time
from pathlib import Path


def main(argv):
    """Print argv, an environment variable, its parent, its name and the passed descriptor's text; sleep if asked;
    exit with the code asked for."""
    fd = int(os.environ.get('PROBE_FD', '-1'))
    passed = os.pread(fd, 100, 0).decode() if fd >= 0 else ''
    print(json.dumps({'argv': argv, 'probe': os.environ.get('PROBE'), 'ppid': os.getppid(),
                      'comm': Path('/proc/self/comm').read_text().strip(), 'passed': passed,
                      'numpy_loaded': 'numpy' in sys.modules}), flush=True)
    time.sleep(float(os.environ.get('PROBE_SLEEP', '0')))
    return int(os.environ.get('PROBE_EXIT', '0'))
