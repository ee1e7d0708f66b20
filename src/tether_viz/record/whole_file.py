"""Output files written whole: a temporary file beside the target, renamed over it once complete, so that a
reader sees the old file or the whole new one, never a part (a kill, a full disk)."""

import contextlib
import os
from pathlib import Path


@contextlib.contextmanager
def replacing(path):
    """A binary file to write in place of ``path``: a temporary file beside it, renamed over ``path`` when the
    block ends, so that ``path`` is the old file or the whole new one, never a part. An OSError names ``path``."""
    path = Path(path)
    partial = path.with_name(f".{path.name}.partial")
    try:
        with open(partial, "wb") as f:
            yield f
        os.replace(partial, path)
    except OSError as err:
        raise OSError(err.errno, err.strerror, str(path)) from None
    finally:
        partial.unlink(missing_ok=True)
