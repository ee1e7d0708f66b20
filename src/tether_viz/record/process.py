"""RecorderProcess: a simulate() sink that runs recorders in a forked child process, fed with batches of samples.

>>> simulate(scenario, [RecorderProcess(RerunRecorder("x.rrd"), McapRecorder("x.mcap"))])  # doctest: +SKIP

or forked before this process imports the simulator and rerun, as ``tether-viz run`` does:

>>> recorders = RecorderProcess.early("tether_viz.record.rrd:RerunRecorder")  # doctest: +SKIP
>>> recorders.make(("x.rrd",))                                                 # doctest: +SKIP
>>> simulate(scenario, [recorders])                                            # doctest: +SKIP

The recorders' own work (about 150 µs a sample at N = 4) then runs on another core, and the simulating
process only pays for the fork (its memory is shared copy-on-write: the pages the run then writes are
copied, some 35 ms for the default run) and for stacking its samples into columns (``record.columns.stack``,
about 5 µs a sample) and pickling them, ``SEND_EVERY`` at a time. A sender thread writes the pickled batches
to the pipe, so the run never waits for the child: the run hands out its samples in bursts (hundreds in one
integrator call while the steps are long), and the child catches up when the run slows down. The child is
forked in ``start``, so it starts at once with the modules and the recorders as they are here; or it is forked
``early``, before this process imports the simulator (``tether-viz run``): it then imports the recorders' modules
(rerun alone takes 0.3 s) on another core while this process imports its own, and makes the recorders itself
from the arguments ``make`` sends, so this process never imports rerun. It calls the recorders'
``start``, ``write(columns)``, ``event``, ``finish`` and ``close`` in the order the run made them. ``close``
sends what is left and waits until the child has closed the files.

Crash safety: Ctrl-C reaches the whole process group; the child ignores it, and here it is held while a
batch is stacked and queued, so the run ends "interrupted" and the files are finished whole. The child closes
the files on SIGTERM, and when the pipe ends without a close (the simulating process was killed): every
sample that reached the pipe is then in files that open. Lost are the samples not yet stacked (fewer than
``SEND_EVERY``) and any batches the sender thread had not yet written (normally none; more when the machine is
busy, since the queue does not make the run wait). A recorder's error in
the child is raised here as ``RecorderError`` with the child's traceback, at the next sample, event or close; a
file with no room left (``NO_ROOM``) as that OSError, naming the file.
Closed before ``start`` (the run did not go ahead), the child is ended at once: it has opened no file.
Where there is no fork (Windows) the recorders run in this process.
"""

import contextlib
import errno
import gc
import ctypes
import importlib
import os
import multiprocessing
import queue
import signal
import threading
import time
import traceback

from multiprocessing.reduction import ForkingPickler

SEND_EVERY = 50
"""Samples stacked before they are sent to the recorder process (pickling a batch costs ~0.1 ms at N = 4)."""
PIPE_BYTES = 1 << 20
"""Bytes the pipe to the child holds (Linux's default limit for F_SETPIPE_SZ; 64 KiB otherwise): fewer waits of
the sender thread, which then wakes less often."""
NO_ROOM = {errno.ENOSPC, errno.EFBIG, getattr(errno, "EDQUOT", errno.ENOSPC)}
"""The errors of a file system with no room for a recording (full, over a file-size limit, over a quota): the
child reports them as the OSError, without its traceback, so that the command can say which file it was."""
PRELOAD = ("tether_viz.scenario.case", "tether_viz.physics.conduction")
"""What an ``early`` child imports besides the recorders' modules, for their ``start``: the pickled Scenario's
modules and the heat shield's grid (about 0.3 s, numba and scipy)."""


class RecorderError(RuntimeError):
    """A recorder failed in the recorder process."""


class RecorderProcess:
    """Run ``recorders`` (sinks with a ``write(columns)`` method: RerunRecorder, McapRecorder) in a child
    process."""

    def __init__(self, *recorders, send_every: int = SEND_EVERY):
        self.recorders = recorders
        self.names = ()  # the recorder classes an early child makes
        self.send_every = max(1, int(send_every))
        self.rows = []
        self.process = None
        self.local = "fork" not in multiprocessing.get_all_start_methods()  # the recorders run in this process
        self.started = False
        self.failed = False  # the child ended early (its error has been raised)
        self.child_gone = threading.Event()  # set by the sender: the pipe is broken

    @classmethod
    def early(cls, *names: str, send_every: int = SEND_EVERY) -> "RecorderProcess":
        """Fork the child now: it imports the recorder classes ``names`` ("module:Class") at once, and makes them
        when ``make`` sends their arguments."""
        self = cls(send_every=send_every)
        self.names = names
        if not self.local:
            self._fork((), names)
        return self

    def make(self, *args: tuple | dict):
        """Make the recorders named in ``early``, one tuple of arguments (or dict of keyword arguments) each (in
        the child)."""
        if self.local:
            self.recorders = tuple(_make(_load(name), a) for name, a in zip(self.names, args))
        else:
            self._send("make", args)

    # --- Sink -------------------------------------------------------------------------------------------
    def start(self, scenario):
        if self.process is None and not self.local:
            _release_free_heap()
            self._fork(self.recorders, ())
        self.started = True
        self._send("start", scenario)

    def sample(self, s):
        self.rows.append(s)
        if len(self.rows) >= self.send_every:
            self._send_rows()

    def event(self, e):
        self._send_rows()
        self._send("event", e)

    def finish(self, result):
        self._send_rows()
        self._send("finish", result)

    def close(self):
        """Send what is left and wait until the child has closed the files; raise its error if it had one.
        Ctrl-C meanwhile is raised once the files are finished."""
        if self.local:
            try:
                self._send_rows()
            finally:
                _close_all(self.recorders)
            return
        if self.process is None:
            return
        with self._sigint_held():
            try:
                if not self.started:
                    self.process.kill()  # the recorders open their files in start: there is nothing to close
                elif not self.failed:
                    self._send_rows()
                    self._send("close", None)
            finally:
                self.queue.put(None)
                self.sender.join()
                self.pipe.close()
                self.process.join()
                error = self._child_error() if self.started and not self.failed else ""
                self.status.close()
                self.process = None
        if error:
            raise _raised(error)

    # ----------------------------------------------------------------------------------------------------
    def _fork(self, recorders, names):
        """Start the child with ``recorders``, or with the recorder classes ``names`` to import, and the sender."""
        import fcntl

        ctx = multiprocessing.get_context("fork")
        receive, self.pipe = ctx.Pipe(duplex=False)
        try:
            fcntl.fcntl(self.pipe.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        except (AttributeError, OSError):  # not Linux, or above the system's limit: the default size
            pass
        self.status, report = ctx.Pipe(duplex=False)
        self.process = ctx.Process(
            target=_serve, args=(recorders, names, receive, self.pipe, report), name="tether_viz recorders"
        )
        self.process.start()
        receive.close()
        report.close()
        self.queue = queue.SimpleQueue()  # pickled messages for the sender thread; None: the end
        self.sender = threading.Thread(target=self._send_queued, name="tether_viz recorders: sender", daemon=True)
        self.sender.start()

    def _send_rows(self):
        if self.rows:
            from tether_viz.record.columns import stack  # here: numpy is not imported before an early fork

            with self._sigint_held():
                self._send("write", stack(self.rows))
                self.rows = []

    def _send(self, kind, arg):
        if self.local:
            for r in self.recorders:
                getattr(r, kind)(arg)
            return
        if self.failed:
            return
        if self.child_gone.is_set():
            self.failed = True
            self.process.join()
            raise _raised(self._child_error() or "the recorder process ended")
        with self._sigint_held():
            self.queue.put(ForkingPickler.dumps((kind, arg)))
        time.sleep(0)  # the GIL to the sender now: the run's compiled calls would hold it for many batches

    def _send_queued(self):
        """The sender thread: write the queued messages to the pipe, waiting when it is full, so that the run
        itself never waits (the child catches up when the run slows down)."""
        while (data := self.queue.get()) is not None:
            if self.child_gone.is_set():
                continue
            try:
                self.pipe.send_bytes(data)
            except OSError:  # BrokenPipeError: the child has ended
                self.child_gone.set()

    @contextlib.contextmanager
    def _sigint_held(self):
        """Ctrl-C (SIGINT) in this block is raised when it ends: a message cut short would garble the ones after
        it, and a batch stacked but not sent would be lost (or sent twice)."""
        previous = signal.getsignal(signal.SIGINT)
        if self.local or previous is None or threading.current_thread() is not threading.main_thread():
            yield  # no Python handler to defer; only the main thread is interrupted
            return
        caught = []
        signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)
            if caught:
                signal.raise_signal(signal.SIGINT)  # to the handler it was meant for

    def _child_error(self) -> str | tuple:
        """What went wrong in the child, which has ended (``_report``), or its exit code ("" if none)."""
        try:
            error = self.status.recv() if self.status.poll() else ""
        except (EOFError, OSError):
            error = ""
        code = self.process.exitcode
        return error or (f"the recorder process ended with exit code {code}" if code else "")


def _report(err: BaseException) -> str | tuple:
    """What the child reports of its error: a file with no room left as (errno, strerror, file), else the
    traceback."""
    if isinstance(err, OSError) and err.errno in NO_ROOM and err.filename:
        return (err.errno, err.strerror, err.filename)
    return traceback.format_exc()


def _raised(error: str | tuple) -> Exception:
    """The exception to raise here for what the child reported (``_report``)."""
    return OSError(*error) if isinstance(error, tuple) else RecorderError(error)


def _release_free_heap():
    """Give the C heap's free pages back to the OS before the fork (glibc's malloc_trim): where the run then
    allocates it gets fresh pages, not copies of pages it shares with the child (half the fork's cost)."""
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


def _close_all(recorders):
    """Close every recorder, then raise the first error."""
    error = None
    for r in recorders:
        try:
            r.close()
        except BaseException as err:  # the others are closed all the same
            error = error or err
    if error is not None:
        raise error


def _load(name: str):
    """The class "module:Class"."""
    module, _, qualname = name.partition(":")
    return getattr(importlib.import_module(module), qualname)


def _make(cls, arguments: tuple | dict):
    """``cls`` called with a tuple of arguments or a dict of keyword arguments."""
    return cls(**arguments) if isinstance(arguments, dict) else cls(*arguments)


def _serve(recorders, names, receive, send_end, report):
    """The child: import the classes ``names`` (if any) and make them when told, call the recorders with what
    arrives, then close them; report their error (``_report``; "" if none)."""
    send_end.close()  # the parent's end: the pipe then ends when the parent does
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit)
    error = ""
    try:
        if names:  # numpy is not imported yet: no BLAS threads, the child does no linear algebra
            os.environ["OPENBLAS_NUM_THREADS"] = "1"
        classes = [_load(name) for name in names]
        for module in PRELOAD if names else ():
            importlib.import_module(module)
        gc.freeze()  # the imports' objects: the collector need not walk them again
        while True:
            try:
                kind, arg = receive.recv()
            except EOFError:  # the simulating process is gone: close what was written
                break
            if kind == "close":
                break
            if kind == "make":
                recorders = [_make(cls, a) for cls, a in zip(classes, arg)]
                continue
            for r in recorders:
                getattr(r, kind)(arg)
    except BaseException as err:  # reported to the parent
        error = _report(err)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # closing is not cut short
        try:
            _close_all(recorders)
        except BaseException as err:
            error = error or _report(err)
        try:
            report.send(error)
        except OSError:  # the parent is gone
            pass


def _exit(signum, frame):
    raise SystemExit(128 + signum)
