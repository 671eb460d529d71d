"""The shaker driver as a managed node in the running graph (lockstep, tv): the lifecycle services, as
`ros2 lifecycle set` calls them, deactivate it mid-passage (the output 0 V from the next tick, the controller
commanding 0 V and saying why) and activate it again (the law's commands applied again). Under preview the
law resumes too, unless its deflection guard opened the loop while the beam went uncontrolled (then 0 V
until the next load: the guard's rule)."""

import itertools
import time

import pytest
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from movingmass_interfaces.msg import BeamDeflection, ShakerStatus

from movingmass_ros import params
from movingmass_ros.core.control_loop import DRIVER_INACTIVE
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.nodes.common import DEFLECTION, STATUS, STREAM_QOS
from movingmass_ros.run.graph import run_graph

pytestmark = pytest.mark.integration

OFF_TICKS = 15          # ticks the driver stays inactive


def test_deactivating_the_shaker_driver_mid_passage_gives_0_v_at_once_and_activating_resumes(ros_domain, tmp_path):
    cfg = params.load().updated({'controller.mode': 'tv'})
    T = cfg.controller.period_s
    scenario = Scenario.single(cfg, 0.509, 0.3)
    entry = scenario.loads[0].entry_s
    statuses: dict[int, ShakerStatus] = {}
    state: dict = {'calls': []}

    def call(observer, transition):
        state['calls'].append((max(observer.command), transition, state['change'].call_async(
            ChangeState.Request(transition=Transition(id=transition)))))

    def hook(observer, _processes):
        if 'change' not in state:
            state['change'] = observer.create_client(ChangeState, '/shaker_driver/change_state')
            state['get'] = observer.create_client(GetState, '/shaker_driver/get_state')
            observer.create_subscription(ShakerStatus, STATUS, lambda m: statuses.setdefault(m.tick, m), STREAM_QOS)
            return
        tick = max(observer.command, default=0)
        calls = state['calls']
        if not calls and tick * T > entry + 0.5 and state['change'].service_is_ready():
            call(observer, Transition.TRANSITION_DEACTIVATE)
        elif len(calls) == 1 and calls[0][2].done() and 'state' not in state:
            state['state'] = (tick, state['get'].call_async(GetState.Request()))
        elif len(calls) == 1 and calls[0][2].done() and tick > calls[0][0] + OFF_TICKS:
            call(observer, Transition.TRANSITION_ACTIVATE)
        state['observer'] = observer

    run_graph(cfg, scenario, domain=ros_domain, run_dir=tmp_path / 'run', hook=hook)
    (off_at, _t, off), (on_at, _t2, on) = state['calls']
    assert off.result().success and on.result().success
    assert state['state'][1].result().current_state.label == 'inactive'
    commands = state['observer'].command
    # The ticks at which each transition took effect, from what the driver answered: this process sees the
    # lockstep graph's ticks late when the machine is busy (off_at and on_at are the last it had seen: one run
    # under a loaded phase of make test took effect more than a tick after them), so each switch is found in
    # the statuses; it comes once, not before the command of the tick it was asked at (the request may reach
    # the driver before that command does), and every status between the two is 0 V.
    inactive = [k for k in sorted(statuses) if statuses[k].faults & ShakerStatus.FAULT_INACTIVE]
    k_off = inactive[0]
    k_on = next(k for k in sorted(statuses) if k > k_off and not statuses[k].faults & ShakerStatus.FAULT_INACTIVE)
    print(f'deactivation asked at tick {off_at} (as seen here), in effect from tick {k_off}; activation asked at '
          f'{on_at}, in effect from {k_on}')
    assert off_at <= k_off and on_at <= k_on and inactive == list(range(k_off, k_on)), (off_at, on_at, inactive)
    # 0 V at once: the law's voltages up to the switch (below), 0 V from its tick on
    held = [statuses[k] for k in range(k_off, k_on)]
    assert all(s.voltage == 0.0 for s in held), held[:3]
    said = [commands[k].reason for k in range(k_off + 1, k_on)]     # the controller hears it a tick later
    assert said and all(r.startswith(DRIVER_INACTIVE) for r in said), said[:3]
    before = [statuses[k].voltage for k in range(k_off - 10, k_off)]
    after = [statuses[k].voltage for k in range(k_on + 1, k_on + 28)]
    assert any(abs(v) > 1e-3 for v in before) and any(abs(v) > 1e-3 for v in after), (before, after)
    assert not any(commands[k].reason.startswith(DRIVER_INACTIVE) for k in range(k_on + 1, k_on + 28))
    assert not any(statuses[k].faults & ShakerStatus.FAULT_INACTIVE for k in range(k_on, k_on + 28))


@pytest.mark.realtime        # a stopped output in real time: the wall clock goes on
def test_the_simulated_plant_is_managed_deactivate_stops_its_output_and_activate_resumes_it(ros_domain, tmp_path):
    """The plant in real time, deactivated mid-run through /sim_plant/change_state: no sample is published while
    it is inactive (the simulated beam goes on: the ticks of that time never come), then they resume."""
    cfg = params.load().updated({'controller.mode': 'tv'})
    T = cfg.controller.period_s
    scenario = Scenario.single(cfg, 0.371, 0.5)
    samples: dict[int, float] = {}
    state: dict = {'calls': []}

    def hook(observer, _processes):
        if 'change' not in state:
            state['change'] = observer.create_client(ChangeState, '/sim_plant/change_state')
            state['get'] = observer.create_client(GetState, '/sim_plant/get_state')
            observer.create_subscription(BeamDeflection, DEFLECTION,
                                         lambda m: samples.setdefault(m.tick, time.monotonic()), STREAM_QOS)
            return
        calls, tick = state['calls'], max(samples, default=0)
        if not calls and tick > 60 and state['change'].service_is_ready():
            calls.append((tick, state['change'].call_async(
                ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE)))))
        elif len(calls) == 1 and calls[0][1].done() and 'state' not in state:
            state['state'] = state['get'].call_async(GetState.Request())
            state['off_s'] = time.monotonic()
        elif len(calls) == 1 and 'off_s' in state and time.monotonic() > state['off_s'] + OFF_TICKS * T:
            calls.append((tick, state['change'].call_async(
                ChangeState.Request(transition=Transition(id=Transition.TRANSITION_ACTIVATE)))))

    run_graph(cfg, scenario, lockstep=False, domain=ros_domain, run_dir=tmp_path / 'run', hook=hook)
    (off_at, off), (on_at, on) = state['calls']
    assert off.result().success and on.result().success
    assert state['state'].result().current_state.label == 'inactive'
    ticks = sorted(samples)
    gaps = [(a, b) for a, b in itertools.pairwise(ticks) if b > a + 1]
    print(f'deactivated at tick {off_at}, activated at tick {on_at}: the samples skip {gaps} '
          f'({sum(b - a - 1 for a, b in gaps)} ticks not published while inactive)')
    assert len(gaps) == 1 and gaps[0][0] >= off_at and gaps[0][1] - gaps[0][0] - 1 >= OFF_TICKS - 2
    assert ticks[-1] == SampledPlant.tick_count(cfg, scenario) - 1     # then to the end of the scenario
