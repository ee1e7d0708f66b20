"""Several browsers on one `tether-viz view` process (a recording written by `tether-viz run`), in Debian's headless
Chromium: each scrubs its own time; one goes away abruptly while its frames are streaming, and the others still get
theirs; the server is still up and its log has no traceback. And the views of clients that left are freed.
(Latency and memory: benchmarks/bench_viewers.py.)"""

import gc
import re
import subprocess
import sys
import time
import weakref

import pytest
from browser_support import VIEWER_CAMERA

CLIENTS = 3
"""Browsers on the viewer, not eight: each page draws the scene in software WebGL (Chromium's one GPU process) on
the test machine's 2 cores, so that eight take over a minute to load, and four about 30 s; three give one that
leaves and two survivors, one that plays and one whose frame must stay put. (Eight: benchmarks/bench_viewers.py.)"""
SHORT_TOML = """name = "short_20km"
[tether]
length_km = 20
diameter_mm = 1.0
links = 4
[run]
end_altitude_km = 120
output_step_s = 5.0
"""
PAGE_TIMEOUT_MS = 120_000
"""How long a page's element may take to answer: three pages drawing in software WebGL on 2 cores beside the rest
of the suite answer in seconds, but under a loaded machine a first frame has taken over 30 s (Playwright's
default)."""
VIEWPORT = {"width": 1000, "height": 720}
"""The canvas beside the panel (610 px) keeps the panel open (``viser_app.MIN_SCENE_PX``)."""
MOVED_JS = "v => document.querySelector('.mantine-Slider-thumb').getAttribute('aria-valuenow') !== v"
"""Whether the slider's value is no longer v (the page takes a click on it a little after the click returns)."""
SPOTS = (0.25, 0.5, 0.75)
AGAIN = (0.35, 0.6)
"""Where on the time slider's track each client clicks (fractions of its width), first and after one left: a
different time each, and a new one for each survivor."""


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """SHORT_TOML's run, an MCAP written by `tether-viz run`."""
    d = tmp_path_factory.mktemp("many_clients")
    (d / "short.toml").write_text(SHORT_TOML)
    mcap = d / "short.mcap"
    cmd = [sys.executable, "-m", "tether_viz", "run", "short.toml", "-q", "--no-rrd", "--mcap", str(mcap)]
    run = subprocess.run(cmd, cwd=d, capture_output=True)
    assert run.returncode == 0, run.stderr.decode()
    return mcap


@pytest.fixture(scope="module")
def frames(recording):
    from tether_viz.record.readback import load
    from tether_viz.view import build_frames

    return build_frames(load(recording))


@pytest.fixture(scope="module")
def viewer(recording):
    """`tether-viz view` on the recording: (process, url, its stderr log)."""
    log = recording.parent / "viewer.log"
    with log.open("w") as err:
        cmd = [sys.executable, "-m", "tether_viz", "view", str(recording), "--port", "0"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://\S+/", line)
    assert m, (line, log.read_text())
    yield proc, m.group(0), log
    proc.terminate()
    proc.wait(timeout=30)


def _shown(page) -> str | None:
    """The readout's time as the page shows it ("123.0 s")."""
    m = re.search(r"\btime\s+(-?[\d.]+ s)", page.locator("body").inner_text())
    return m and m.group(1)


def _wait_shown(page, want: str, timeout_s: float = 60.0) -> str | None:
    end = time.monotonic() + timeout_s
    while (shown := _shown(page)) != want and time.monotonic() < end:
        page.wait_for_timeout(200)
    return shown


def _wait_changed(page, shown: str, timeout_s: float = 60.0) -> bool:
    """Whether the readout's time moves on from ``shown`` within the timeout."""
    end = time.monotonic() + timeout_s
    while _shown(page) == shown and time.monotonic() < end:
        page.wait_for_timeout(200)
    return _shown(page) != shown


def _scrub(pages, fr, spots) -> list[str]:
    """Click each page's time slider track at its spot (a fraction of its width), as a user does, all before waiting
    for any; returns the readout's time of the frame at each slider's new value."""
    thumbs = [page.locator(".mantine-Slider-thumb").first for page in pages]
    before = [thumb.get_attribute("aria-valuenow") for thumb in thumbs]
    for page, spot in zip(pages, spots):
        box = page.locator(".mantine-Slider-root").first.bounding_box()
        page.mouse.click(box["x"] + spot * box["width"], box["y"] + box["height"] / 2)
    wants = []
    for page, thumb, b in zip(pages, thumbs, before):
        page.wait_for_function(MOVED_JS, arg=b, timeout=60000)  # the page has taken the click
        value = float(thumb.get_attribute("aria-valuenow"))
        wants.append(f"{fr.t[fr.index_at(value, tol=0.05 + 1e-9)]:.1f} s")
    return wants


@pytest.mark.browser
@pytest.mark.xdist_group("browser")  # one browser at a time: WebGL in software
def test_a_client_that_leaves_mid_stream_leaves_the_others_working(browser, viewer, frames):
    """Three clients scrub to three times: each shows its own. One plays (a frame streamed to it 30 times a second)
    and its browser context is closed abruptly mid-stream; the other two scrub again and each shows its new frame,
    one plays and its time advances while the other's stays; the server process is alive and its log has no
    traceback."""
    (proc, url, log), fr = viewer, frames
    contexts = [browser.new_context(viewport=VIEWPORT) for _ in range(CLIENTS)]
    for c in contexts:
        c.set_default_timeout(PAGE_TIMEOUT_MS)
    pages = [c.new_page() for c in contexts]
    for page in pages:
        page.goto(url + "?fixedDpr=1")
    for page in pages:
        page.get_by_role("cell", name="surface temperature").wait_for(timeout=120000)
    wants = _scrub(pages, fr, SPOTS)
    assert len(set(wants)) == CLIENTS, wants
    assert [_wait_shown(page, want) for page, want in zip(pages, wants)] == wants  # each its own, none moved

    leaving, *staying = pages
    leaving.get_by_role("button", name="Play").click()
    leaving.get_by_role("button", name="Pause").wait_for(timeout=30000)
    assert _wait_changed(leaving, wants[0]), "the playing client got no new frames"
    contexts[0].close()  # the tab and its websocket go away while frames are being sent to it

    before, wants = wants[1:], _scrub(staying, fr, AGAIN)
    assert all(w != b for w, b in zip(wants, before)), (before, wants)
    assert [_wait_shown(page, want) for page, want in zip(staying, wants)] == wants
    player = staying[0]
    player.get_by_role("button", name="Play").click()
    player.get_by_role("button", name="Pause").wait_for(timeout=30000)
    assert _wait_changed(player, wants[0]), "the survivor's Play did not advance its time"
    assert [_shown(page) for page in staying[1:]] == wants[1:]  # the others' stayed where they were

    for c in contexts[1:]:
        c.close()
    time.sleep(1.0)  # the server handles the disconnects
    assert proc.poll() is None, log.read_text()
    assert "Traceback" not in log.read_text(), log.read_text()


def test_views_of_clients_that_left_are_freed(frames):
    """Four clients (viser's websocket protocol, no browser) connect, each gets its own view, each view plays; their
    connections are cut mid-stream: the viewer drops every view and nothing keeps one alive; a client after them
    gets a view of its own."""
    import socket

    import msgspec
    import viser
    from websockets.sync.client import connect

    from tether_viz.view.viser_app import serve

    app = serve(frames, host="127.0.0.1", port=0)
    url = f"ws://127.0.0.1:{app.server.get_port()}"

    def visit(n: int) -> list:
        socks = [connect(url, subprotocols=[f"viser-v{viser.__version__}"]) for _ in range(n)]
        for ws in socks:
            ws.send(msgspec.msgpack.encode(VIEWER_CAMERA))
        end = time.monotonic() + 60
        while len(app.views) < n and time.monotonic() < end:
            time.sleep(0.05)
        views = list(app.views.values())
        for view in views:
            view.start_play()
        time.sleep(0.5)  # frames streaming to each
        for ws in socks:
            ws.socket.shutdown(socket.SHUT_RDWR)  # no closing handshake: the connection is just gone
            ws.socket.close()
        return [weakref.ref(v) for v in views]

    try:
        left = visit(4)
        assert len(left) == 4
        end = time.monotonic() + 30
        while app.views and time.monotonic() < end:
            time.sleep(0.05)
        assert not app.views
        gc.collect()
        assert [r() for r in left] == [None] * 4
        assert len(visit(1)) == 1  # the viewer still serves
    finally:
        app.stop()
