"""One executor for parameter studies and dispersions: local processes, or a Dask distributed cluster.

``run_tasks(fn, tasks)`` calls ``fn(*task)`` for every task and returns the results in task order.
``on_result(i, result)`` is called in this process as each task finishes (in completion order), so a
caller can write results incrementally. Backends:

- local (default): a ``ProcessPoolExecutor`` with ``workers`` processes (default: all cores);
  ``workers=1`` runs the tasks one after the other in this process (no pickling, easy to debug);
- Dask: ``scheduler="tcp://HOST:PORT"`` (or a ``dask.distributed.Client``) submits the tasks to
  that cluster with ``client.map`` and collects them as they finish. Dask is imported only
  then (``pip install "tether_viz[dask]"``). ``fn`` must be importable on the workers (a module-level
  function of an installed package) and the tasks picklable. A scheduler that goes away mid-run is a
  ``SchedulerLost``: at once when its connection closes (killed, or its host gone: distributed closes a
  connection that is silent for 30 s), and when it stops answering (it is asked every ``SCHEDULER_CHECK_S``
  that no task finishes, and given ``SCHEDULER_REPLY_S`` to answer), so a run never waits for it forever.

An exception raised by ``fn`` (or a Ctrl+C here) cancels the tasks not yet started and propagates;
results already handed to ``on_result`` stay handed.
"""

import contextlib
import gc
import logging
import os
import sys
from concurrent.futures import CancelledError, ProcessPoolExecutor, as_completed


CONNECT_TIMEOUT = "10s"
"""How long to try reaching a Dask scheduler before giving up."""
SCHEDULER_CHECK_S = 5.0
"""While no task finishes, how often the Dask scheduler is asked whether it still answers (s): the interval of
distributed's own client heartbeat (``distributed.client.heartbeat``, 5 s)."""
SCHEDULER_REPLY_S = 30.0
"""How long the Dask scheduler may take to answer before it counts as gone (s): distributed's own limit for an
unresponsive connection (``distributed.comm.timeouts.tcp``, 30 s)."""


class ExecutorError(RuntimeError):
    """The executor could not be set up (e.g. Dask missing or the scheduler unreachable)."""


class SchedulerLost(ExecutorError):
    """The Dask scheduler went away mid-run: its connection closed, or it stopped answering."""


def default_workers() -> int:
    return os.cpu_count() or 1


def run_tasks(
    fn,
    tasks,
    workers: int | None = None,
    scheduler=None,
    progress: bool = True,
    on_result=None,
    desc: str | None = None,
    unit: str = "task",
) -> list:
    """Run ``fn(*task)`` for each task (locally or on a Dask cluster); return the results in task order."""
    from tqdm import tqdm

    tasks = [tuple(t) for t in tasks]
    results = [None] * len(tasks)
    if not tasks:
        return results
    bar = tqdm(total=len(tasks), desc=desc, disable=not progress, unit=unit, file=sys.stderr)

    def done(i, res):
        results[i] = res
        if on_result is not None:
            on_result(i, res)
        bar.update(1)

    try:
        if scheduler is not None:
            _run_dask(fn, tasks, scheduler, done)
        elif (workers or default_workers()) <= 1:
            for i, task in enumerate(tasks):
                done(i, fn(*task))
        else:
            _run_local(fn, tasks, workers or default_workers(), done)
    finally:
        bar.close()
    return results


def _run_local(fn, tasks, workers, done):
    # each worker freezes the objects it starts with (the imports): its collector then walks only what runs make
    pool = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), initializer=gc.freeze)
    try:
        futures = {pool.submit(fn, *task): i for i, task in enumerate(tasks)}
        for fut in as_completed(futures):
            done(futures.pop(fut), fut.result())
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def dask_client(scheduler):
    """A ``dask.distributed.Client`` for a scheduler address (or the Client given); (client, owned)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ExecutorError('--scheduler needs Dask: pip install "dask[distributed]" (or tether_viz[dask])') from None
    if isinstance(scheduler, Client):
        return scheduler, False
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT), True
    except (OSError, TimeoutError) as err:
        raise ExecutorError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None


def cluster_threads(scheduler) -> int:
    """How many tasks the Dask cluster at ``scheduler`` runs at once (its workers' threads; at least 1)."""
    client, owned = dask_client(scheduler)
    try:
        return max(1, sum(client.nthreads().values()))
    finally:
        if owned:
            client.close()


def _run_dask(fn, tasks, scheduler, done):
    from dask.distributed import wait

    client, owned = dask_client(scheduler)
    address, futures, finished = client.scheduler.address, [], 0
    # once its connection is lost the client logs each attempt to reconnect with a traceback: SchedulerLost says it
    reconnecting = logging.getLogger("distributed.client")

    def running(record) -> bool:
        return client.status == "running"

    reconnecting.addFilter(running)
    try:
        # pure=False: every task runs (two equal tasks are still two samples), keys never collide
        futures = client.map(fn, *zip(*tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        pending = futures
        while pending:
            results = []
            try:
                try:
                    ready, pending = wait(pending, timeout=SCHEDULER_CHECK_S, return_when="FIRST_COMPLETED")
                except TimeoutError:  # nothing finished meanwhile: is the scheduler still there?
                    if client.status == "running":  # else the next wait raises CancelledError
                        _answers(client, address)
                    continue
                ready = sorted(ready, key=lambda f: index[f.key])
                for fut in ready:
                    if fut.status == "error":  # the task's own error: raised below, as it is
                        break
                    results.append(fut.result())  # fetched through the scheduler
            except (CancelledError, OSError) as err:  # the connection closed (the client cancels every task) or broke
                if isinstance(err, CancelledError) and client.status == "running":
                    raise  # cancelled for another reason
                raise SchedulerLost(
                    f"lost the connection to the Dask scheduler at {address} after {finished} of {len(tasks)} tasks"
                ) from None
            for fut, result in zip(ready, results):
                done(index[fut.key], result)
                finished += 1
            if len(results) < len(ready):
                ready[len(results)].result()
    except BaseException as err:
        if not isinstance(err, SchedulerLost):  # a lost scheduler holds nothing to cancel, and would not answer
            with contextlib.suppress(Exception):
                client.cancel(futures)
        raise
    finally:
        if owned:
            client.close()
        reconnecting.removeFilter(running)


def _answers(client, address):
    """Raise SchedulerLost unless the scheduler at ``address`` answers within SCHEDULER_REPLY_S."""
    try:
        client.sync(client.scheduler.identity, callback_timeout=SCHEDULER_REPLY_S)
    except OSError:  # no reply in time (TimeoutError), or no connection
        raise SchedulerLost(
            f"the Dask scheduler at {address} stopped answering: no reply in {SCHEDULER_REPLY_S:g} s"
        ) from None
