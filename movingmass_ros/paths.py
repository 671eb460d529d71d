"""Where the package's shared files (config/, launch/) are.

On a colcon install they are in ``<prefix>/share/movingmass_ros`` (found through the ament index);
in the project's venv the package is installed in editable mode and they are in the source tree.
"""

from pathlib import Path

from movingmass_ros.errors import ConfigError

PACKAGE = 'movingmass_ros'
_SOURCE_TREE = Path(__file__).resolve().parent.parent


def share_dir() -> Path:
    """The directory that holds ``config/`` and ``launch/``.

    Raises:
        ConfigError: neither an installed share directory nor a source tree was found.
    """
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE))
    except (ImportError, LookupError, OSError):  # not installed by colcon / AMENT_PREFIX_PATH unset
        pass
    if (_SOURCE_TREE / 'package.xml').is_file() and (_SOURCE_TREE / 'config').is_dir():
        return _SOURCE_TREE
    raise ConfigError(f'no share directory of {PACKAGE}: not in the ament index and no source tree '
                      f'at {_SOURCE_TREE}')


def default_config() -> Path:
    """The rig's default parameter file, ``config/rig.yaml``."""
    return share_dir() / 'config' / 'rig.yaml'
