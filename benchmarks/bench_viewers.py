"""Many viewers on one `tether-viz view`: scrub-to-frame latency per client, and the server's memory.

Starts `tether-viz view RECORDING --port 0` as its own process on a recording written by `tether-viz run` (the
paper's 20 km / 1 mm case unless RECORDING is given). Its clients:

- pages in Debian's headless Chromium driven by Playwright (one browser, a context, i.e. a separate user, each). A
  page scrubs as a user does: it clicks the time slider's track at a random place and waits for its readout's time
  to show the frame of the slider's new value (the last frame at or before it, from the recording). Its latency is
  from the click's pointerdown to the readout's text changing to that value, both timed in the page.
- protocol clients: users whose browsers are elsewhere. Each speaks viser's websocket protocol (viser 1.1): it sends
  the slider's new value as a page does and times the readout's update arriving. The server does for it what it
  does for a page, and no rendering happens on this machine.

Each client has its own time (``viser_app.ClientView``): it waits for its own frame, never another's, and at the
end each readout must show that client's own last scrub.

Rounds, each client scrubbing SCRUBS times with a short pause between: one page alone; one page with CLIENTS - 1
protocol clients scrubbing at once (eight users on one server, the others' browsers on their own machines); CLIENTS
pages at once, twice (two waves). Goals (the reliability issue): a client's median scrub-to-frame latency under
GOAL_MS, alone and with CLIENTS at once; the server's RSS bounded: at most PER_CLIENT_MB a connected client above
its RSS before any, and no growth from wave to wave (WAVE_SLACK_MB) once the clients have left.

    python benchmarks/bench_viewers.py [RECORDING.mcap|.rrd] [--clients 8] [--scrubs 15]

CLIENTS pages all render in software WebGL on the same cores as the server (one GPU process for the browser), so
that round measures mostly the browsers: the script prints where the CPU time went.
"""

import argparse
import asyncio
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import msgspec
import numpy as np
import psutil
import viser
import websockets
import zstandard

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from browser_support import FLAGS, VIEWER_CAMERA  # noqa: E402  (what the browser tests use)

GOAL_MS = 100.0
"""The reliability issue: a client's median scrub-to-frame latency, alone and with eight at once."""
CLIENTS = 8
SCRUBS = 15
"""Timed scrubs per client per round."""
WARM_UP = 2
"""Untimed scrubs of each client first: a page just opened takes seconds for its first frames (shaders compiled,
the globe drawn in software), and a user does not scrub in them."""
PAUSE_S = (0.1, 0.4)
"""A client's pause between scrubs (uniform, s): a user looks at the frame before the next move."""
PER_CLIENT_MB = 30.0
"""Bound on the server's RSS per connected client: a view's scene handles, GUI and its websocket's queue (a few MB
each; the recording's arrays are shared by all views)."""
WAVE_SLACK_MB = 20.0
"""How much the server's RSS may differ after the second wave left from after the first (allocator noise): a
server that kept anything per client would grow by a wave's worth."""
VIEWPORT = {"width": 1000, "height": 720}
"""A small window whose canvas beside the panel (610 px) still keeps the panel open (``viser_app.MIN_SCENE_PX``)."""
OPEN_MS = 300000
"""How long a page may take to open, and a page's call to answer: eight opening at once on a busy 2-core machine
took three minutes."""
WAIT_MS = 30000
"""How long a client waits for its frame before the scrub counts as lost."""
WATCH_JS = """() => {
  const cell = () => { for (const td of document.querySelectorAll('td'))
      if (td.textContent.trim() === 'time') return td.nextElementSibling; return null; };
  const tv = window.__tv = {down: 0, log: [], want: null, done: null};
  document.addEventListener('pointerdown', e => { tv.down = e.timeStamp; }, true);
  let last = null;
  const look = () => {
    const c = cell(), v = c && c.textContent.trim();
    if (v === last) return;
    last = v;
    const now = performance.now();
    tv.log.push([now, v]);
    if (tv.log.length > 20) tv.log.shift();
    if (tv.done && v === tv.want && now >= tv.down) tv.done(now - tv.down);
  };
  new MutationObserver(look).observe(document.body, {subtree: true, childList: true, characterData: true});
  look();
  tv.until = (want, ms) => new Promise(resolve => {
    const hit = tv.log.find(([t, v]) => t >= tv.down && v === want);
    if (hit) return resolve(hit[0] - tv.down);
    tv.want = want;
    tv.done = (dt) => { tv.done = null; resolve(dt); };
    setTimeout(() => { if (tv.done) { tv.done = null; resolve(null); } }, ms);
  });
}"""
"""In the page: log each change of the readout's time (its text, when); ``until(text, ms)`` resolves with the ms from
the last pointerdown to the readout showing text (null if it does not within ms)."""
SHOWN_JS = "() => window.__tv.log.length ? window.__tv.log[window.__tv.log.length - 1][1] : null"
MOVED_JS = "v => document.querySelector('.mantine-Slider-thumb').getAttribute('aria-valuenow') !== v"


def recording(arg: str | None, tmp: Path) -> Path:
    """The recording to view: the one given, or the paper's case written by `tether-viz run`."""
    if arg:
        return Path(arg)
    toml = Path(__file__).resolve().parents[1] / "scenarios" / "paper_20km_1mm.toml"
    out = tmp / "paper_20km_1mm.mcap"
    cmd = [sys.executable, "-m", "tether_viz", "run", str(toml), "-q", "--no-rrd", "--mcap", str(out)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=tmp)
    return out


def start_viewer(path: Path, log: Path):
    """`tether-viz view path --port 0` as a process; (process, url)."""
    cmd = [sys.executable, "-m", "tether_viz", "view", str(path), "--port", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log.open("w"), text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://\S+/", line)
    if m is None:
        proc.kill()
        sys.exit(f"the viewer did not start: {line!r}; see {log}")
    return proc, m.group(0)


def rss_mb(proc: psutil.Process) -> float:
    return proc.memory_info().rss / 2**20


class User:
    """One client's scrubbing: ``move(ms)`` scrubs and returns the readout's time its frame shows (None: the slider
    did not take it within ms) and the one shown before; ``until(text, ms)`` the ms until the readout shows it
    (None: not within ms)."""

    def __init__(self, url: str, frames, rng):
        self.url, self.fr, self.rng = url, frames, rng
        self.latencies_ms: list[float] = []
        self.lost = 0
        self.last = None

    def frame_text(self, value: float) -> str:
        """The readout's time of the frame the viewer shows for slider value ``value``."""
        return f"{self.fr.t[self.fr.index_at(value, tol=0.05 + 1e-9)]:.1f} s"

    async def scrub(self, n: int, warm_up: int = 0):
        """n timed scrubs, after warm_up untimed ones (which may take up to OPEN_MS each)."""
        for k in range(warm_up + n):
            timed = k >= warm_up
            ms = WAIT_MS if timed else OPEN_MS
            want, shown = await self.move(ms)
            if want != shown:  # a scrub to the frame already shown changes nothing on screen
                dt = None if want is None else await self.until(want, ms)
                if timed and dt is None:
                    self.lost += 1
                elif timed:
                    self.latencies_ms.append(dt)
                self.last = want or self.last
            await asyncio.sleep(self.rng.uniform(*PAUSE_S))


class Page(User):
    """A user's page in the browser: clicks the time slider's track, reads the readout on screen."""

    def __init__(self, browser, url, frames, rng):
        super().__init__(url, frames, rng)
        self.browser = browser

    async def open(self):
        self.context = await self.browser.new_context(viewport=VIEWPORT)
        self.context.set_default_timeout(OPEN_MS)
        self.page = await self.context.new_page()
        await self.page.goto(self.url + "?fixedDpr=1")
        await self.page.get_by_role("cell", name="surface temperature").wait_for()
        await self.page.evaluate(WATCH_JS)
        self.slider = self.page.locator(".mantine-Slider-root").first
        self.thumb = self.page.locator(".mantine-Slider-thumb").first

    async def move(self, ms: float):
        from playwright.async_api import TimeoutError as PlaywrightTimeout

        box = await self.slider.bounding_box()
        shown = await self.shown()
        before = await self.thumb.get_attribute("aria-valuenow")
        t_max = float(await self.thumb.get_attribute("aria-valuemax"))
        spot = self.rng.uniform(0.02, 0.98)
        while abs(spot * t_max - float(before)) < 0.05 * t_max:  # far enough to move the slider
            spot = self.rng.uniform(0.02, 0.98)
        await self.page.mouse.click(box["x"] + spot * box["width"], box["y"] + box["height"] / 2)
        try:
            await self.page.wait_for_function(MOVED_JS, arg=before, timeout=ms)
        except PlaywrightTimeout:
            return None, shown
        return self.frame_text(float(await self.thumb.get_attribute("aria-valuenow"))), shown

    async def until(self, want: str, ms: float):
        return await self.page.evaluate("([w, ms]) => window.__tv.until(w, ms)", [want, ms])

    async def shown(self):
        return await self.page.evaluate(SHOWN_JS)

    async def close(self):
        await self.context.close()


class Protocol(User):
    """A user whose browser is elsewhere: viser's websocket protocol (viser 1.1), scrubbing as its slider does."""

    async def open(self):
        ws_url = self.url.replace("http://", "ws://")
        self.ws = await websockets.connect(ws_url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self.text, self.when, self.slider, self.readout = None, 0.0, None, None
        self.changed = asyncio.Event()
        self.reader = asyncio.create_task(self._read())
        # viser counts a client as connected from its first camera report: a page's canvas beside the panel
        await self.ws.send(msgspec.msgpack.encode(VIEWER_CAMERA))
        while self.text is None or self.slider is None:
            await self._next_change()
        self.t_max = float(self.fr.t[-1])

    async def _read(self):
        """Keep the readout's time (and when it changed) from the server's message windows; ``changed`` is set after
        each window."""
        dec = zstandard.ZstdDecompressor()
        async for raw in self.ws:
            size, packed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
            window = msgspec.msgpack.decode(dec.decompress(raw[16 : 16 + packed], max_output_size=size))
            for m in window["messages"]:
                kind, props = m["type"], m.get("props") or {}
                if kind == "GuiSliderMessage" and props.get("label") == "Time [s]":
                    self.slider = m["uuid"]
                elif kind == "GuiMarkdownMessage" and props.get("_markdown", "").startswith("| state |"):
                    self.readout = m["uuid"]
                    self._show(props["_markdown"])
                elif kind == "GuiUpdateMessage" and m["uuid"] == self.readout and "_markdown" in m["updates"]:
                    self._show(m["updates"]["_markdown"])
            self.changed.set()

    def _show(self, markdown: str):
        self.text = re.search(r"\| time \| ([^|]+?) \|", markdown).group(1)
        self.when = time.perf_counter()

    async def _next_change(self, ms: float = WAIT_MS):
        self.changed.clear()
        await asyncio.wait_for(self.changed.wait(), ms / 1e3)

    async def move(self, ms: float):
        shown, value = self.text, round(self.rng.uniform(0.02, 0.98) * self.t_max, 1)
        self.sent = time.perf_counter()
        msg = {"type": "GuiUpdateMessage", "uuid": self.slider, "updates": {"value": value}}
        await self.ws.send(msgspec.msgpack.encode(msg))
        return self.frame_text(value), shown

    async def until(self, want: str, ms: float):
        try:
            while self.text != want:
                await self._next_change(ms)
        except TimeoutError:
            return None
        return (self.when - self.sent) * 1e3

    async def shown(self):
        return self.text

    async def close(self):
        await self.ws.close()
        self.reader.cancel()


class Sampler:
    """The server's peak RSS (MB) while a round runs, sampled every 0.2 s."""

    def __init__(self, proc: psutil.Process):
        self.proc, self.peak = proc, rss_mb(proc)

    async def run(self, stop: asyncio.Event):
        while not stop.is_set():
            self.peak = max(self.peak, rss_mb(self.proc))
            await asyncio.sleep(0.2)


def cpu_s(procs) -> float:
    total = 0.0
    for p in procs:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


async def round_(browser, url, fr, pages, protocols, scrubs, server, seed):
    """``pages`` pages and ``protocols`` protocol clients open the viewer, scrub at once, and leave. Returns the
    pages' latencies (ms), the protocol clients', the scrubs lost, the server's peak RSS (MB) from the first opening
    to the last scrub, whether each client's readout shows its own last scrub, and (this process and its browser's
    CPU s, the server's CPU s, wall s) while they scrubbed."""
    rngs = np.random.default_rng(seed).spawn(pages + protocols)
    users = [Page(browser, url, fr, r) for r in rngs[:pages]] + [Protocol(url, fr, r) for r in rngs[pages:]]
    stop = asyncio.Event()
    sampler = Sampler(server)
    watch = asyncio.create_task(sampler.run(stop))
    t_open = time.perf_counter()
    await asyncio.gather(*(u.open() for u in users))
    await asyncio.gather(*(u.scrub(0, WARM_UP) for u in users))
    print(f"  {pages} page(s), {protocols} protocol client(s) open in {time.perf_counter() - t_open:.0f} s", flush=True)
    here = [psutil.Process(), *psutil.Process().children(recursive=True)]
    cpu0, srv0, t0 = cpu_s(here), cpu_s([server]), time.perf_counter()
    await asyncio.gather(*(u.scrub(scrubs) for u in users))
    srv = cpu_s([server]) - srv0
    cpu = (cpu_s(here) - cpu0 - srv, srv, time.perf_counter() - t0)
    own = [await u.shown() == u.last for u in users]
    stop.set()
    await watch
    for u in users:
        await u.close()
    page_ms = [x for u in users[:pages] for x in u.latencies_ms]
    protocol_ms = [x for u in users[pages:] for x in u.latencies_ms]
    return page_ms, protocol_ms, sum(u.lost for u in users), sampler.peak, own, cpu


def verdict_ms(median: float) -> str:
    return f"< {GOAL_MS:g} ms: met" if median < GOAL_MS else f"< {GOAL_MS:g} ms: MISSED by {median / GOAL_MS - 1:.0%}"


def row(name: str, lat: list, lost: int = 0, own: str = "", goal: bool = True) -> str:
    q = np.percentile(lat, [50, 95, 100]) if lat else [np.nan] * 3
    return (
        f"| {name} | {len(lat)} | {q[0]:.0f} ms | {q[1]:.0f} ms | {q[2]:.0f} ms | {lost} | {own} "
        f"| {verdict_ms(q[0]) if goal else ''} |"
    )


async def settle(server: psutil.Process, seconds: float = 5.0) -> float:
    """The server's RSS once the clients have been gone a few seconds."""
    await asyncio.sleep(seconds)
    return rss_mb(server)


async def main_async(args, path: Path, log: Path):
    from playwright.async_api import async_playwright

    from tether_viz.record.readback import load
    from tether_viz.view import build_frames

    fr = build_frames(load(path))
    proc, url = start_viewer(path, log)
    server = psutil.Process(proc.pid)
    n = args.clients
    print(f"recording: {path} ({fr.n} frames); viewer at {url} (pid {proc.pid})")
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start", flush=True)
    rows, mem, cpus = [], [], []
    try:
        async with async_playwright() as p:
            browser = await p.chromium.launch(executable_path=shutil.which("chromium"), headless=True, args=FLAGS)
            await asyncio.sleep(2.0)
            before = rss_mb(server)
            bound = before + n * PER_CLIENT_MB
            mem.append(("before any client", before, ""))
            after = []
            for name, pages, protocols, seed in (
                ("1 page alone", 1, 0, 1),
                (f"1 page, {n - 1} protocol clients at once", 1, n - 1, 2),
                (f"{n} pages at once, wave 1", n, 0, 3),
                (f"{n} pages at once, wave 2", n, 0, 4),
            ):
                page_ms, protocol_ms, lost, peak, own, cpu = await round_(
                    browser, url, fr, pages, protocols, args.scrubs, server, seed
                )
                rows.append(row(name, page_ms, lost, f"{sum(own)} of {len(own)}"))
                if protocols:
                    rows.append(row(f"  its {protocols} protocol clients (the server's part)", protocol_ms, goal=False))
                cpus.append((name, cpu))
                ok = "met" if peak <= bound else "MISSED"
                mem.append((f"{name} (peak)", peak, f"≤ {bound:.0f} MB: {ok}" if pages + protocols == n else ""))
                after.append(await settle(server))
                mem.append(("after they left", after[-1], ""))
            await browser.close()
        drift = after[-1] - after[-2]
        ok = "met" if abs(drift) <= WAVE_SLACK_MB else "MISSED"
        mem[-1] = (
            "after wave 2 left",
            after[-1],
            f"within {WAVE_SLACK_MB:g} MB of after wave 1 ({drift:+.0f} MB): {ok}",
        )
        alive = proc.poll() is None
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    print("\n| clients | scrubs timed | median | p95 | max | lost | own frame at the end | goal (median) |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print("\n| server RSS | MB | bound |")
    print("|---|---|---|")
    for name, mb, b in mem:
        print(f"| {name} | {mb:.0f} | {b} |")
    print(f"\nCPU while the clients scrubbed (load average {os.getloadavg()[0]:.1f} at the end):")
    for name, (browsers, srv, wall) in cpus:
        print(
            f"  {name}: {wall:.1f} s wall; the browser and this script {browsers:.1f} s of CPU, the server {srv:.1f} s"
        )
    text = log.read_text()
    print(
        f"\nserver: {'alive' if alive else 'DIED'} to the end; its log: {text.count('Traceback')} tracebacks, "
        f"{text.count('Warning')} warnings"
    )
    if "Traceback" in text or "Warning" in text:
        print(text[-3000:])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recording", nargs="?", help=".mcap or .rrd (default: `tether-viz run` the paper's case)")
    ap.add_argument("--clients", type=int, default=CLIENTS)
    ap.add_argument("--scrubs", type=int, default=SCRUBS)
    args = ap.parse_args()
    if shutil.which("chromium") is None:
        sys.exit("needs Debian's chromium (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = recording(args.recording, tmp)
        asyncio.run(main_async(args, path, tmp / "viewer.log"))


if __name__ == "__main__":
    main()
