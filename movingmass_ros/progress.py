"""Progress of long computations on stderr: one updating line on a terminal, a line per step otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Call with (done, total); prints ``label: done/total (elapsed)``.

    Args:
        label: what is being computed.
        stream: where to print (default stderr).
        enabled: False silences it (e.g. with --json piped into another program it stays on stderr anyway).
    """

    def __init__(self, label: str, stream: TextIO | None = None, enabled: bool = True) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.start = time.monotonic()
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())

    def __call__(self, done: int, total: int, detail: str = '') -> None:
        if not self.enabled:
            return
        text = f'{self.label}: {done}/{total}' + (f' {detail}' if detail else '') + \
            f' ({time.monotonic() - self.start:.1f} s)'
        if self.tty:
            self.stream.write('\r' + text + ('\n' if done >= total else ''))
        else:
            self.stream.write(text + '\n')
        self.stream.flush()
