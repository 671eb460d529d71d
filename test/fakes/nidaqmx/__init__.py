"""A stand-in for NI's nidaqmx package (the NI-DAQmx driver cannot be installed here).

It implements only what movingmass_ros.io.daq uses, with the same names and signatures, and logs
every call as a JSON line to $FAKE_NIDAQMX_LOG. Counter reads return the separations listed, one
per line, in $FAKE_NIDAQMX_SEPARATIONS (consumed as read).
"""

import json
import os
from pathlib import Path

from nidaqmx import constants  # noqa: F401  (nidaqmx.constants exists in the real package too)


def _log(**entry):
    path = os.environ.get('FAKE_NIDAQMX_LOG')
    if path:
        with Path(path).open('a') as f:
            f.write(json.dumps(entry) + '\n')


class _Chan:
    def __init__(self, name):
        self.name = name
        self.ci_two_edge_sep_first_term = ''
        self.ci_two_edge_sep_second_term = ''


class _AoChannels:
    def add_ao_voltage_chan(self, physical_channel, name_to_assign_to_channel='', min_val=-10.0, max_val=10.0):
        _log(call='add_ao_voltage_chan', channel=physical_channel, min=min_val, max=max_val)
        return _Chan(physical_channel)


class _CiChannels:
    def add_ci_two_edge_sep_chan(self, counter, name_to_assign_to_channel='', min_val=1e-6, max_val=1.0,
                                 units=None, first_edge=None, second_edge=None, custom_scale_name=''):
        _log(call='add_ci_two_edge_sep_chan', counter=counter, max=max_val, first=str(first_edge),
             second=str(second_edge))
        self.chan = _Chan(counter)
        return self.chan


class _Timing:
    def cfg_implicit_timing(self, sample_mode=None, samps_per_chan=1000):
        _log(call='cfg_implicit_timing', mode=str(sample_mode))


class Task:
    def __init__(self, new_task_name=''):
        self.ao_channels = _AoChannels()
        self.ci_channels = _CiChannels()
        self.timing = _Timing()
        _log(call='Task')

    def write(self, data, auto_start=False, timeout=10.0):
        _log(call='write', data=data)
        return 1

    def start(self):
        _log(call='start', terms=[getattr(self.ci_channels, 'chan', _Chan('')).ci_two_edge_sep_first_term,
                                  getattr(self.ci_channels, 'chan', _Chan('')).ci_two_edge_sep_second_term])

    def read(self, number_of_samples_per_channel=1, timeout=10.0):
        path = os.environ.get('FAKE_NIDAQMX_SEPARATIONS')
        if not path or not Path(path).exists():
            return []
        values = [float(line) for line in Path(path).read_text().splitlines() if line.strip()]
        Path(path).write_text('')
        return values

    def close(self):
        _log(call='close')
