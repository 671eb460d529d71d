"""Reading the package's YAML input files (parameter files, scenarios, series plans) with one-line errors
that name the file, the line and the reason."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from movingmass_ros.errors import ConfigError


def read_yaml(path: Path | str, what: str) -> Any:
    """The YAML document in ``path`` (``what`` names it in the error).

    Raises:
        ConfigError: unreadable, not text (e.g. an image given by mistake), or not YAML; the message is one
            line with the file, the line of the first error and the parser's reason.
    """
    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as err:
        raise ConfigError(f'{path}: cannot read {what}: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise ConfigError(f'{path}: not a text file (byte {err.start} is not UTF-8): expected {what} in YAML') \
            from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' line {mark.line + 1}' if mark is not None else ''
        reason = getattr(err, 'problem', None) or str(err).splitlines()[0]
        raise ConfigError(f'{path}:{where} not valid YAML ({what}): {reason}') from None
