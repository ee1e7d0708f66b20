"""What the browser tests share: Debian's chromium, its flags, and where screenshots go."""

import os
import shutil
import time
from pathlib import Path

import pytest

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--disable-background-networking",
]


def chromium_path() -> str:
    """Debian's chromium; a failure under CI, a skip elsewhere."""
    path = shutil.which("chromium")
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed but CI is set: the browser tests must run in CI")
        pytest.skip("chromium not installed (set CI=true to make this a failure)")
    return path


def only_view(app, timeout_s: float = 60.0):
    """The ``ClientView`` of the one browser on a live viewer, once the viewer has built it."""
    end = time.monotonic() + timeout_s
    while len(app.views) != 1:
        assert time.monotonic() < end, f"{len(app.views)} views on the viewer, not one"
        time.sleep(0.1)
    return next(iter(app.views.values()))
