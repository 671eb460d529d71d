"""Reading the lasers' serial ports in background threads (pyserial).

One thread per port reads whatever bytes are there, decodes them and queues the values; the
node's 15 ms timer collects them. A port that fails (unplugged, I/O error) stops its thread and
reports the error; the node marks that sensor invalid.
"""

from __future__ import annotations

import threading
from collections import deque

import serial

from movingmass_ros.errors import DeviceError
from movingmass_ros.io.ild1700 import Decoder


class LaserPort:
    """A laser on a serial port.

    Args:
        port: device path, e.g. /dev/ttyUSB0.
        baud: baud rate (ILD1700 default 115200).

    Raises:
        DeviceError: the port cannot be opened.
    """

    def __init__(self, port: str, baud: int) -> None:
        self.port = port
        try:
            self._serial = serial.Serial(port, baudrate=baud, timeout=0.02)
        except (serial.SerialException, OSError, ValueError) as err:
            raise DeviceError(f'laser port {port}: cannot open at {baud} baud: {err}') from None
        self.decoder = Decoder()
        self._values: deque[int] = deque()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.error = ''
        self._thread = threading.Thread(target=self._run, name=f'laser {port}', daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._serial.read(max(1, self._serial.in_waiting))
            except (serial.SerialException, OSError) as err:
                self.error = f'laser port {self.port}: {err}'
                return
            if data:
                values = self.decoder.feed(data)
                with self._lock:
                    self._values.extend(values)

    def drain(self) -> list[int]:
        """The values received since the last call."""
        with self._lock:
            out = list(self._values)
            self._values.clear()
        return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._serial.close()
