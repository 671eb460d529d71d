"""The CPU time the hypervisor took from this virtual machine (/proc/stat: steal). A host that stalls
the machine for tens of ms stalls SCHED_FIFO processes too: the real-time tests' verdicts are about
our timing only while it does not."""

from pathlib import Path


def cpu_times() -> list[int]:
    """The machine's CPU time so far by kind (user nice system idle iowait irq softirq steal), in jiffies;
    zeros where there is no /proc/stat."""
    try:
        return [int(v) for v in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:9]]
    except (OSError, ValueError):
        return [0] * 8


def stolen_share(before: list[int], after: list[int] | None = None) -> float:
    """The share of the CPU time between ``before`` and ``after`` (default: now) that the host took."""
    spent = [b - a for a, b in zip(before, after if after is not None else cpu_times(), strict=True)]
    return spent[7] / max(1, sum(spent))
