"""A server of node processes: a process that has imported rclpy, numpy, scipy and every node module once,
and forks each node's process from itself, so a graph's six processes do not each spend their first 0.7 s
importing them (sim-run, series, the benchmarks and the tests start graphs through it; ``ros2 run`` and
``ros2 launch`` on a rig start their nodes as always).

The server never initializes ROS or starts a thread, so a fork of it is as clean as a fresh interpreter that
has imported those modules. A node process is forked twice (the server's child forks it and exits), and the
process that asked for it has made itself a child subreaper (``PR_SET_CHILD_SUBREAPER``), so the node
becomes that process's own child: it waits for it and reads its exit code as for any child, and the node
gets SIGTERM when that process dies (``PR_SET_PDEATHSIG``), as a spawned node does.

A request (over a Unix socket, with the descriptors in SCM_RIGHTS): the module whose ``main(argv)`` runs,
its argv, its environment, the log to write stdout and stderr to, and descriptors to keep at their numbers
(the run's key). The answer: the node's pid.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib
import inspect
import json
import linecache
import os
import select
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from movingmass_ros.runtime.prctl import CHILD_SUBREAPER, NAME, PDEATHSIG, die_with, prctl

_MAX_REQUEST = 1 << 20
_MAX_FDS = 16
_REPARENT_S = 5.0


def _keep_only(fds: Sequence[int]) -> None:
    """Close every descriptor but 0, 1, 2 and ``fds``."""
    keep = {0, 1, 2, *fds}
    for entry in Path('/proc/self/fd').iterdir():
        fd = int(entry.name)
        if fd not in keep:
            with contextlib.suppress(OSError):
                os.close(fd)


def _run_node(request: Mapping[str, Any], fds: Sequence[int]) -> None:
    """In the node's process: its descriptors, environment and parent set, its ``main`` run; never returns."""
    code = 1
    try:
        log, passed = fds[0], fds[1:]
        high = [os.dup(fd) for fd in passed]                 # out of the way of the numbers they go to
        os.dup2(log, 1)
        os.dup2(log, 2)
        targets = list(request['fds'])
        for fd, target in zip(high, targets, strict=True):
            os.dup2(fd, target, inheritable=True)
        _keep_only(targets)
        os.environ.clear()
        os.environ.update(request['env'])
        deadline = time.monotonic() + _REPARENT_S
        while os.getppid() != request['reaper']:             # the server's child has not exited yet
            if time.monotonic() > deadline:
                raise RuntimeError(f'not adopted by {request["reaper"]} within {_REPARENT_S:g} s')
            time.sleep(0.001)
        if not die_with(request['reaper'], signal.SIGTERM):     # it died meanwhile
            os._exit(1)
        prctl(NAME, request['name'].encode()[:15])  # what ps and top show (its command line is the server's)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        sys.argv = list(request['argv'])
        result = importlib.import_module(request['module']).main(list(request['argv']))
        code = int(result or 0)
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else 1
    except BaseException:
        traceback.print_exc()
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)


def _serve(conn: socket.socket) -> None:
    """One request: fork the node (twice, so it is adopted by the asker) and answer its pid."""
    data, fds, _flags, _addr = socket.recv_fds(conn, _MAX_REQUEST, _MAX_FDS)
    request = json.loads(data)
    read, write = os.pipe()
    middle = os.fork()
    if middle == 0:
        os.close(read)
        node = os.fork()
        if node == 0:
            os.close(write)
            _run_node(request, fds)
        os.write(write, struct.pack('<i', node))
        os._exit(0)
    os.close(write)
    for fd in fds:
        os.close(fd)
    os.waitpid(middle, 0)
    pid = struct.unpack('<i', os.read(read, 4))[0]
    os.close(read)
    conn.sendall(json.dumps({'pid': pid}).encode())


def _warm() -> None:
    """What every node process would do first on its own, done once here (80-130 ms of CPU a node measured):
    the type support of every message and service type imported (rclpy loads it when a node first publishes or
    subscribes to a type), inspect's table of each module's file (rclpy's logger asks inspect for the module of
    the caller of its first message, which walks every module imported) and the package's sources in linecache
    (the caller's lines). Neither starts a thread nor touches ROS."""
    from rclpy.type_support import check_for_type_support
    for name, module in list(sys.modules.items()):
        if module is not None and name.rsplit('.', 1)[-1] in ('msg', 'srv'):
            for value in list(vars(module).values()):
                if isinstance(value, type) and hasattr(value, '_TYPE_SUPPORT'):
                    check_for_type_support(value)
    inspect.getframeinfo(sys._getframe())
    for name, module in list(sys.modules.items()):
        source = getattr(module, '__file__', None)
        if name.startswith('movingmass_ros.') and source:
            linecache.getlines(source)


def main(argv: list[str] | None = None) -> int:
    """``python -m movingmass_ros.runtime.node_server SOCKET MODULE...``: import the modules, say 'ready' on
    stdout, serve until the asker closes our standard input or dies."""
    path, *modules = (argv if argv is not None else sys.argv)[1:]
    prctl(PDEATHSIG, signal.SIGTERM)
    for module in modules:
        importlib.import_module(module)
    _warm()
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(path)
    server.listen(16)
    sys.stdout.write(f'ready: {len(modules)} modules\n')       # the asker reads it: the imports are done
    sys.stdout.flush()
    while True:
        if sys.stdin in select.select([server, sys.stdin], [], [])[0]:
            return 0                                          # end of file: the asker is done
        conn, _ = server.accept()
        with conn:
            _serve(conn)


class ForkedNode:
    """A node process this process adopted, handled as a ``subprocess.Popen``: ``pid``, ``returncode``,
    ``poll``, ``wait`` (raises ``subprocess.TimeoutExpired``), ``send_signal``, ``kill``."""

    def __init__(self, pid: int, name: str) -> None:
        self.pid = pid
        self.name = name
        self.returncode: int | None = None
        self._exited = os.pidfd_open(pid)        # readable once the process has exited: waited on, not polled

    def _reap(self, flags: int) -> int | None:
        pid, status = os.waitpid(self.pid, flags)
        if pid:
            self.returncode = os.waitstatus_to_exitcode(status)
            os.close(self._exited)
        return self.returncode

    def poll(self) -> int | None:
        return self.returncode if self.returncode is not None else self._reap(os.WNOHANG)

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            if not select.select([self._exited], [], [], timeout)[0]:
                raise subprocess.TimeoutExpired(self.name, timeout or 0.0)
            self._reap(0)
        assert self.returncode is not None
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class NodeServer:
    """The server (``main``) as a child of this process, which becomes a child subreaper so the nodes it forks
    are this process's children. ``env``: the server's own environment (BLAS threads must be set before numpy
    is imported: one each); ``modules``: what it imports (what the node processes import).

    Raises:
        OSError: the server cannot be started.
    """

    def __init__(self, env: Mapping[str, str], modules: Sequence[str]) -> None:
        prctl(CHILD_SUBREAPER, 1)
        self.directory = Path(tempfile.mkdtemp(prefix='movingmass-nodes-'))
        self.path = self.directory / 'socket'
        self.proc = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.runtime.node_server', str(self.path),
                                      *modules],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=dict(env), text=True)
        self._ready = ''

    def _wait_ready(self) -> None:
        if self._ready:
            return
        assert self.proc.stdout is not None
        self._ready = self.proc.stdout.readline().strip()
        if not self._ready.startswith('ready'):
            raise OSError(f'the node server did not start (exit {self.proc.poll()})')

    def start(self, module: str, argv: Sequence[str], env: Mapping[str, str], log_fd: int,
              pass_fds: Sequence[int] = (), name: str = '') -> ForkedNode:
        """A node process running ``module``'s ``main(argv)`` with ``env``, its output to ``log_fd``, ``pass_fds``
        at their numbers."""
        self._wait_ready()
        request = {'module': module, 'argv': list(argv), 'env': dict(env), 'fds': list(pass_fds),
                   'reaper': os.getpid(), 'name': name or module.rsplit('.', 1)[-1]}
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as conn:
            conn.connect(str(self.path))
            socket.send_fds(conn, [json.dumps(request).encode()], [log_fd, *pass_fds])
            answer = json.loads(conn.recv(4096))
        return ForkedNode(int(answer['pid']), name or module)

    def close(self) -> None:
        """End the server (its nodes are not touched)."""
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        with contextlib.suppress(OSError):
            self.path.unlink()
            self.directory.rmdir()


_SHARED: list[NodeServer] = []


def shared_server(env: Mapping[str, str], modules: Sequence[str]) -> NodeServer:
    """This process's node server, started on first use with ``env`` and ``modules`` and ended when the process
    exits (every graph a process starts, sim-run's one or a test session's many, forks its nodes from it)."""
    if not _SHARED or _SHARED[0].proc.poll() is not None:
        _SHARED[:] = [NodeServer(env, modules)]
        atexit.register(_SHARED[0].close)
    return _SHARED[0]


if __name__ == '__main__':
    raise SystemExit(main())
