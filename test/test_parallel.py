"""parallel_map: every item's result, in the items' order, from this process or from forked workers."""

import os

import pytest

from movingmass_ros.parallel import parallel_map


def _square_and_pid(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError(f'item {x}')
    return x


def test_one_job_runs_here_in_order():
    out = list(parallel_map(_square_and_pid, range(5), 1))
    assert [r for r, _ in out] == [0, 1, 4, 9, 16]
    assert {pid for _, pid in out} == {os.getpid()}


def test_two_jobs_run_in_workers_and_keep_the_order():
    out = list(parallel_map(_square_and_pid, range(20), 2))
    assert [r for r, _ in out] == [x * x for x in range(20)]
    assert os.getpid() not in {pid for _, pid in out}


def test_a_single_item_is_not_sent_to_a_worker():
    assert list(parallel_map(_square_and_pid, [7], 2)) == [(49, os.getpid())]


@pytest.mark.parametrize('jobs', [1, 2])
def test_a_workers_error_reaches_the_caller(jobs):
    with pytest.raises(ValueError, match='item 3'):
        list(parallel_map(_fail_on_three, range(6), jobs))


def _value_and_pid(item) -> tuple[int, int]:
    return item.value, os.getpid()


def test_the_items_reach_the_workers_without_pickling():
    class Local:                    # pickle cannot find a local class (as rosbags' generated ones)
        def __init__(self, value: int) -> None:
            self.value = value

    out = list(parallel_map(_value_and_pid, [Local(i) for i in range(4)], 2))
    assert [v for v, _ in out] == [0, 1, 2, 3] and os.getpid() not in {pid for _, pid in out}
