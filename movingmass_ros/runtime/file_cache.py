"""A file cache of computed results (the gain schedules, the truth maps): read when the file is there and
readable, else computed and stored, written beside its name and renamed into place, so processes filling
the cache at once never read half a file."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from movingmass_ros.errors import ConfigError

T = TypeVar('T')


def cached(path: Path, read: Callable[[Path], T | None], make: Callable[[], T], write: Callable[[T, Path], None],
           what: str) -> T:
    """``read(path)``, unless the file is missing, unreadable or ``read`` gives None; then ``make()``, stored
    with ``write(value, temporary path)`` and renamed to ``path``.

    Raises:
        ConfigError: the cache cannot be written (``what`` names it).
    """
    try:
        value = read(path)
        if value is not None:
            return value
    except (OSError, KeyError, ValueError):
        pass
    value = make()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f'{path.stem}.{os.getpid()}.tmp{path.suffix}')
        write(value, tmp)
        tmp.replace(path)
    except OSError as err:
        raise ConfigError(f'cannot write the {what} {path}: {err.strerror}') from None
    return value
