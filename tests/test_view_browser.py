"""The viewer in a real headless Chromium (Debian's, driven by Playwright): live viser GUI, the tether's
temperature colours and breaks on screen (the offline HTML: tests/test_view_offline_html.py; the Rerun
web viewer: tests/test_rerun_browser.py). Screenshots go to test-artifacts/. Skipped only when chromium is
absent and CI is unset."""

import re
import time
from pathlib import Path

import numpy as np
import pytest

from browser_support import ARTIFACTS, only_view

from tether_viz.view.panel import sig

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]  # one browser at a time: WebGL in software

SHORT = {
    "name": "short_20km",
    "tether": {"length_km": 20, "diameter_mm": 1.0, "links": 4},
    "run": {"end_altitude_km": 120, "output_step_s": 5.0},
}


@pytest.fixture(scope="module")
def result():
    from tether_viz.scenario.case import from_dict
    from tether_viz.run.simulation import simulate

    return simulate(from_dict(SHORT))


def _not_background(png: Path, box=None) -> float:
    """Fraction of pixels (in box) that differ clearly from the most common colour."""
    from PIL import Image

    im = np.asarray(Image.open(png).convert("RGB")).astype(int)
    if box is not None:
        x0, y0, x1, y1 = box
        im = im[y0:y1, x0:x1]
    flat = im.reshape(-1, 3)
    vals, counts = np.unique(flat, axis=0, return_counts=True)
    bg = vals[np.argmax(counts)]
    return float(np.mean(np.abs(flat - bg).sum(axis=1) > 30))


def _readout(page, timeout_s: float = 30.0) -> dict:
    """The readout's values, once the GUI panel shows them (a loaded machine renders the panel late)."""
    deadline = time.monotonic() + timeout_s
    while True:
        text = page.locator("body").inner_text()
        m = re.search(r"\btime\s+(-?[\d.]+) s", text)
        ph = re.search(r"\bphase\s+(swing|reentry)", text)
        alt = re.search(r"\baltitude\s+(-?[\d.]+) km", text)
        tt = re.search(r"tether temperature\s+(\S+)", text)
        sf = re.search(r"tether safety factor\s+(\S+)", text)
        att = re.search(r"tether links attached\s+(\d+) of (\d+)", text)
        if (m and ph and alt and tt and sf and att) or time.monotonic() > deadline:
            break
        page.wait_for_timeout(250)
    assert m and ph and alt and tt and sf and att, text[:2000]
    return {
        "t": float(m.group(1)),
        "phase": ph.group(1),
        "altitude": float(alt.group(1)),
        "tether_T": tt.group(1),
        "safety": sf.group(1),
        "attached": int(att.group(1)),
        "links": int(att.group(2)),
    }


def _check_sig(text: str, value: float):
    """A readout value shows 2-3 significant digits (trailing zeros of an integer are not) and agrees with value
    to them."""
    num = text.lstrip("-")
    digits = num.replace(".", "").lstrip("0") if "." in num else num.strip("0")
    assert 2 <= len(digits) <= 3 and abs(float(text) / value - 1) < 0.005, (text, value)


def _panel_box(page) -> dict:
    """Screenshot clip of the GUI panel (docked right of the scene)."""
    vw, vh = page.viewport_size["width"], page.viewport_size["height"]
    return {"x": vw - 390, "y": 0, "width": 390, "height": min(vh, 700)}


def _canvas_box(page) -> tuple:
    """(x, y, width, height) in CSS px of viser's 3-D canvas: the window left of the docked GUI panel."""
    r = page.evaluate("() => window.__viserMutable.canvas.getBoundingClientRect().toJSON()")
    return r["x"], r["y"], r["width"], r["height"]


def _wait_readout(page, pred, timeout=20.0):
    end = time.time() + timeout
    while True:
        r = _readout(page)
        if pred(r) or time.time() > end:
            return r
        page.wait_for_timeout(200)


def test_live_viewer(browser, result):
    from tether_viz.view import build_frames
    from tether_viz.view.viser_app import serve

    fr = build_frames(result)
    app = serve(fr, host="127.0.0.1", port=0)
    try:
        port = app.server.get_port()
        page = browser.new_page(viewport={"width": 1100, "height": 720})
        page.goto(f"http://127.0.0.1:{port}/")
        page.get_by_text("Connected").wait_for(timeout=30000)
        r0 = _wait_readout(page, lambda r: r["t"] == 0.0)
        assert r0["t"] == 0.0 and r0["phase"] == "swing"
        view = only_view(app)  # the page's own scene, GUI and time
        earth0 = np.array(view.nodes.earth.position)

        # 1. move the time slider: click at the middle of its track
        track = page.locator(".mantine-Slider-root").first
        box = track.bounding_box()
        page.mouse.click(box["x"] + 0.5 * box["width"], box["y"] + box["height"] / 2)
        r1 = _wait_readout(page, lambda r: r["t"] > 0)
        t_mid = 0.5 * fr.t[-1]
        assert abs(r1["t"] - t_mid) < 0.15 * fr.t[-1], (r1, t_mid)
        i1 = view.frame
        assert abs(fr.t[i1] - r1["t"]) < 5.1 and r1["phase"] == fr.phase[i1]
        assert abs(r1["altitude"] / (fr.altitude[i1] / 1e3) - 1) < 0.005  # 3 significant digits
        # the scene moved: the Earth's node is at -origin (floating origin), the tether follows the nodes
        np.testing.assert_allclose(view.nodes.earth.position, -fr.origin_km[i1], rtol=0, atol=1e-6)
        assert np.linalg.norm(np.array(view.nodes.earth.position) - earth0) > 100.0
        np.testing.assert_allclose(view.nodes.tether.points[:, 0] + fr.origin_km[i1], fr.nodes_km[i1, :-1], atol=1e-3)

        # 2. a phase button: Release
        page.get_by_role("button", name="Release").click(force=True)
        i_rel = fr.event_index("release")
        r2 = _wait_readout(page, lambda r: abs(r["t"] - fr.t[i_rel]) < 0.06)
        assert abs(r2["t"] - result.event_time("release")) < 0.06 and r2["phase"] == "reentry"
        assert view.frame == i_rel
        np.testing.assert_allclose(view.nodes.station.position, fr.station_rel[i_rel], atol=1e-6)
        page.screenshot(path=str(ARTIFACTS / "viewer_release.png"))

        # 3. play: time advances, the button turns into Pause; pause again
        page.get_by_role("button", name="Play").click(force=True)
        page.get_by_role("button", name="Pause").wait_for(timeout=10000)
        r3 = _wait_readout(page, lambda r: r["t"] > r2["t"] + 20)
        assert r3["t"] > r2["t"] + 20, (r2, r3)
        assert view.frame > i_rel
        page.get_by_role("button", name="Pause").click(force=True)
        page.get_by_role("button", name="Play").wait_for(timeout=10000)
        assert not view.playing

        # 4. jump to the end and check the pixels of the scene are not all background
        page.get_by_role("button", name="End").click(force=True)
        r4 = _wait_readout(page, lambda r: abs(r["t"] - fr.t[-1]) < 0.1)
        assert abs(r4["t"] - fr.t[-1]) < 0.1 and abs(r4["altitude"] - 120.0) < 0.5
        page.wait_for_timeout(1000)
        shot = ARTIFACTS / "viewer_end.png"
        page.screenshot(path=str(shot))
        assert _not_background(shot, (0, 0, 700, 720)) > 0.05
        page.close()
    finally:
        app.stop()


PLOT_JS = """() => Object.values(window.__viserTestpoints.uplots).map(({chart: u}) => ({
    title: u.root.querySelector(".u-title").textContent, x: [u.scales.x.min, u.scales.x.max],
    y: [u.scales.y.min, u.scales.y.max], bbox: [u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height],
    png: u.ctx.canvas.toDataURL("image/png"), pr: devicePixelRatio, box: (r => [r.x, r.y, r.width, r.height])(
        u.root.getBoundingClientRect()),
    axes: u.axes.map(a => ({label: a.label, side: a.side, splits: a._splits, values: a._values,
                            pos: a._splits.map(v => u.valToPos(v, a.scale, true))})),
    legend: [...u.root.querySelectorAll(".u-legend")].filter(e => e.offsetParent !== null)
        .map(e => [...e.querySelectorAll(".u-series")].filter(r => r.offsetParent !== null)
        .map(r => r.textContent.trim()))}))"""
"""Per uPlot chart on the page (viser's testpoint registry): title, x and y scales, plot area, canvas, the axes as
uPlot drew them (label, tick values and their text, tick positions in canvas pixels), the visible legend's rows."""


SHOWN_JS = """([t, ts]) => Object.values(window.__viserTestpoints.uplots).every(({chart: u}) => {
    const d = u.data, cursor = d[d.length - 1];
    return u.root.querySelector(".u-title").textContent.startsWith("T [K]") ? d[1][0] === ts
        : d[0][cursor.findIndex(Number.isFinite)] === t; })"""
"""Whether the charts hold frame i's data: the cursor at t[i], the profile's surface temperature."""


EDGE = 2
"""Pixels kept around a plot area: a stroke at the data's minimum or maximum is centred on the area's edge."""


def _plot_area(entry) -> np.ndarray:
    """The chart's plot area with EDGE pixels around it, as (h + 2 EDGE, w + 2 EDGE, 4) RGBA device pixels."""
    import base64
    import io

    from PIL import Image

    png = base64.b64decode(entry["png"].split(",", 1)[1])
    im = np.asarray(Image.open(io.BytesIO(png)).convert("RGBA")).astype(int)
    x0, y0, w, h = (int(round(v)) for v in entry["bbox"])
    im = np.pad(im, ((EDGE, EDGE), (EDGE, EDGE), (0, 0)))  # the plot area may touch the canvas' edge
    return im[y0 : y0 + h + 2 * EDGE, x0 : x0 + w + 2 * EDGE]


def _stroke_mask(px: np.ndarray, colour: str) -> np.ndarray:
    """Opaque pixels of one series' stroke colour (#rrggbb)."""
    rgb = np.array([int(colour[k : k + 2], 16) for k in (1, 3, 5)])
    return (px[..., 3] > 128) & (np.abs(px[..., :3] - rgb).sum(axis=2) < 60)


def _bright(px: np.ndarray) -> np.ndarray:
    """Opaque light pixels: axis text (#dddddd on the dark theme), not the grid (#444444) nor the curves."""
    return (px[..., 3] > 100) & (px[..., :3].min(axis=2) > 150)


def _check_axes(e):
    """Both axes labelled with a unit; at least 3 ticks, each with its value drawn beside it; no tick label cut
    by the canvas' edge; a legend naming the curves where a plot has two."""
    import base64
    import io

    from PIL import Image

    title = e["title"]
    x_ax, y_ax = sorted(e["axes"], key=lambda a: a["side"] != 2)  # side 2: bottom, 3: left
    assert x_ax["side"] == 2 and y_ax["side"] == 3, title
    assert x_ax["label"] == ("depth [mm]" if title.startswith("T [K]") else "time [s]"), (title, x_ax["label"])
    assert re.fullmatch(r"[a-z -]+ \[\S+\]", y_ax["label"]), (title, y_ax["label"])
    im = np.asarray(Image.open(io.BytesIO(base64.b64decode(e["png"].split(",", 1)[1]))).convert("RGBA")).astype(int)
    text = _bright(im)
    assert not (text[:2].any() or text[-2:].any() or text[:, :2].any() or text[:, -2:].any()), (
        title,
        "a label touches the canvas' edge",
    )
    pr = e["pr"]
    left, top, w, h = e["bbox"]  # canvas pixels
    for ax, (lo, hi) in ((x_ax, e["x"]), (y_ax, e["y"])):
        assert len(ax["splits"]) >= 3 and all(lo <= v <= hi for v in ax["splits"]), (title, ax)
        assert [float(v) for v in ax["values"]] == pytest.approx(ax["splits"], abs=1e-9), (title, ax)
        for p in ax["pos"]:  # the tick's value: light pixels next to the tick, below (x) or left of (y) the area
            p = int(round(p))
            band = (
                text[int(top + h + 10 * pr) : int(top + h + 30 * pr), p - 3 : p + 4]
                if ax is x_ax
                else text[p - 3 : p + 4, int(24 * pr) : int(left - 10 * pr)]
            )
            assert band.any(), (title, ax["label"], p)
    assert e["legend"] == ([["inertial", "air-relative", "now"]] if title.startswith("Speed") else []), (
        title,
        e["legend"],
    )


def _check_plots(page, fr, i):
    """Every plot spans its data; every curve is drawn where frame i's data put it; the cursor stands at t[i];
    the layer interfaces are marked."""
    t, t_end, depth_mm = fr.t, float(fr.t[-1]), fr.depth * 1e3
    curves = {  # per plot, in drawing order: (stroke colour, x, y)
        "Altitude [km]": [("#1f77b4", t, fr.altitude / 1e3)],
        "Speed [km/s]": [("#2ca02c", t, fr.speed / 1e3), ("#9467bd", t, fr.relative_speed / 1e3)],
        "Heat flux [kW/m²]": [("#d62728", t, fr.heat_flux / 1e3)],
        "Surface temperature [K]": [("#ff7f0e", t, fr.surface_temperature)],
        "T [K] vs depth [mm]": [("#d62728", depth_mm, fr.temperature[i])],
    }
    plots = {e["title"]: e for e in page.evaluate(PLOT_JS)}
    assert sorted(plots) == sorted(curves), list(plots)
    for title, series in curves.items():
        e = plots[title]
        _check_axes(e)
        profile = title.startswith("T [K]")
        assert e["x"] == pytest.approx((0.0, float(fr.layer_bounds[-1] * 1e3) if profile else t_end), abs=1e-6), (
            title,
            e["x"],
        )
        px = _plot_area(e)
        h, w = px.shape[0] - 2 * EDGE, px.shape[1] - 2 * EDGE
        (x0, x1), (y0, y1) = e["x"], e["y"]
        rows = [EDGE + np.round((1 - (y - y0) / (y1 - y0)) * h).astype(int) for _, _, y in series]
        for k, (colour, x, _) in enumerate(series):
            cols = EDGE + np.round((x - x0) / (x1 - x0) * w).astype(int)
            # a point is checked unless a series drawn later passes within 4 px of it
            free = (
                np.all([np.abs(rows[k] - r) > 4 for r in rows[k + 1 :]], axis=0)
                if k + 1 < len(series)
                else np.ones(len(x), bool)
            )
            mask = _stroke_mask(px, colour)
            hit = [mask[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3].any() for r, c in zip(rows[k][free], cols[free])]
            assert free.mean() > 0.4 and np.mean(hit) > 0.9, (title, colour, free.mean(), np.mean(hit))
        marks, colour = (fr.layer_bounds[1:-1] * 1e3, "#888888") if profile else ([t[i]], "#ffffff")
        for v in marks:  # vertical strokes: the layer interfaces (grey) or the cursor at the current time (white)
            c = EDGE + int(round((v - x0) / (x1 - x0) * w))
            share = _stroke_mask(px[EDGE : EDGE + h, c - 1 : c + 2], colour).any(axis=1).mean()
            assert share > (0.9 if profile else 0.6), (title, colour, v, share)


def test_live_viewer_plots(browser, result):
    """The five uPlot plots (1400 x 2600 viewport) draw their curves at t = 0, at release and at peak heating, with
    labelled axes, readable ticks and the speed plot's legend; at peak heating the readout shows 3 digits."""
    from tether_viz.view import build_frames
    from tether_viz.view.viser_app import serve

    fr = build_frames(result)
    assert len(fr.layer_bounds) == 6  # the paper's five layers: four interfaces to mark
    app = serve(fr, host="127.0.0.1", port=0)
    try:
        page = browser.new_page(viewport={"width": 1400, "height": 2600})
        page.goto(f"http://127.0.0.1:{app.server.get_port()}/")
        page.get_by_role("cell", name="surface temperature").wait_for(timeout=30000)  # the readout is there
        for button, kind in ((None, "swing_start"), ("Release", "release"), ("Peak heating", "peak_heat_flux")):
            i = fr.event_index(kind)
            if button:
                page.get_by_role("button", name=button).click(force=True)
            r = _wait_readout(page, lambda r: abs(r["t"] - fr.t[i]) < 0.06)
            assert abs(r["t"] - fr.t[i]) < 0.06, (kind, r, fr.t[i])
            page.wait_for_function(SHOWN_JS, arg=[float(fr.t[i]), float(fr.temperature[i, 0])], timeout=20000)
            page.screenshot(path=str(ARTIFACTS / f"viewer_plots_{kind}.png"))
            _check_plots(page, fr, i)
        for e in page.evaluate(PLOT_JS):  # each plot alone, as the user sees it at peak heating
            x, y, w, h = e["box"]
            name = re.sub(r"[^a-z]+", "_", e["title"].lower()).strip("_")
            page.screenshot(
                path=str(ARTIFACTS / f"viewer_plot_{name}.png"), clip={"x": x, "y": y, "width": w, "height": h}
            )
        text, st = page.locator("body").inner_text(), fr.state(i)
        j = int(np.searchsorted(result.series["t"], fr.t[i]))  # the recording's own sample at peak heating
        assert result.series["t"][j] == fr.t[i]
        st["tether_safety_factor"] = 1 / np.max(result.series["tether_strength_use"][j])
        for row, key in (
            ("altitude", "altitude_km"),
            ("speed", "speed_km_s"),
            ("air-relative speed", "relative_speed_km_s"),
            ("heat flux", "heat_flux_kW_m2"),
            ("surface temperature", "surface_temperature_K"),
            ("tether temperature", "tether_temperature_K"),
            ("tether safety factor", "tether_safety_factor"),
        ):
            _check_sig(re.search(rf"^{row}\s+(-?[\d.]+)", text, re.M).group(1), st[key])
        page.screenshot(path=str(ARTIFACTS / "viewer_readout_peak_heating.png"), clip=_panel_box(page))
        page.close()
    finally:
        app.stop()


def _camera_from_pose(position, look_at, up):
    """(position, rotation world <- camera) of a camera looking at look_at: x right, y down, z forward (viser's
    convention for its client camera)."""
    pos = np.asarray(position, float)
    f = np.asarray(look_at, float) - pos
    f /= np.linalg.norm(f)
    right = np.cross(f, up)
    right /= np.linalg.norm(right)
    return pos, np.stack([right, np.cross(f, right), f], axis=1)


def _link_pixels(png: Path, box, camera, fov, fr, i, mode, scale, expected, half=3):
    """Per attached link of frame i: the smallest largest-channel difference (0…255) between ``expected`` (k, 3)
    and the pixels within ``half`` px of points along the link (15 … 85 % of its length; a trail or a label may
    cover parts of it), projected with the camera (position, rotation) and vertical fov (rad) onto the canvas ``box``
    (x, y, w, h) of the screenshot."""
    from PIL import Image

    im = np.asarray(Image.open(png).convert("RGB")).astype(int)
    pos, rot = camera
    x0, y0, w, h = box
    focal = (h / 2) / np.tan(fov / 2)
    att = np.nonzero(fr.link_attached[i])[0]
    out = []
    for k, want in zip(att, expected):
        best = 255
        for f in np.linspace(0.15, 0.85, 15):
            p = fr.scene_position(i, mode, ((1 - f) * fr.nodes_rel[i, k] + f * fr.nodes_rel[i, k + 1]) * scale)
            c = rot.T @ (p - pos)
            u, v = int(round(x0 + w / 2 + focal * c[0] / c[2])), int(round(y0 + h / 2 + focal * c[1] / c[2]))
            win = im[max(v - half, 0) : v + half + 1, max(u - half, 0) : u + half + 1]
            best = min(best, int(np.abs(win - np.asarray(want, float)).max(axis=2).min()))
        out.append(best)
    return out


TOL = 12
VISER_FOV = np.radians(75.0)
"""viser's default vertical field of view (the offline replay keeps it)."""
"""Largest channel difference (of 255) accepted between a drawn link's pixel and its colour."""


def _wait_link_colours(page, png, shoot, expected, timeout=20.0):
    """Screenshot until every link shows its expected colour (software rendering lags the websocket); returns the
    per-link differences of the last screenshot."""
    end = time.time() + timeout
    while True:
        page.screenshot(path=str(png))
        diffs = shoot(expected)
        if max(diffs) <= TOL or time.time() > end:
            return diffs
        page.wait_for_timeout(500)


def _hot_frame(fr):
    """The hottest frame before the first break whose links' colours viser's client can show exactly."""
    from test_view_frames import client_shows

    from tether_viz.view.colours import display_rgb

    i_break = fr.event_index("tether_break")
    exact = np.abs(client_shows(display_rgb(fr.tether_rgb)) - fr.tether_rgb).max(axis=(1, 2)) <= 3
    cands = [i for i in range(i_break) if exact[i] and fr.link_attached[i].all()]
    return max(cands, key=lambda i: np.max(fr.tether_temperature[i]))


def test_live_tether_colours_and_break(browser, broken):
    """The live viewer on a break recording (follow camera, tether ×20): each link's pixels are its recorded
    temperature's colour (from the palette's stops) when cold and when hot; "Tether break" shows the break (3 of 4
    links, their colours); the readout's tether temperature and safety factor are the recording's; End: broken."""
    from test_view_frames import palette_colour

    from tether_viz.view import build_frames
    from tether_viz.view.viser_app import serve

    fr = build_frames(broken)
    s, sc = broken.series, broken.scenario
    cold, limit = sc.tether_initial_temperature, sc.material.max_temperature_K
    mode, scale = "follow", 20.0
    app = serve(fr, host="127.0.0.1", port=0, mode=mode, scale=scale)
    try:
        vw, vh = 1000, 680
        page = browser.new_page(viewport={"width": vw, "height": vh})
        page.goto(f"http://127.0.0.1:{app.server.get_port()}/")
        page.get_by_role("cell", name="tether links attached").wait_for(timeout=30000)
        client = next(iter(app.server.get_clients().values()))
        view = only_view(app)

        def expected(i):  # the recorded temperatures' colours, from the palette's stops
            return palette_colour(s["tether_temperature"][i][fr.link_attached[i]], cold, limit)

        def check(i, name):
            png = ARTIFACTS / f"viewer_tether_{name}.png"
            cam = client.camera  # as the browser reports it
            shoot = lambda want: _link_pixels(
                png,
                _canvas_box(page),
                _camera_from_pose(cam.position, cam.look_at, cam.up_direction),
                cam.fov,
                fr,
                i,
                mode,
                scale,
                want,
            )
            diffs = _wait_link_colours(page, png, shoot, expected(i))
            assert max(diffs) <= TOL, (name, fr.t[i], diffs, expected(i).round())
            return shoot

        # cold: just after the release, every link near the initial temperature (dark blue)
        page.get_by_role("button", name="Release").click(force=True)
        i_cold = fr.event_index("release")
        r = _wait_readout(page, lambda r: abs(r["t"] - fr.t[i_cold]) < 0.06)
        assert r["attached"] == 4 and np.nanmax(s["tether_temperature"][i_cold]) < cold + 5
        check(i_cold, "cold")

        # hot, before the break: the links' own colours, and not the cold ones
        i_hot = _hot_frame(fr)
        t_hot = s["tether_temperature"][i_hot]
        assert t_hot.max() > 650 and np.ptp(t_hot) > 100
        view.jump_to(i_hot)
        r = _wait_readout(page, lambda r: abs(r["t"] - fr.t[i_hot]) < 0.06)
        assert r["tether_T"] == sig(t_hot.max()) and r["attached"] == 4
        _check_sig(r["safety"], 1 / np.max(s["tether_strength_use"][i_hot]))
        page.screenshot(path=str(ARTIFACTS / "viewer_readout_hot.png"), clip=_panel_box(page))
        shoot = check(i_hot, "hot")
        assert min(shoot(np.repeat(expected(i_cold)[:1], 4, axis=0))) > 3 * TOL  # no link is drawn cold

        # the "Tether break" button: the first frame after the first break, link 4 gone
        t_ev = broken.event_time("tether_break")
        page.get_by_role("button", name="Tether break").click(force=True)
        i_break = fr.event_index("tether_break")
        r = _wait_readout(page, lambda r: r["attached"] == 3)
        assert r["t"] == round(float(fr.t[i_break]), 1) and 0 <= r["t"] - t_ev < 5.0, (r, t_ev)
        assert r["tether_T"] == sig(np.nanmax(s["tether_temperature"][i_break])) and r["links"] == 4
        assert view.nodes.tether.points.shape == (3, 2, 3)
        check(i_break, "break")

        # after the last break: no tether
        page.get_by_role("button", name="End").click(force=True)
        r = _wait_readout(page, lambda r: r["attached"] == 0)
        assert r["attached"] == 0 and r["safety"] == "broken" and r["tether_T"] == "—"
        assert not view.nodes.tether.visible
        page.close()
    finally:
        app.stop()


def test_whole_earth_shows_the_coastlines(browser, result):
    """The live viewer's whole-Earth camera: the coastlines' colour is drawn where Natural Earth's coastline points
    on the near side of the turned globe project."""
    from PIL import Image
    from test_view_frames import client_shows

    from tether_viz.graphics import globe
    from tether_viz.view import build_frames
    from tether_viz.view.colours import display_rgb
    from tether_viz.view.scene import quat_to_matrix
    from tether_viz.view.viser_app import serve

    fr = build_frames(result)
    mode = "earth"
    app = serve(fr, host="127.0.0.1", port=0, mode=mode)
    try:
        vw, vh = 1400, 800
        page = browser.new_page(viewport={"width": vw, "height": vh})
        page.goto(f"http://127.0.0.1:{app.server.get_port()}/")
        page.get_by_role("cell", name="tether links attached").wait_for(timeout=30000)
        client = next(iter(app.server.get_clients().values()))
        shown = only_view(app)
        page.get_by_role("button", name="End").click(force=True)
        _wait_readout(page, lambda r: abs(r["t"] - fr.t[-1]) < 0.1)
        i = shown.frame
        coast_rgb = client_shows(display_rgb(globe.COAST_RGB))
        r = fr.earth_radius_km
        turn = quat_to_matrix(fr.earth_wxyz[i])
        centre = fr.scene_position(i, mode, fr.earth_local(i))
        pts = np.concatenate(globe.coastlines(r * 1.001))[::7]
        scene = np.array([fr.scene_position(i, mode, fr.earth_local(i) + turn @ p) for p in pts])
        png = ARTIFACTS / "viewer_whole_earth_coastlines.png"
        end = time.time() + 60  # software WebGL draws the whole globe slowly on a busy machine
        while True:
            page.wait_for_timeout(500)
            page.screenshot(path=str(png))
            im = np.asarray(Image.open(png).convert("RGB")).astype(int)
            cam = client.camera
            _, _, cw, ch = _canvas_box(page)
            pos, rot = _camera_from_pose(cam.position, cam.look_at, cam.up_direction)
            focal = (ch / 2) / np.tan(cam.fov / 2)
            view = (pos - centre) / np.linalg.norm(pos - centre)
            near = (scene - centre) @ view > 0.3 * r  # facing the camera, away from the limb
            c = (scene[near] - pos) @ rot
            u = np.rint(cw / 2 + focal * c[:, 0] / c[:, 2]).astype(int)
            v = np.rint(ch / 2 + focal * c[:, 1] / c[:, 2]).astype(int)
            inside = (u >= 2) & (u < cw - 2) & (v >= 2) & (v < ch - 2)
            k = cw / cam.image_width  # CSS px per pixel of the client's report, which the labels were laid out in
            for x, y, w, h in shown.nodes.annotations.boxes.values():  # not under a label
                inside &= ~((u > k * x - 3) & (u < k * (x + w) + 3) & (v > k * y - 3) & (v < k * (y + h) + 3))
            hit = [
                np.abs(im[y - 2 : y + 3, x - 2 : x + 3] - coast_rgb).max(axis=2).min() <= 30
                for x, y in zip(u[inside], v[inside])
            ]
            coast_px = int((np.abs(im - coast_rgb).max(axis=2) <= 30).sum())
            if np.mean(hit) > 0.6 or time.time() > end:
                break
        assert inside.sum() > 100, inside.sum()  # a good part of the near side's coastlines is in view
        assert np.mean(hit) > 0.6, (np.mean(hit), coast_px)
        assert coast_px > 1000, coast_px
        page.close()
    finally:
        app.stop()
