"""The Linux process controls (prctl(2)) the package's child processes use: a signal when the parent dies, a
name for ps and top, and adopting orphaned descendants (a child subreaper)."""

from __future__ import annotations

import ctypes
import ctypes.util
import os

PDEATHSIG = 1           # linux/prctl.h: PR_SET_PDEATHSIG, a signal for this process when its parent dies
NAME = 15               # PR_SET_NAME: the name ps and top show (15 bytes)
CHILD_SUBREAPER = 36    # PR_SET_CHILD_SUBREAPER: orphaned descendants become this process's children


def prctl(option: int, value: int | bytes) -> None:
    """prctl(option, value).

    Raises:
        OSError: the kernel refused it.
    """
    libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
    if libc.prctl(option, value, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), f'prctl({option}, {value!r})')


def die_with(parent: int, sig: int) -> bool:
    """``sig`` to this process when its parent dies; False if ``parent`` is no longer its parent (it died
    before the call could take effect)."""
    prctl(PDEATHSIG, sig)
    return os.getppid() == parent
