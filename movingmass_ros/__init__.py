"""movingmass_ros: active vibration control of a beam under moving masses (ROS 2 Jazzy).

The numerics (``movingmass_ros.core``) import numpy and scipy only; the ROS 2 shell lives in
``movingmass_ros.nodes``. See README.md for the map of the package.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version('movingmass_ros')
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = '0+unknown'

__all__ = ['__version__']
