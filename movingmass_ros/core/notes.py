"""What the core says for a person to read: a note is a log level and a sentence; a node logs it as it is."""

from __future__ import annotations

from typing import Literal

Level = Literal['info', 'warning', 'error']
Note = tuple[Level, str]
