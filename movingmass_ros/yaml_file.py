"""Reading the package's YAML input files (scenarios, series plans) with errors that name the file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from movingmass_ros.errors import ConfigError


def read_yaml(path: Path | str, what: str) -> Any:
    """The YAML document in ``path`` (``what`` names it in the error).

    Raises:
        ConfigError: unreadable or not YAML.
    """
    try:
        return yaml.safe_load(Path(path).read_text())
    except OSError as err:
        raise ConfigError(f'{path}: cannot read {what}: {err.strerror}') from None
    except yaml.YAMLError as err:
        raise ConfigError(f'{path}: not valid YAML: {err}') from None
