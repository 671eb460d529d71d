"""Exceptions of movingmass_ros. Each extends the builtin it refines, so callers may catch either.

Messages name the bad value, what was expected and the unit, e.g.
``controller.r_weight = -1.0: expected > 0``.
"""


class MovingMassError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(MovingMassError, ValueError):
    """A parameter file or parameter value is malformed, missing or out of range."""


class ModelError(MovingMassError, ValueError):
    """The model cannot be built or used as asked (e.g. an ill-conditioned sensor layout)."""


class BagError(MovingMassError, OSError):
    """A bag cannot be written, read or recovered."""


class DeviceError(MovingMassError, OSError):
    """A sensor, DAQ or amplifier backend failed."""
