"""movingmass_ros: active vibration control of a beam under moving masses (ROS 2 Jazzy).

The numerics (``movingmass_ros.core``) import numpy and scipy only; the ROS 2 shell lives in
``movingmass_ros.nodes``. See README.md for the map of the package.
"""

import os
from importlib.metadata import PackageNotFoundError, version

# The matrices here are small (at most 51 x 51): a BLAS thread pool only costs time, and OpenBLAS's
# idle threads spin, so a 0.1 ms control step took up to 4.6 ms (bench/run.py). One thread, unless
# the user chose otherwise; this runs before anything of ours imports numpy.
for _var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

try:
    __version__ = version('movingmass_ros')
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = '0+unknown'

__all__ = ['__version__']
