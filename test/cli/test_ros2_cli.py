"""The package as a ROS 2 user runs it: the real `ros2 launch`, `ros2 param`, `ros2 run` and Ctrl-C.

Needs the ROS 2 command-line tools and a colcon install of this package in the environment (README,
"On a ROS 2 install"; docs/roscli.md builds both here from public sources). Without them every test
here is skipped with the reason, so `make test` stays green on a bare machine.
"""

import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
from host_cpu import cpu_times, stolen_share  # test/conftest.py puts test/support on the path

from movingmass_ros.io.bag import read_bag

pytestmark = pytest.mark.roscli


def _missing() -> str:
    for module in ('ros2cli', 'launch_ros', 'ament_index_python'):
        if importlib.util.find_spec(module) is None:
            return f'{module} cannot be imported (the ROS 2 command-line tools are not installed)'
    if shutil.which('ros2') is None:
        return 'no ros2 executable on PATH'
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        get_package_share_directory('movingmass_ros')
    except PackageNotFoundError:
        return 'movingmass_ros is not in the ament index (colcon build, then source install/setup.bash)'
    return ''


if _missing():
    pytest.skip(_missing(), allow_module_level=True)

@pytest.fixture(autouse=True)
def _no_daemon_left(ros_env):
    """`ros2 param` starts a ros2 daemon for the test's domain; it would outlive the test."""
    yield
    subprocess.run(['ros2', 'daemon', 'stop'], env=ros_env, capture_output=True, timeout=60, check=False)


BAD_OUTPUT = ('Traceback', 'terminate called', 'error_already_set', '[FATAL]', 'Failed to publish log message')
FAULT_LATE_COMMAND = 16


def _ros2(env, *args, timeout=120):
    return subprocess.run(['ros2', *args], env=env, capture_output=True, text=True, timeout=timeout, check=False)


@contextmanager
def _launch(env, tmp_path, *args):
    """`ros2 launch movingmass_ros sim.launch.py ARGS` as from an operator's terminal: its own process
    group, standard input a terminal (launch then leaves Ctrl-C to the group, as at a rig's terminal;
    without one it forwards SIGINT itself), output to a file. Yields the process and the log; a launch
    still running at the end is killed."""
    log = tmp_path / 'launch.log'
    terminal, tty = os.openpty()
    try:
        with log.open('w') as out:
            proc = subprocess.Popen(['ros2', 'launch', 'movingmass_ros', 'sim.launch.py', *args], env=env,
                                    stdin=tty, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        os.close(tty)
        try:
            yield proc, log
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    finally:
        os.close(terminal)


def _wait_for(log: Path, text: str, proc, timeout_s=120.0):
    """Until the launch's output has ``text`` (a node's own report, e.g. the passage it decided)."""
    deadline = time.monotonic() + timeout_s
    while text not in log.read_text(errors='replace'):
        assert proc.poll() is None, log.read_text(errors='replace')[-3000:]
        assert time.monotonic() < deadline, f'no {text!r} in {timeout_s} s'
        time.sleep(0.1)                 # polling a file the launch writes, not waiting for discovery


def _stolen(before: list[int]) -> str:
    """The host's steal since ``before``, for a failure message."""
    return f'{100 * stolen_share(before):.0f} % of the CPU time during the run was stolen by the host'


def _bag(root: Path) -> Path:
    (bag,) = [p for p in root.iterdir() if p.is_dir()]
    return bag


def test_a_lockstep_launch_runs_its_passage_and_ends_by_itself(ros_env, tmp_path):
    with _launch(ros_env, tmp_path, 'mass:=0.509', 'speed:=0.55', 'control:=tv',
                 f'runs_root:={tmp_path / "runs"}') as (proc, log):
        assert proc.wait(timeout=300) == 0, log.read_text()[-3000:]
    text = log.read_text()
    assert not [bad for bad in BAD_OUTPUT if bad in text], text[-3000:]
    commands = {m.msg.tick: m.msg for m in read_bag(_bag(tmp_path / 'runs'), ['/shaker/command'])}
    ticks = max(m.msg.tick for m in read_bag(_bag(tmp_path / 'runs'), ['/beam/deflection'])) + 1
    assert sorted(commands) == list(range(ticks))            # every tick answered, none missed
    assert any(c.mode == 2 for c in commands.values())       # tv while the load was on the beam


# Twelve loads at 0.2 m/s, 3.5 s apart (43 s): ten `ros2 param set` one after the other, as an operator
# types them, took 21-24 s on this machine (an interpreter and a node each), all while the plant runs;
# Ctrl-C follows the last one, so the launch runs no longer than the calls take.
TWELVE_LOADS = 'loads:\n' + ''.join(f'  - {{mass_kg: {0.509 if k % 2 == 0 else 0.261}, speed_m_s: 0.2, '
                                     f'entry_s: {1.0 + 3.5 * k}}}\n' for k in range(12))


@pytest.mark.realtime      # 0 late commands: a real-time launch, make test's second phase
@pytest.mark.parametrize('interrupts', [1, 2], ids=['ctrl-c', 'ctrl-c-twice'])
def test_ten_param_sets_mid_run_leave_no_late_command_and_ctrl_c_stops_everything(ros_env, tmp_path, interrupts):
    scenario = tmp_path / 'twelve.yaml'
    scenario.write_text(TWELVE_LOADS)
    cpu = cpu_times()
    with _launch(ros_env, tmp_path, f'scenario:={scenario}', 'control:=tv', 'clock_mode:=realtime',
                 'stay_up:=true', f'runs_root:={tmp_path / "runs"}') as (proc, log):
        _wait_for(log, 'passage 1:', proc)
        results = [_ros2(ros_env, 'param', 'set', '/controller', 'controller.mode', mode) for mode in ['ti', 'tv'] * 5]
        assert all(r.returncode == 0 and 'successful' in r.stdout for r in results), results
        refused = _ros2(ros_env, 'param', 'set', '/controller', 'controller.mode', 'off')   # YAML 1.1: a boolean
        assert 'YAML 1.1' in refused.stdout + refused.stderr, refused
        assert proc.poll() is None, log.read_text()[-3000:]
        for _ in range(interrupts):                             # Ctrl-C in the terminal: the whole group
            os.killpg(proc.pid, signal.SIGINT)
            time.sleep(0.05)
        assert proc.wait(timeout=30) == 0, log.read_text()[-3000:]
    text = log.read_text()
    assert not [bad for bad in BAD_OUTPUT if bad in text], text[-3000:]
    assert text.count('process has finished cleanly') == 6, text[-3000:]
    running = text.split('scenario done')[0]                   # Ctrl-C mid-run, or stay_up after the scenario
    stolen = _stolen(cpu)
    assert running.count('mode -> ') == 10, f'the ten mode changes did not all come while the plant ran; {stolen}'
    statuses = [m.msg for m in read_bag(_bag(tmp_path / 'runs'), ['/shaker/status'])]
    late = [s.tick for s in statuses if s.faults & FAULT_LATE_COMMAND]
    assert statuses and not late, f'late commands at ticks {late}; {stolen}'


def test_a_node_that_refuses_to_start_ends_the_launch_with_an_error(ros_env, tmp_path):
    scenario = tmp_path / 'bad.yaml'
    scenario.write_text('loads:\n  - {mass_kg: 0.3, speed_m_s: -1.0, entry_s: 1.0}\n')
    with _launch(ros_env, tmp_path, f'scenario:={scenario}', f'runs_root:={tmp_path / "runs"}') as (proc, log):
        assert proc.wait(timeout=120) == 1, log.read_text()[-3000:]
    text = log.read_text()
    assert 'loads[0].speed_m_s = -1.0: expected > 0' in text
    assert 'required node sim_plant exited with code 2' in text
    assert text.count('process has finished cleanly') == 5        # the others stopped, not left running


def test_launch_arguments_describe_themselves_and_are_checked(ros_env, tmp_path):
    shown = _ros2(ros_env, 'launch', 'movingmass_ros', 'sim.launch.py', '--show-args').stdout
    for name in ('mass', 'speed', 'scenario', 'control', 'clock_mode', 'runs_root', 'params_file', 'stay_up',
                 'autostart', 'live'):
        assert f"'{name}':" in shown
    assert 'no description given' not in shown
    bad = _ros2(ros_env, 'launch', 'movingmass_ros', 'sim.launch.py', 'clock_mode:=fast')
    assert bad.returncode != 0 and 'fast' in bad.stdout + bad.stderr


def test_ros2_run_help_names_the_installed_parameter_file(ros_env):
    from ament_index_python.packages import get_package_share_directory

    out = _ros2(ros_env, 'run', 'movingmass_ros', 'controller', '--help').stdout
    installed = Path(get_package_share_directory('movingmass_ros')) / 'config' / 'rig.yaml'
    assert f'--params-file {installed}' in out


FAULT_INACTIVE = 32
THREE_LOADS = 'loads:\n' + ''.join(f'  - {{mass_kg: 0.371, speed_m_s: 0.2, entry_s: {1.0 + 4.0 * k}}}\n'
                                   for k in range(3))


@pytest.mark.realtime      # a real-time launch, make test's second phase
def test_ros2_lifecycle_stops_the_shaker_driver_mid_run_and_starts_it_again(ros_env, tmp_path):
    """`ros2 lifecycle get/set` on a running launch, as an operator types them: deactivate gives 0 V with
    FAULT_INACTIVE and the controller says why; activate applies the law's commands again."""
    scenario = tmp_path / 'three.yaml'
    scenario.write_text(THREE_LOADS)
    with _launch(ros_env, tmp_path, f'scenario:={scenario}', 'control:=tv', 'clock_mode:=realtime',
                 'stay_up:=true', f'runs_root:={tmp_path / "runs"}') as (proc, log):
        _wait_for(log, 'passage 1:', proc)
        before = _ros2(ros_env, 'lifecycle', 'get', '/shaker_driver')
        stop = _ros2(ros_env, 'lifecycle', 'set', '/shaker_driver', 'deactivate')
        _wait_for(log, 'the shaker driver is not active (lifecycle)', proc)
        stopped = _ros2(ros_env, 'lifecycle', 'get', '/shaker_driver')
        start = _ros2(ros_env, 'lifecycle', 'set', '/shaker_driver', 'activate')
        _wait_for(log, 'the shaker driver is active again', proc)
        after = _ros2(ros_env, 'lifecycle', 'get', '/shaker_driver')
        _wait_for(log, 'passage 3:', proc)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=30) == 0, log.read_text()[-3000:]
    print(f'get: {before.stdout.strip()!r} -> set deactivate: {stop.stdout.strip()!r} -> get: '
          f'{stopped.stdout.strip()!r} -> set activate: {start.stdout.strip()!r} -> get: {after.stdout.strip()!r}')
    assert before.stdout.startswith('active [3]') and after.stdout.startswith('active [3]'), (before, after)
    assert stopped.stdout.startswith('inactive [2]'), stopped
    assert 'Transitioning successful' in stop.stdout and 'Transitioning successful' in start.stdout, (stop, start)
    statuses = [m.msg for m in read_bag(_bag(tmp_path / 'runs'), ['/shaker/status'])]
    inactive = [s for s in statuses if s.faults & FAULT_INACTIVE]
    resumed = [s for s in statuses if s.tick > inactive[-1].tick and s.voltage != 0.0]
    print(f'{len(inactive)} statuses FAULT_INACTIVE (voltages {sorted({s.voltage for s in inactive})}); '
          f'{len(resumed)} with a voltage applied after it was active again')
    assert inactive and all(s.voltage == 0.0 for s in inactive)
    assert resumed


@pytest.mark.realtime
def test_live_true_adds_the_live_view_to_the_launch(ros_env, tmp_path):
    from ament_index_python.packages import get_package_share_directory
    from foxglove_client import FoxgloveClient

    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]
    installed = Path(get_package_share_directory('movingmass_ros')) / 'config' / 'rig.yaml'
    params = tmp_path / 'rig.yaml'                       # the rig's file with the live view on a free port
    params.write_text(installed.read_text().replace('    port: 8765', f'    port: {port}'))
    with _launch(ros_env, tmp_path, 'mass:=0.371', 'speed:=0.3', 'clock_mode:=realtime', 'stay_up:=true', 'live:=true',
                 f'params_file:={params}', f'runs_root:={tmp_path / "runs"}') as (proc, log):
        _wait_for(log, f'live view on ws://127.0.0.1:{port}', proc)
        client = FoxgloveClient(f'ws://127.0.0.1:{port}')
        try:
            client.wait_for_channels({'/beam/deflection'})
            client.subscribe(['/beam/deflection'])
            frames = client.frames(10.0, count=60)
        finally:
            client.close()
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=30) == 0, log.read_text()[-3000:]
    print(f'{len(frames)} deflection samples through the launch\'s live view in '
          f'{frames[-1].received_s - frames[0].received_s:.2f} s')
    assert len(frames) == 60
