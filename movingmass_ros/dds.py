"""The Fast DDS profile every process of this package uses: ``config/fastdds.xml`` (faster discovery
of nodes that start late or are restarted; the file says what it changes and why).

Fast DDS reads the profile named by an environment variable when a process creates its first
participant, so :func:`use_profile` is called before ``rclpy.init`` (node ``main()``, sim-run's
observer, the player) and on the environment of the processes sim-run starts. A profile the user
has set already is left alone.
"""

from __future__ import annotations

from collections.abc import MutableMapping

from movingmass_ros.paths import share_dir

# Fast DDS 2.x (ROS 2 Jazzy) reads the first, Fast DDS 3.x the second.
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def profile_path() -> str:
    """The package's Fast DDS profile, ``config/fastdds.xml``."""
    return str(share_dir() / 'config' / 'fastdds.xml')


def use_profile(env: MutableMapping[str, str]) -> None:
    """Name the package's profile in ``env`` (e.g. ``os.environ``) unless one is named already."""
    if not any(env.get(name) for name in PROFILE_VARIABLES):
        for name in PROFILE_VARIABLES:
            env[name] = profile_path()
