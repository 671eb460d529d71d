"""The array types of the core: real arrays (SI values, float64 at run time; typed as any real
floating dtype, which is what numpy's operations are declared to return), masks, indices, eigenvalues.

scipy has no type information, so what it returns is ``Any``; a function that returns such a value
binds it to a typed name first (``result: Array = ...``), which is where mypy --strict takes its type."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.floating[Any]]
"""A real array of any shape (float64 at run time)."""

Mask = NDArray[np.bool_]
"""A boolean array, e.g. each sensor's validity."""

Index = NDArray[np.integer[Any]]
"""An array of integers, e.g. indices or the owner of each integration piece."""

Complex = NDArray[np.complexfloating[Any]]
"""A complex array, e.g. a frequency response."""

Eigenvalues = NDArray[np.inexact[Any]]
"""Eigenvalues (complex in general; numpy returns a real array when all are real)."""

Flags = Sequence[bool] | Mask
"""Per-sensor validity, as a list or as a mask."""
