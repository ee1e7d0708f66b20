"""What the browser tests and benchmarks share: Debian's chromium, its flags, where screenshots go, and the
camera report a client sends viser."""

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

VIEWER_CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.0, 0.0, 10.0),
    "fov": 1.3,
    "near": 0.01,
    "far": 1e3,
    "image_height": 720,
    "image_width": 610,
    "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}
"""A browser's first camera report (viser 1.1's websocket message): viser counts a client as connected from it."""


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
