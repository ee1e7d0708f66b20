"""Slider-to-update latency of the viser viewer on the default recording (the paper's 20 km / 1 mm case).

Prints (1) the server side: time to push frame i (scene + readout + plots + profile) over random jumps,
and (2) end to end in Debian's headless Chromium: from the mousedown on the time slider's track to
the readout in the page showing the new time (client -> server -> client, React render).
Usage: python benchmarks/bench_viewer.py [RECORDING.mcap|.rrd]   (default: simulate the built-in case)
"""

import shutil
import sys
import time

import numpy as np


def pct(a, q):
    return float(np.percentile(np.asarray(a) * 1e3, q))


def main():
    from tether_viz.view import build_frames
    from tether_viz.view.viser_app import ClientView, serve

    if len(sys.argv) > 1:
        from tether_viz.record.readback import load

        result = load(sys.argv[1])
        what = sys.argv[1]
    else:
        from tether_viz.cli import _scenario
        from tether_viz.run.simulation import simulate

        t0 = time.perf_counter()
        result = simulate(_scenario(None))
        what = f"default scenario (simulated in {time.perf_counter() - t0:.1f} s)"
    t0 = time.perf_counter()
    fr = build_frames(result)
    t_build = time.perf_counter() - t0
    print(f"recording: {what}; {fr.n} frames, {fr.nodes_rel.shape[1]} nodes; precompute {t_build * 1e3:.0f} ms")
    rng = np.random.default_rng(0)
    app = serve(fr, host="127.0.0.1", port=0)
    try:
        view = ClientView(app, app.server)  # one view without a browser: the server side alone
        for i in rng.integers(0, fr.n, 300):
            view.set_frame(int(i))
        lat = list(view.latencies)[-300:]
    finally:
        app.stop()
    print(
        f"server side, set_frame over 300 random jumps: median {pct(lat, 50):.2f} ms, p95 {pct(lat, 95):.2f} ms, "
        f"max {pct(lat, 100):.2f} ms"
    )
    chromium = shutil.which("chromium")
    if chromium is None:
        print("end to end: skipped (no chromium)")
        return
    app = serve(fr, host="127.0.0.1", port=0)  # a fresh server: the browser's own view is its only one
    try:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            b = p.chromium.launch(
                executable_path=chromium,
                headless=True,
                args=[
                    "--no-sandbox",
                    "--disable-gpu",
                    "--enable-unsafe-swiftshader",
                    "--disable-quic",
                    "--disable-background-networking",
                ],
            )
            page = b.new_page(viewport={"width": 1100, "height": 720})
            page.goto(f"http://127.0.0.1:{app.server.get_port()}/")
            page.get_by_text("Connected").wait_for(timeout=30000)
            page.wait_for_timeout(2000)
            page.evaluate("""() => {
              window.__tv = {down: 0, changes: []};
              document.addEventListener('mousedown', () => { window.__tv.down = performance.now(); }, true);
              const cell = () => { for (const td of document.querySelectorAll('td'))
                  if (td.textContent.trim() === 'time') return td.nextElementSibling; return null; };
              let last = cell() && cell().textContent;
              new MutationObserver(() => { const c = cell(); const v = c && c.textContent;
                  if (v !== last) { last = v; window.__tv.changes.push([performance.now(), v]); } })
                .observe(document.body, {subtree: true, childList: true, characterData: true});
            }""")
            box = page.locator(".mantine-Slider-root").first.bounding_box()
            e2e = []
            for frac in rng.uniform(0.02, 0.98, 25):
                n0 = page.evaluate("window.__tv.changes.length")
                page.mouse.click(box["x"] + frac * box["width"], box["y"] + box["height"] / 2)
                end = time.time() + 10
                while page.evaluate("window.__tv.changes.length") == n0 and time.time() < end:
                    page.wait_for_timeout(5)
                down, ch = page.evaluate("[window.__tv.down, window.__tv.changes[window.__tv.changes.length - 1]]")
                if ch and ch[0] > down:
                    e2e.append((ch[0] - down) / 1e3)
                page.wait_for_timeout(150)
            b.close()
        print(
            f"end to end in headless chromium (software WebGL), slider mousedown -> readout updated, "
            f"{len(e2e)} moves: median {pct(e2e, 50):.1f} ms, p95 {pct(e2e, 95):.1f} ms, max {pct(e2e, 100):.1f} ms"
        )
    finally:
        app.stop()


if __name__ == "__main__":
    main()
