"""DDS domains are claimed machine-wide: a domain another process holds is skipped, refused when asked for by
number, and free again once that process ends, however it ends."""

import signal
import subprocess
import sys

import pytest

from movingmass_ros.run import domains

HOLD = ('import sys; from movingmass_ros.run import domains; assert domains.claim(int(sys.argv[1])); '
        'print("held", flush=True); sys.stdin.read()')


@pytest.fixture
def held_elsewhere():
    """A domain claimed by another process (another suite's run), and that process."""
    domain = domains.pick()
    domains.release(domain)
    child = subprocess.Popen([sys.executable, '-c', HOLD, str(domain)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True)
    assert child.stdout.readline().strip() == 'held'
    yield domain, child
    if child.poll() is None:
        child.kill()
        child.wait(timeout=10)


def test_a_domain_another_process_holds_is_in_use_refused_and_free_after_it_is_killed(held_elsewhere, monkeypatch):
    domain, child = held_elsewhere
    assert domains.in_use(domain)
    with pytest.raises(domains.DomainBusyError, match=f'DDS domain {domain} is in use'), domains.claimed(domain):
        pass
    monkeypatch.setattr(domains.random.SystemRandom, 'shuffle', lambda _self, ids: ids.sort(key=lambda d: d != domain))
    other = domains.pick()                             # the held one comes first: skipped
    domains.release(other)
    assert other != domain
    monkeypatch.setattr(domains, 'FIRST', domain)      # a machine whose only domain is held
    monkeypatch.setattr(domains, 'LAST', domain)
    with pytest.raises(domains.DomainBusyError, match='every DDS domain'):
        domains.pick()
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=10)
    assert not domains.in_use(domain)
    with domains.claimed(domain) as again:
        assert again == domain


def test_a_claim_is_re_entrant_in_its_process():
    with domains.claimed() as domain, domains.claimed(domain) as inner:
        assert inner == domain and not domains.in_use(domain)
    assert not domains.in_use(domain)
