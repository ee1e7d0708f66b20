"""The one executor of studies and dispersions: in-process, local processes, a Dask LocalCluster."""

import operator

import pytest

from tether_viz import executor
from tether_viz.executor import ExecutorError, run_tasks

TASKS = [(i, i + 1) for i in range(7)]
EXPECTED = [i * (i + 1) for i in range(7)]


@pytest.mark.parametrize("workers", [1, 2])
def test_results_in_task_order_and_each_handed_over_once(workers):
    seen = []
    out = run_tasks(operator.mul, TASKS, workers=workers, progress=False, on_result=lambda i, r: seen.append((i, r)))
    assert out == EXPECTED
    assert sorted(seen) == list(enumerate(EXPECTED))


def test_no_tasks():
    assert run_tasks(operator.mul, [], progress=False) == []


@pytest.mark.parametrize("workers", [1, 2])
def test_a_raising_task_propagates(workers):
    with pytest.raises(ZeroDivisionError):
        run_tasks(operator.truediv, [(1, 1), (1, 0), (2, 1)], workers=workers, progress=False)


def test_interrupt_in_the_callback_stops_the_run():
    seen = []

    def stop(i, r):
        seen.append(i)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tasks(operator.mul, TASKS, workers=1, progress=False, on_result=stop)
    assert seen == [0, 1]


def test_unreachable_scheduler_is_a_clear_error(monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", "1s")
    with pytest.raises(ExecutorError, match="cannot reach the Dask scheduler"):
        run_tasks(operator.mul, TASKS, scheduler="tcp://127.0.0.1:9", progress=False)


def test_dask_local_cluster_gives_the_same_results():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        seen = []
        out = run_tasks(operator.mul, TASKS, scheduler=cluster.scheduler_address, progress=False,
                        on_result=lambda i, r: seen.append(i))
        assert out == EXPECTED
        assert sorted(seen) == list(range(len(TASKS)))
        # equal tasks are still separate tasks (not merged by Dask's key hashing)
        assert run_tasks(operator.mul, [(2, 3)] * 3, scheduler=cluster.scheduler_address, progress=False) == [6] * 3
        with pytest.raises(ZeroDivisionError):
            run_tasks(operator.truediv, [(1, 0)], scheduler=cluster.scheduler_address, progress=False)
