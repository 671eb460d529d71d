"""A watchdog for a test hung where pytest-timeout cannot reach it.

pytest-timeout interrupts a test with a signal, which Python handles only between bytecodes: a test hung
inside C++ is never interrupted (seen once here: a Fast DDS PDP deadlock, eProsima/Fast-DDS#6502, in a DDS
participant's teardown; CI would have waited out its 90 minutes). faulthandler's watchdog is a C thread
that needs no GIL: once a test's whole protocol (fixtures, call, a rerun) has run longer than twice
pytest-timeout's limit plus :data:`MARGIN_S`, it prints every thread's Python stack and ends the process
with exit 1 (pytest-xdist then reports the test as crashing its worker and starts another).
"""

import faulthandler

import pytest

MARGIN_S = 120.0
"""s beyond twice the per-test timeout (a real-time test may run twice, test/conftest.py)."""


class HangWatch:
    """The pytest plugin: arms faulthandler's watchdog around each test's protocol. The stacks go to the
    process's stderr as it was before pytest captured it (a captured one is lost with the process)."""

    def __init__(self, config: pytest.Config) -> None:
        capture = getattr(config.pluginmanager.getplugin('capturemanager'), '_global_capturing', None)
        err = getattr(capture, 'err', None)
        self.stderr_fd = getattr(err, 'targetfd_save', 2)    # pytest's dup of fd 2 (fd capture), else fd 2

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item, nextitem):
        limit = float(item.config.getini('timeout') or 300)
        faulthandler.dump_traceback_later(2 * limit + MARGIN_S, exit=True, file=self.stderr_fd)
        try:
            yield
        finally:
            faulthandler.cancel_dump_traceback_later()
