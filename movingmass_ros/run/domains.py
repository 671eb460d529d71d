"""DDS domains claimed machine-wide, so that two runs (or two test suites) on one machine never share one.

A run in a domain another graph uses receives that graph's messages: refused by their tags (another key),
but counted among the matched publishers a lockstep plant waits for. A claim is an exclusive ``flock`` on
``<tmp>/movingmass-dds-domains/<id>.lock``, held while the claiming process keeps it (so a killed run's
claim ends with it) and re-entrant within the process (a test that holds its domain may start a run in it).
Fast DDS's default port mapping allows domains 0-232; 1-232 are handed out.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import tempfile
from collections.abc import Iterator
from pathlib import Path

from movingmass_ros.errors import MovingMassError

FIRST, LAST = 1, 232
DIRECTORY = Path(tempfile.gettempdir()) / 'movingmass-dds-domains'
_held: dict[int, tuple[int, int]] = {}      # domain -> (lock file descriptor, claims in this process)


class DomainBusyError(MovingMassError, RuntimeError):
    """A DDS domain is in use by another process on this machine, or none is free."""


def _lock_path(domain: int) -> Path:
    DIRECTORY.mkdir(mode=0o777, parents=True, exist_ok=True)
    return DIRECTORY / f'{domain}.lock'


def claim(domain: int) -> bool:
    """Claim ``domain`` for this process (again, if it holds it already); False if another process holds it."""
    if domain in _held:
        fd, count = _held[domain]
        _held[domain] = (fd, count + 1)
        return True
    fd = os.open(_lock_path(domain), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return False
    _held[domain] = (fd, 1)
    return True


def release(domain: int) -> None:
    """Give up one claim of ``domain`` (the lock goes with the last)."""
    fd, count = _held[domain]
    if count > 1:
        _held[domain] = (fd, count - 1)
        return
    del _held[domain]
    os.close(fd)


def in_use(domain: int) -> bool:
    """Whether another process holds ``domain`` now (this process's own claims do not count)."""
    if domain in _held:
        return False
    if not claim(domain):
        return True
    release(domain)
    return False


def pick() -> int:
    """A free domain, claimed (release it when the run ends), chosen at random among the free ones.

    Raises:
        DomainBusyError: every domain is in use.
    """
    candidates = list(range(FIRST, LAST + 1))
    random.SystemRandom().shuffle(candidates)
    for domain in candidates:
        if domain not in _held and claim(domain):
            return domain
    raise DomainBusyError(f'every DDS domain {FIRST}-{LAST} is in use on this machine')


@contextlib.contextmanager
def claimed(domain: int | None = None) -> Iterator[int]:
    """``with claimed(domain) as d``: ``domain`` (None: a free one, :func:`pick`) claimed while the block runs.

    Raises:
        DomainBusyError: ``domain`` is in use by another process on this machine, or none is free.
    """
    if domain is None:
        domain = pick()
    elif not claim(domain):
        raise DomainBusyError(f'DDS domain {domain} is in use by another run on this machine: choose another')
    try:
        yield domain
    finally:
        release(domain)
