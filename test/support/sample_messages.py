"""Deterministic contents for every field of every movingmass_interfaces message.

Filled by introspection, so a field added to a .msg file is covered without touching the tests.
The tick number k travels in header.frame_id; header.stamp is left to the publisher's clock.
"""

from __future__ import annotations

import importlib
from typing import Any

import movingmass_interfaces.msg as mmsg
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

MESSAGE_TYPES = sorted(
    name for name in dir(mmsg) if isinstance(getattr(mmsg, name), type) and not name.startswith('_')
)


def _scalar(kind: str, k: int, i: int) -> Any:
    if kind in ('double', 'float'):
        return (k + 1) * 1e-3 + i * 0.25 - 1.0  # negative, fractional and distinct per element
    if kind == 'boolean':
        return (k + i) % 3 != 0
    if kind == 'string':
        return f's{k}-{i}-ü'  # non-ASCII on purpose
    if kind.startswith(('uint', 'int', 'octet')):
        bits = int(''.join(c for c in kind if c.isdigit()) or 8)
        return (k * 37 + i) % (2 ** min(bits, 31))
    raise TypeError(f'no sample for field type {kind!r}')


def _value(ftype: str, k: int, field_no: int) -> Any:
    if ftype == 'std_msgs/Header':
        return Header(stamp=Time(sec=0, nanosec=0), frame_id=f'k={k}')
    if ftype == 'builtin_interfaces/Time':
        return Time(sec=k + field_no, nanosec=(k * 1_000_003 + field_no) % 1_000_000_000)
    if ftype.startswith('sequence<'):
        inner = ftype[len('sequence<'):-1]
        n = (k + field_no) % 4 + 1  # variable length, never empty
        return [_scalar(inner, k, field_no * 10 + i) for i in range(n)]
    if '/' in ftype:
        pkg, name = ftype.split('/')
        raise TypeError(f'nested message {pkg}/{name} needs a sample rule')
    return _scalar(ftype, k, field_no)


def sample(type_name: str, k: int) -> Any:
    """The message of type ``type_name`` for tick ``k``, every field set."""
    cls = getattr(importlib.import_module('movingmass_interfaces.msg'), type_name)
    msg = cls()
    for field_no, (name, ftype) in enumerate(cls.get_fields_and_field_types().items()):
        setattr(msg, name, _value(ftype, k, field_no))
    return msg


def tick_of(msg: Any) -> int:
    """The k a sample was built for."""
    return int(msg.header.frame_id.removeprefix('k='))
