"""The offline replay's panel without a browser: it shows the live viewer's readout and plots, its embedded data
round-trips, and the recording tells it each frame at that frame's own time stamp (what keeps it in step with the
scene). The page itself, in Chromium: test_view_offline_html.py."""

import base64
import json
import re
from types import SimpleNamespace

import numpy as np
import pytest

from tether_viz.scenario.case import from_dict
from tether_viz.run.simulation import simulate
from tether_viz.view.panel import nice_ticks, span, tick_labels
from tether_viz.view.replay_panel import (
    PROFILE_STEP_K,
    frame_call,
    panel_data,
    panel_html,
    readout_table,
    time_plot_defs,
)
from tether_viz.view.scene import build_frames

SHORT = {
    "name": "short_20km",
    "tether": {"length_km": 20, "diameter_mm": 1.0, "links": 4},
    "run": {"end_altitude_km": 120, "output_step_s": 5.0},
}


@pytest.fixture(scope="module")
def frames():
    return build_frames(simulate(from_dict(SHORT)))


@pytest.mark.parametrize("scale", [1.0, 20.0])
def test_readout_rows_are_the_live_viewers(frames, scale):
    from tether_viz.view.viser_app import ClientView

    live = SimpleNamespace(fr=frames, nodes=SimpleNamespace(scale=scale))
    for i in (0, frames.event_index("release"), frames.n - 1):
        md = ClientView._readout_md(live, i)  # the live panel's markdown table
        rows = [tuple(c.strip() for c in line.strip("|").split("|")) for line in md.splitlines()[2:]]
        assert readout_table(frames.state(i), scale) == rows


def test_time_plots_are_the_live_viewers(frames):
    from tether_viz.view.viser_app import serve

    app = serve(frames, host="127.0.0.1", port=0)
    try:
        ours = time_plot_defs(frames, app.pi)
        assert len(ours) == len(app.plot_defs) == 4
        for d, live in zip(ours, app.plot_defs):  # (title, y label, curves, legend labels, colours)
            assert (d[0], d[1], d[3], d[4]) == (live[0], live[1], live[3], live[4])
            assert len(d[2]) == len(live[2])
            for y, y_live in zip(d[2], live[2]):
                np.testing.assert_array_equal(y, y_live)
    finally:
        app.stop()


def test_panel_data_round_trips(frames):
    index = np.arange(0, frames.n, 3)
    data = json.loads(json.dumps(panel_data(frames, index, scale=5.0), allow_nan=False))
    assert data["t"] == pytest.approx(frames.t[index], rel=1e-9)
    assert len(data["readout"]["values"]) == len(index)
    assert data["readout"]["values"][1] == [v for _, v in readout_table(frames.state(int(index[1])), 5.0)]
    assert [p["title"] for p in data["plots"]] == [
        "Altitude [km]",
        "Speed [km/s]",
        "Heat flux [kW/m²]",
        "Surface temperature [K]",
    ]
    speed = data["plots"][1]
    assert speed["legend"] and [c["label"] for c in speed["curves"]] == ["inertial", "air-relative"]
    assert not any(p["legend"] for k, p in enumerate(data["plots"]) if k != 1)
    for p in data["plots"] + [data["profile"]]:
        for ax in (p["x"], p["y"]):  # the live viewer's round ticks over the same ranges
            assert ax["ticks"] == pytest.approx(nice_ticks(*ax["range"])) and len(ax["ticks"]) >= 3
            assert ax["text"] == tick_labels(nice_ticks(*ax["range"]))
            assert re.fullmatch(r"[a-z -]+ \[\S+\]", ax["label"]), ax["label"]
    assert data["plots"][0]["y"]["range"] == pytest.approx(span([frames.altitude / 1e3], pad=0.05), rel=1e-9)
    pr = data["profile"]
    counts = np.frombuffer(base64.b64decode(pr["counts"]), "<u2").reshape(len(index), pr["n_depth"])
    np.testing.assert_allclose(counts * pr["step_K"], frames.temperature[index], atol=PROFILE_STEP_K / 2 + 1e-9)
    assert pr["interfaces"] == pytest.approx(frames.layer_bounds[1:-1] * 1e3)


def test_panel_html_is_inert_data_and_one_script(frames):
    data = panel_data(frames, np.arange(frames.n))
    data["name"] = "a </script><script>alert(1)</script> name"
    page = panel_html(data)
    assert page.count("</script>") == 2 and page.count("<script") == 2
    payload = page[page.index(">") + 1 : page.index("</script>")]
    assert "<" not in payload
    assert json.loads(payload)["name"] == data["name"]
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "") and "https://" not in page


def _messages(viser_bytes: bytes) -> list:
    """(time, message dict) of a .viser recording."""
    import msgspec
    import zstandard

    size = int.from_bytes(viser_bytes[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(viser_bytes[8:], max_output_size=size)
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8 : 8 + n])["messages"]


def test_recording_tells_the_panel_each_frame_with_its_scene(frames):
    from tether_viz.view.export import record, replay_index

    duration = 20.0
    msgs = _messages(record(frames, duration_s=duration))
    calls = [(t, m["source"]) for t, m in msgs if m["type"] == "RunJavascriptMessage"]
    idx = replay_index(frames)
    assert [src for _, src in calls] == [frame_call(j) for j in range(len(idx))]
    rate = duration / (frames.t[-1] - frames.t[0])
    times = np.array([t for t, _ in calls])
    np.testing.assert_allclose(times, (frames.t[idx] - frames.t[0]) * rate, rtol=0, atol=1e-9)
    # each call comes right after its frame's scene messages (the moved Earth, capsule, tether), with their time stamp
    at = [k for k, (_, m) in enumerate(msgs) if m["type"] == "RunJavascriptMessage"]
    for k in at:
        same = [m["type"] for t, m in msgs[:k] if t == msgs[k][0]]
        assert "SetPositionMessage" in same and same[-1] != "RunJavascriptMessage", same
