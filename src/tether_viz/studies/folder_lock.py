"""One study, dispersion or design search at a time in an output folder: two would append to the same logs (two
copies of a sample, a journal whose trials both claim). The lock is an ``flock`` on ``DIR/.tether-viz.lock``, which
the system lets go when its process ends, however it ends (a kill included)."""

import fcntl
import functools
import inspect
import os
from pathlib import Path

LOCK_NAME = ".tether-viz.lock"


class FolderBusy(ValueError):
    """The output folder is in use by another tether-viz process."""


def one_at_a_time(run):
    """Run ``run(..., out_dir, ...)`` holding the lock of its ``out_dir`` (made if missing); FolderBusy if another
    process holds it."""
    signature = inspect.signature(run)

    @functools.wraps(run)
    def locked(*args, **kwargs):
        out_dir = Path(signature.bind(*args, **kwargs).arguments["out_dir"])
        out_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(out_dir / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise FolderBusy(
                    f"{out_dir}: another tether-viz study, dispersion or design search is writing here; wait for it "
                    "to finish, or choose another --out"
                ) from None
            return run(*args, **kwargs)
        finally:
            os.close(fd)  # lets the lock go

    return locked
