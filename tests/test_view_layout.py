"""What the viewer's user sees of the scene's layout: the capsule never under the GUI panel, labels on the canvas and
clear of each other, in a wide and a narrow window and in the whole-Earth camera; and the label layout itself (no
browser). Screenshots go to test-artifacts/.

viser's client draws labels in WebGL, not as HTML elements, so the browser checks read each label's box the way the
client lays it out: its position through the parent node's world matrix and the client's camera (``__viserMutable``),
its size from the text measured with the client's font and size; the screenshot then has to show the white label
box there.
"""

import itertools
import time

import numpy as np
import pytest

from browser_support import ARTIFACTS, only_view

PHASES = (("Release", "release"), ("Peak heating", "peak_heat_flux"), ("Tether break", "tether_break"))


@pytest.fixture(scope="module")
def fr(broken):
    from tether_viz.view import build_frames

    return build_frames(broken)


# ---- the layout, without a browser ---------------------------------------------------------------------------------


def _overlaps(a, b) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def test_nearby_events_share_a_label(fr):
    """The two breaks (15 s, 157 km apart) share a label that gives both; peak heating at the end shares one with
    the end; the swing's start has none."""
    from tether_viz.view.annotations import event_groups

    groups = event_groups(fr)
    assert [g.kinds for g in groups] == [["release"], ["tether_break", "tether_break"], ["peak_heat_flux", "end"]]
    brk = groups[1].text
    assert brk.startswith("Tether break (t = 2270 s, 2285 s)") and "link 4 broke" in brk and "link 1 broke" in brk
    assert groups[2].text == "Peak heating + End (t = 2452 s)"
    assert max(len(s) for g in groups for s in g.text.split("\n")) <= 46


def test_wrap_breaks_between_parts_first():
    from tether_viz.view.layout import wrap

    text = "t = 902.2 s | phase = reentry | altitude = 185 km | speed = 7.75 km/s (air-relative 7.27)"
    assert wrap(text, 52).split("\n") == [
        "t = 902.2 s | phase = reentry | altitude = 185 km",
        "speed = 7.75 km/s (air-relative 7.27)",
    ]
    assert wrap("a b c; d e f", 7).split("\n") == ["a b c;", "d e f"]
    assert wrap("short", 52) == "short"


def test_viewport_projects_and_unprojects():
    from tether_viz.view.layout import Viewport

    vp = Viewport.looking_at((3.0, -40.0, 20.0), (1.0, 2.0, 0.0), (0, 0, 1), np.radians(75.0), 1012, 900)
    np.testing.assert_allclose(vp.project([1.0, 2.0, 0.0])[0, :2], (506.0, 450.0), atol=1e-9)  # look-at: centre
    uv = np.array([[10.0, 20.0], [1000.0, 880.0]])
    np.testing.assert_allclose(vp.project(vp.unproject(uv, [5.0, 50.0])), np.c_[uv, [5.0, 50.0]], atol=1e-9)
    assert not vp.on_canvas(vp.project([3.0, -80.0, 40.0]))[0]  # behind the camera


@pytest.mark.parametrize("width", [1012, 760, 412])
@pytest.mark.parametrize("mode, scale", [("follow", 1.0), ("follow", 20.0), ("local_vertical", 1.0), ("earth", 1.0)])
def test_labels_fit_every_frame(fr, mode, scale, width):
    """For the mode's camera on canvases 1012, 760 and 412 px wide (1400 and 800 px windows beside the docked panel,
    800 with it collapsed), every 3rd frame: each label's box (the estimate, not smaller than drawn) inside the canvas,
    apart from the others, covering no point of the capsule, tether or station; every event on the canvas has its
    label, the capsule always."""
    from tether_viz.view.layout import MARGIN_PX, Viewport
    from tether_viz.view.annotations import VISER_FOV
    from tether_viz.view.viser_app import ClientView, serve

    app = serve(fr, host="127.0.0.1", port=0, mode=mode, scale=scale)
    try:
        nodes, height = ClientView(app, app.server).nodes, 900  # one view, without a browser
        cam = fr.camera(mode, scale)
        vp = Viewport.looking_at(cam.position, cam.look_at, cam.up, VISER_FOV, width, height)
        nodes.set_view(vp)
        ann = nodes.annotations
        for i in range(0, fr.n, 3):
            nodes.show(i, force=True)
            boxes = ann.boxes
            anchors = vp.project(
                ann._to_scene(i, mode, np.array([fr.capsule_km[g.frame] - fr.origin_km[i] for g in ann.groups]))
            )
            want = {h.name for h, on in zip(ann.events, vp.on_canvas(anchors)) if on} | {"capsule"}
            assert set(boxes) == want, (i, sorted(boxes), sorted(want))
            for name, (x, y, w, h) in boxes.items():
                assert MARGIN_PX - 1e-6 <= x and x + w <= width - MARGIN_PX + 1e-6, (i, name, x, w)
                assert MARGIN_PX - 1e-6 <= y and y + h <= height - MARGIN_PX + 1e-6, (i, name, y, h)
            for (n1, b1), (n2, b2) in itertools.combinations(boxes.items(), 2):
                assert not _overlaps(b1, b2), (i, n1, b1, n2, b2)
            pts = vp.project(ann.subject_points(i, mode, scale))
            pts = pts[vp.on_canvas(pts)]
            for name, (x, y, w, h) in boxes.items():
                inside = (pts[:, 0] > x) & (pts[:, 0] < x + w) & (pts[:, 1] > y) & (pts[:, 1] < y + h)
                assert not inside.any(), (i, name)
    finally:
        app.stop()


# ---- in Chromium -----------------------------------------------------------------------------------------------------

PAGE_JS = """() => {
  const m = window.__viserMutable, tree = window.__viserSceneTree.getState();
  const cv = m.canvas.getBoundingClientRect(), cam = m.camera;
  cam.updateMatrixWorld();
  const V = cam.matrixWorldInverse.elements, P = cam.projectionMatrix.elements;
  const apply = (e, p) => [0, 1, 2].map(r => e[r] * p[0] + e[4 + r] * p[1] + e[8 + r] * p[2] + e[12 + r]);
  const project = (w) => {   // world point -> page px and depth, as three.js does
    const [x, y, z] = apply(V, w);
    const cx = P[0] * x + P[8] * z, cy = P[5] * y + P[9] * z, cw = -z;
    return [cv.x + (cx / cw + 1) / 2 * cv.width, cv.y + (1 - cy / cw) / 2 * cv.height, -z];
  };
  const node = (name) => { const r = m.nodeRefFromName[name]; r.updateWorldMatrix(true, false); return r; };
  const font = '-apple-system, BlinkMacSystemFont, "Segoe UI", "Roboto", "Helvetica Neue", Arial, sans-serif';
  const ctx = document.createElement('canvas').getContext('2d');
  const labels = [];
  for (const [name, n] of Object.entries(tree)) {
    const msg = n.message;
    if (!msg || msg.type !== 'LabelMessage' || !n.effectiveVisibility) continue;
    const pr = msg.props, screen = pr.font_size_mode === 'screen';   // as the client's LabelRenderer draws it
    const atlas = screen ? 2 ** Math.ceil(Math.log2(Math.min(256, Math.max(8,
        12 * pr.font_screen_scale * Math.min(devicePixelRatio, 3))))) : 64;   // the glyph atlas' font (px)
    ctx.font = `${atlas}px ${font}`;
    const mm = ctx.measureText('Mgj'), line = mm.fontBoundingBoxAscent + mm.fontBoundingBoxDescent;
    const rows = pr.text.split('\\n'), wid = Math.max(...rows.map(s => ctx.measureText(s).width));
    const parent = node(name.split('/').slice(0, -1).join('/'));
    const pos = (m.nodePoseData[name] || {}).position || [0, 0, 0];
    const [u, v, depth] = project(apply(parent.matrixWorld.elements, pos));
    const em = screen ? 12 * pr.font_screen_scale : pr.font_scene_height * P[5] / depth * cv.height / 2;   // CSS px
    const k = em / atlas, pad = 0.2 * line;
    labels.push({name, text: pr.text, anchor: pr.anchor, font_px: em, depth,
                 box: [u, v, (wid + pad) * k, (rows.length * line + pad) * k]});
  }
  const cap = node('/world/capsule').matrixWorld.elements, [cu, cvv, cd] = project([cap[12], cap[13], cap[14]]);
  const panel = document.querySelector('[data-testid=floating-panel]').getBoundingClientRect();
  return {window: [innerWidth, innerHeight], canvas: [cv.x, cv.y, cv.width, cv.height],
          pixels: [m.canvas.width, m.canvas.height],
          panel: [panel.x, panel.y, panel.width, panel.height],
          collapsed: document.querySelector('[data-dock-collapsed=true]') !== null,
          capsule: [cu, cvv, 0.25 * P[5] / cd * cv.height / 2], labels};
}"""
"""What the page shows, in page CSS px: window, 3-D canvas, GUI panel (collapsed or not), the capsule (centre and
radius) and each visible label's box as viser's client draws it."""


def _inside(box, outer, tol=0.5) -> bool:
    x, y, w, h = box
    return (
        x >= outer[0] - tol
        and y >= outer[1] - tol
        and x + w <= outer[0] + outer[2] + tol
        and y + h <= outer[1] + outer[3] + tol
    )


def _problems(info, png, estimates) -> list:
    """Everything wrong with the page's layout: the capsule under the panel or off the canvas, a label off the
    canvas (so off the window or under the panel) or over another or over the capsule, a label box the screenshot
    does not show (white), or one larger than the viewer's estimate of it."""
    from PIL import Image

    out = []
    cx, cy, r = info["capsule"]
    canvas, panel = info["canvas"], info["panel"]
    if not _inside(info["canvas"], [0, 0, *info["window"]]):
        out.append(("canvas off the window", canvas))
    if not _inside([cx - r, cy - r, 2 * r, 2 * r], canvas) or _overlaps([cx - r, cy - r, 2 * r, 2 * r], panel):
        out.append(("capsule", info["capsule"], canvas, panel))
    im = np.asarray(Image.open(png).convert("RGB")).astype(int)
    for lb in info["labels"]:
        box = lb["box"]
        if not _inside(box, canvas) or _overlaps(box, panel):
            out.append(("off the canvas", lb["name"], box, canvas, panel))
        if _overlaps(box, [cx - r, cy - r, 2 * r, 2 * r]):
            out.append(("over the capsule", lb["name"], box))
        x, y, w, h = (int(round(v)) for v in box)
        px = im[max(y, 0) : y + h, max(x, 0) : x + w]
        light = float(np.mean(px.min(axis=2) > 180)) if px.size else 0.0
        if light < 0.5:  # the white box, 85 % opaque, with black text
            out.append(("not drawn there", lb["name"], light))
        est = estimates.get("capsule" if lb["name"] == "/annotations/capsule" else lb["name"])
        k = info["pixels"][1] / canvas[3]  # the client's canvas pixels per CSS px
        drawn = [(box[0] - canvas[0]) * k, (box[1] - canvas[1]) * k, box[2] * k, box[3] * k]
        if est is None or not _inside(drawn, est, tol=1.5):
            out.append(("larger than estimated", lb["name"], drawn, est))
    for a, b in itertools.combinations(info["labels"], 2):
        if _overlaps(a["box"], b["box"]):
            out.append(("overlap", a["name"], b["name"]))
    return out


def _settled(page, app, png, timeout=150.0):
    """Screenshot until the layout is right (software WebGL on a busy machine draws new labels slowly); returns the
    page's layout and the problems of the last screenshot."""
    end = time.time() + timeout
    while True:
        page.screenshot(path=str(png), timeout=120000)
        info = page.evaluate(PAGE_JS)
        nodes = only_view(app).nodes
        view = nodes.view
        same = view is not None and (view.width, view.height) == tuple(info["pixels"])
        problems = (
            _problems(info, png, nodes.annotations.boxes)
            if same
            else [("the viewer has not been told this canvas yet", view and (view.width, view.height), info["pixels"])]
        )
        if not problems or time.time() > end:
            return info, problems
        page.wait_for_timeout(1000)


def _wait(pred, timeout=90.0, what=""):
    end = time.time() + timeout
    while not pred():
        assert time.time() < end, f"timed out waiting for {what}"
        time.sleep(0.25)


def _open(browser, app, width, height=900):
    page = browser.new_page(viewport={"width": width, "height": height})
    # fixedDpr=1: viser's client otherwise lowers its resolution when it draws slowly (software WebGL on a busy
    # machine) without telling the server; the layout works in the pixels the client last reported
    page.goto(f"http://127.0.0.1:{app.server.get_port()}/?fixedDpr=1")
    page.locator("[data-testid=floating-panel]").wait_for(state="attached", timeout=60000)
    page.locator("canvas").first.wait_for(timeout=60000)
    try:  # the "Software WebGL rendering detected" notice of a machine without a GPU: close it
        page.locator(".mantine-Notification-closeButton").first.wait_for(state="attached", timeout=30000)
        page.evaluate("() => document.querySelectorAll('.mantine-Notification-closeButton').forEach(b => b.click())")
    except Exception:
        pass
    return page


def _jump(page, app, fr, button, kind):
    page.get_by_role("button", name=button).click(force=True, timeout=60000)
    _wait(lambda: only_view(app).frame == fr.event_index(kind), what=f"the {button} button")


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
@pytest.mark.parametrize("width", [1400, 800])
def test_subject_and_labels_clear_of_the_panel(browser, fr, width):
    """Follow camera, 1400 x 900 and 800 x 900 windows. The GUI panel is docked on the right, so the 3-D canvas is
    the free part of the window and the capsule (at the camera's look-at) sits in its middle; at 800 px the panel
    starts collapsed to a strip. After "Release", "Peak heating" and "Tether break" (at 800 px with the panel
    opened to press them, then collapsed again): the capsule is on the canvas and not under the panel; the capsule's
    and the events' labels are drawn on the canvas, apart, not over the capsule; the event's own label is shown."""
    from tether_viz.view.viser_app import serve

    app = serve(fr, host="127.0.0.1", port=0)
    try:
        page = _open(browser, app, width)
        narrow = width < 1000
        if narrow:  # collapsed once the client reports its canvas beside the docked panel
            _wait(lambda: page.evaluate(PAGE_JS)["collapsed"], what="the panel to collapse")
            info, problems = _settled(page, app, ARTIFACTS / f"layout_{width}_start_collapsed.png")
            assert not problems, problems
            assert info["panel"][2] < 60 and info["canvas"][2] > 0.9 * width, info
            page.get_by_role("tab", name="Control panel").click(timeout=60000)  # open it to press the buttons
            _wait(lambda: not page.evaluate(PAGE_JS)["collapsed"], what="the panel to open")
        for button, kind in PHASES:
            _jump(page, app, fr, button, kind)
            info, problems = _settled(page, app, ARTIFACTS / f"layout_{width}_{kind}.png")
            assert not problems, (button, problems)
            canvas, panel = info["canvas"], info["panel"]
            assert canvas[0] + canvas[2] <= panel[0] + 0.5, (canvas, panel)  # the panel is beside the scene
            assert abs(info["capsule"][0] - (canvas[0] + canvas[2] / 2)) < 2, (info["capsule"], canvas)  # centred
            texts = [lb["text"] for lb in info["labels"]]
            assert any(t.startswith(button) for t in texts) and any(t.startswith("t = ") for t in texts), texts
        if narrow:  # the user collapses the panel again: the labels move onto the wider canvas
            page.locator("[aria-label='Collapse panel area']").first.click(timeout=60000)
            _wait(lambda: page.evaluate(PAGE_JS)["collapsed"], what="the panel to collapse again")
            info, problems = _settled(page, app, ARTIFACTS / f"layout_{width}_tether_break_collapsed.png")
            assert not problems, problems
            assert info["canvas"][2] > 0.9 * width, info
        page.close()
    finally:
        app.stop()


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_whole_earth_labels_readable(browser, fr):
    """The whole-Earth camera (1400 x 900): after each phase button, every event's label is on the canvas (the two
    breaks in one label, peak heating with the end), in 12 px text on its white box, none over another, over the
    capsule or under the panel."""
    from PIL import Image

    from tether_viz.view.viser_app import serve

    app = serve(fr, host="127.0.0.1", port=0, mode="earth")
    try:
        page = _open(browser, app, 1400)
        for button, kind in PHASES:
            _jump(page, app, fr, button, kind)
            png = ARTIFACTS / f"layout_earth_1400_{kind}.png"
            info, problems = _settled(page, app, png)
            assert not problems, (button, problems)
            names = [lb["name"] for lb in info["labels"]]
            events = sorted(lb["text"].split(" (")[0] for lb in info["labels"] if lb["name"] != "/annotations/capsule")
            assert events == ["Peak heating + End", "Release", "Tether break"] and "/annotations/capsule" in names
            assert all(lb["font_px"] >= 11.9 for lb in info["labels"]), [lb["font_px"] for lb in info["labels"]]
            im = np.asarray(Image.open(png).convert("RGB")).astype(int)
            for lb in info["labels"]:  # black text on the box: dark pixels inside it
                x, y, w, h = (int(round(v)) for v in lb["box"])
                assert np.mean(im[y : y + h, x : x + w].max(axis=2) < 90) > 0.03, lb["name"]
        page.close()
    finally:
        app.stop()
