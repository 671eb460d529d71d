"""The constants of nidaqmx that movingmass_ros uses."""

import enum


class TimeUnits(enum.Enum):
    SECONDS = 10364


class Edge(enum.Enum):
    RISING = 10280
    FALLING = 10171


class AcquisitionType(enum.Enum):
    CONTINUOUS = 10123


READ_ALL_AVAILABLE = -1
