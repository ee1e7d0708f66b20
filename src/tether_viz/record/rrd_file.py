"""RrdFile: the .rrd file behind rerun's FileSink, written here so that a write that fails is an error here.

rerun-sdk 0.41's FileSink stops at the first write its file refuses (a full disk, a file-size limit) and says so
only in a log line; every flush of the recording then waits forever. So the sink is given a pipe
(``/dev/fd/N``) and a thread copies what comes out of it into the file: a write the file refuses is kept as an
OSError naming the file and raised at the next ``drain`` (after each flush of the recording) and at ``close``,
while the thread goes on reading the pipe, so the sink never stops and the recording closes. The file then holds
everything up to the failure, cut within a message (``tether_viz.record.readback`` reads it with
``salvage=True``). The bytes are the sink's own, in the order it writes them. Where a pipe cannot be opened by
name (no ``/dev/fd``: Windows) the sink writes the file itself.
"""

import os
import select
import struct
import threading
import time
from pathlib import Path

READ_BYTES = 1 << 20
"""Bytes taken from the pipe at a time (the most a pipe holds on Linux, ``/proc/sys/fs/pipe-max-size``)."""
DRAIN_POLL_S = 0.001
"""How often ``drain`` looks whether the pipe is empty (s): a flush of a batch takes about a millisecond."""
STOP_POLL_S = 0.05
"""How often the idle thread looks whether ``close`` has told it to stop (s): it cannot wait for the pipe's end,
which never comes while a process forked meanwhile holds a copy of its writing end."""
PIPED = os.path.isdir("/dev/fd")
"""Whether the sink can be given the pipe (Linux, macOS)."""


class RrdFile:
    """Write ``path`` from a pipe whose writing end rerun's FileSink opens at ``sink_path``."""

    def __init__(self, path):
        self.path = Path(path)
        self.thread, self.closing = None, False
        self.error = None  # the OSError of a write the file refused; nothing is written after it
        if not PIPED:
            self.sink_path = str(self.path)
            return
        self.file = open(self.path, "wb", buffering=0)  # what is copied reaches the OS at once
        self.read_fd, self.write_fd = os.pipe()
        self.sink_path = f"/dev/fd/{self.write_fd}"
        self.lock = threading.Lock()  # held from a read of the pipe until its bytes are in the file
        self.thread = threading.Thread(target=self._copy, name="tether_viz rrd file", daemon=True)
        self.thread.start()

    def drain(self):
        """Wait until what the sink has written to the pipe is in the file; raise the error of a write refused."""
        self._wait_copied()
        if self.error is not None:
            raise self.error

    def close(self):
        """Copy the rest and close the file, once the sink has written it all (``RecordingStream.disconnect``
        returns when it has); raise the error of a write refused."""
        if self.thread is None:
            return
        os.close(self.write_fd)
        self._wait_copied()
        self.closing = True
        self.thread.join()
        os.close(self.read_fd)
        self.file.close()
        if self.error is not None:
            raise self.error

    def _wait_copied(self):
        while self.thread is not None:
            with self.lock:
                if _unread(self.read_fd) == 0:
                    return
            time.sleep(DRAIN_POLL_S)

    def _copy(self):
        """The thread: copy the pipe into the file until its end, or until ``close`` says that all is in."""
        poller = select.poll()  # not select(): a descriptor above 1023 is out of its range
        poller.register(self.read_fd, select.POLLIN)
        while not self.closing:
            if not poller.poll(STOP_POLL_S * 1000):  # ms
                continue
            with self.lock:
                data = os.read(self.read_fd, READ_BYTES)
                if not data:  # every writing end is closed
                    return
                if self.error is None:
                    self._write(memoryview(data))

    def _write(self, data):
        try:
            while data:  # an unbuffered write may take less than it is given (the last bytes that fit)
                data = data[self.file.write(data) :]
        except OSError as err:
            self.error = OSError(err.errno, err.strerror, str(self.path))


def _unread(fd: int) -> int:
    """Bytes waiting in the pipe ``fd`` (FIONREAD)."""
    import fcntl  # POSIX only, as the pipe
    import termios

    return struct.unpack("i", fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0"))[0]
