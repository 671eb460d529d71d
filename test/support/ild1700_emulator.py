"""ILD1700 lasers emulated on pseudo-terminals for the tests that run the sensor driver: each sends its
2-byte values at about 2.5 kHz, scripted by a function of time, as the driver reads a real one over RS422."""

import os
import threading
import time
import tty


class Timeline:
    """The scripts' time: 0 until the driver is up (its first sample came), then seconds since then, so
    the driver's tare always sees the rest values however long its process takes to start."""

    start: float | None = None

    @classmethod
    def now(cls) -> float:
        return 0.0 if cls.start is None else time.monotonic() - cls.start


class Laser(threading.Thread):
    """An ILD1700 on a pseudo-terminal (``path`` is the device to open): ``script(t, i)`` gives the bytes of
    sample ``i`` at the scripts' time ``t`` (``clock``, default :meth:`Timeline.now`)."""

    def __init__(self, script, clock=Timeline.now):
        super().__init__(daemon=True)
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.path = os.ttyname(slave)
        self.slave = slave
        self.script = script
        self.clock = clock
        self.stop = threading.Event()

    def run(self):
        start = time.monotonic()
        sent = 0
        while not self.stop.is_set():
            due = int((time.monotonic() - start) * 2500)
            chunk = b''
            while sent < due:
                chunk += self.script(self.clock(), sent)
                sent += 1
            if chunk:
                os.write(self.master, chunk)
            time.sleep(0.002)
