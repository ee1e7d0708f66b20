"""A Dask scheduler that goes away mid-dispersion: a clear error naming it, promptly; only whole samples in the
log; --resume here completes the table of an uninterrupted run. And one that stops answering: an error within the
bound the executor sets."""

import os
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
from fault_support import SHORT_BASE

from tether_viz.studies import dispersion as dp
from tether_viz.studies import executor, tables
from tether_viz.studies.executor import SchedulerLost, run_tasks

pytest.importorskip("dask.distributed")

DISPERSION = """
base = "base.toml"
samples = 8
seed = 3
twins = true
[inputs]
"atmosphere.density_scale" = { distribution = "truncated_normal", mean = 1.0, std = 0.15, low = 0.5, high = 1.5 }
"""
DASK = Path(sys.executable).with_name("dask")
pytestmark = pytest.mark.skipif(not DASK.exists(), reason="needs the dask command beside this Python")
START_S = 60  # a scheduler and a worker start in about 3 s here; the first samples take about 5 s more


@contextmanager
def cluster():
    """A ``dask scheduler`` and one single-threaded ``dask worker``, each a process group of its own: the address and
    the scheduler's process."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    scheduler = subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], **quiet
    )
    worker = subprocess.Popen(
        [DASK, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"], **quiet
    )
    try:
        yield address, scheduler
    finally:
        for proc in (scheduler, worker):
            try:
                os.killpg(proc.pid, signal.SIGCONT)
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()


def test_a_scheduler_killed_mid_dispersion_is_a_clear_error_and_resume_completes_the_table(tmp_path):
    (tmp_path / "base.toml").write_text(SHORT_BASE)
    (tmp_path / "d.toml").write_text(DISPERSION)
    disp = dp.load_dispersion(tmp_path / "d.toml")
    log = tmp_path / "out" / "samples.csv"
    with cluster() as (address, scheduler):
        cmd = [sys.executable, "-m", "tether_viz", "disperse", "d.toml", "--out", "out", "-q", "--scheduler", address]
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + START_S
            while not (log.exists() and len(log.read_bytes().splitlines()) >= 3):  # the header and two samples
                assert proc.poll() is None, proc.communicate()[1]
                assert time.monotonic() < deadline, "no samples in time"
                time.sleep(0.05)
            os.killpg(scheduler.pid, signal.SIGKILL)
            killed = time.monotonic()
            _, err = proc.communicate(timeout=60)
            took = time.monotonic() - killed
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    # 1, as for a full disk: the address was right and the samples written are good (unreachable at the start: 2)
    assert proc.returncode == 1 and took < 10, (took, err)  # the connection closes: no wait for a reconnect
    assert f"tether-viz disperse: error: lost the connection to the Dask scheduler at {address}" in err
    assert "run again with --resume" in err and "Traceback" not in err
    raw = log.read_bytes()
    kept = tables.read_log(log, disp.columns())
    assert raw.endswith(b"\n") and len(raw.splitlines()) == len(kept) + 1 and 2 <= len(kept) < disp.samples
    for row in kept.values():  # each a whole sample: its case and its twin
        assert row["status"] == "ok" and row["peak_heat_flux_W_m2"] and row["untethered_peak_heat_flux_W_m2"]
    resumed = dp.run_dispersion(disp, tmp_path / "out", workers=1, progress=False, resume=True, figures=False)
    assert resumed.ran == disp.samples - len(kept)
    dp.run_dispersion(disp, tmp_path / "clean", workers=1, progress=False, figures=False)
    assert (tmp_path / "out" / "table.csv").read_bytes() == (tmp_path / "clean" / "table.csv").read_bytes()


def test_a_scheduler_that_stops_answering_is_lost_within_the_bound(monkeypatch):
    monkeypatch.setattr(executor, "SCHEDULER_CHECK_S", 0.5)
    monkeypatch.setattr(executor, "SCHEDULER_REPLY_S", 1.0)
    with cluster() as (address, scheduler):
        stopped = []

        def stop_it(i, result):  # the scheduler freezes (SIGSTOP) once the first task is back
            if not stopped:
                os.killpg(scheduler.pid, signal.SIGSTOP)
            stopped.append(time.monotonic())

        with pytest.raises(SchedulerLost, match=f"the Dask scheduler at {address} stopped answering: no reply in 1 s"):
            run_tasks(time.sleep, [(0.2,)] * 20, scheduler=address, progress=False, on_result=stop_it)
        took = time.monotonic() - stopped[0]
    assert len(stopped) < 20 and took < 10, took  # 0.5 s without a result, 1 s without a reply, and closing
