"""Output and input devices behind small protocols: the shaker's analog output and the light gates.

Backends are looked up in tables, as rosbags does for its storage plugins. ``nidaqmx`` is an
optional dependency (NI-DAQmx runtime on the rig's controller); it is imported only when that
backend is chosen, so the package works without it.
"""

from __future__ import annotations

import importlib
from typing import Any, Protocol

from movingmass_ros.errors import DeviceError


def _nidaqmx() -> Any:
    try:
        return importlib.import_module('nidaqmx')
    except ImportError:
        raise DeviceError('backend nidaqmx: the nidaqmx package is not installed (pip install nidaqmx, plus the '
                          'NI-DAQmx runtime on the rig)') from None


class VoltageOutput(Protocol):
    """The amplifier input of the shaker."""

    name: str

    def write(self, voltage_v: float) -> None: ...

    def close(self) -> None: ...


class SimOutput:
    """No device: the node publishes the voltage, which sim_plant integrates."""

    name = 'sim'

    def __init__(self, limit_v: float, channel: str = '') -> None:
        self.limit_v = limit_v

    def write(self, voltage_v: float) -> None:
        pass

    def close(self) -> None:
        pass


class NidaqmxOutput:
    """An NI-DAQmx analog output channel, written on demand (one value per control tick).

    Raises:
        DeviceError: nidaqmx missing, or the channel cannot be created or written.
    """

    name = 'nidaqmx'

    def __init__(self, limit_v: float, channel: str) -> None:
        nidaqmx = _nidaqmx()
        try:
            self._task = nidaqmx.Task()
            self._task.ao_channels.add_ao_voltage_chan(channel, min_val=-limit_v, max_val=limit_v)
            self._task.write(0.0, auto_start=True)
        except Exception as err:
            raise DeviceError(f'analog output {channel}: {err}') from None

    def write(self, voltage_v: float) -> None:
        try:
            self._task.write(float(voltage_v), auto_start=True)
        except Exception as err:
            raise DeviceError(f'analog output: {err}') from None

    def close(self) -> None:
        try:
            self._task.write(0.0, auto_start=True)
        finally:
            self._task.close()


OUTPUTS: dict[str, type] = {'sim': SimOutput, 'nidaqmx': NidaqmxOutput}


class GateInput(Protocol):
    """Gate pulses from digital inputs: ``poll(now_s)`` returns (gate, time) pairs since the last call."""

    def poll(self, now_s: float) -> list[tuple[int, float]]: ...

    def close(self) -> None: ...


class NidaqmxGates:
    """Both gates on one counter in two-edge-separation mode: the counter times gate 1 -> gate 2 in
    hardware; each measurement arrives when gate 2 fires, so gate 2 is stamped with the time the
    measurement is read and gate 1 that time minus the measured separation.

    Args:
        counter: e.g. cDAQ1Mod1/ctr0.
        terminals: (gate 1, gate 2) input terminals, e.g. (/cDAQ1Mod1/PFI0, /cDAQ1Mod1/PFI1).
        max_separation_s: longest gate-to-gate time accepted by the counter.

    Raises:
        DeviceError: nidaqmx missing or the counter cannot be configured.
    """

    def __init__(self, counter: str, terminals: tuple[str, str], max_separation_s: float) -> None:
        nidaqmx = _nidaqmx()
        from nidaqmx import constants

        try:
            self._task = nidaqmx.Task()
            chan = self._task.ci_channels.add_ci_two_edge_sep_chan(
                counter, min_val=1e-6, max_val=max_separation_s, units=constants.TimeUnits.SECONDS,
                first_edge=constants.Edge.RISING, second_edge=constants.Edge.RISING)
            chan.ci_two_edge_sep_first_term, chan.ci_two_edge_sep_second_term = terminals
            self._task.timing.cfg_implicit_timing(sample_mode=constants.AcquisitionType.CONTINUOUS)
            self._task.start()
        except Exception as err:
            raise DeviceError(f'gate counter {counter}: {err}') from None
        self._all = constants.READ_ALL_AVAILABLE

    def poll(self, now_s: float) -> list[tuple[int, float]]:
        try:
            separations = self._task.read(number_of_samples_per_channel=self._all, timeout=0.0)
        except Exception as err:
            raise DeviceError(f'gate counter: {err}') from None
        out: list[tuple[int, float]] = []
        for dt in separations:
            out += [(0, now_s - float(dt)), (1, now_s)]
        return out

    def close(self) -> None:
        self._task.close()
