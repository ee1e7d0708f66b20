"""Frame precomputation of the viewer (no browser): floating origin, Earth rotation, camera modes,
trails, event jumps, the tether's temperature colours, breaks and readout; and the CLI's clear errors
for bad input."""

import socket
from types import MappingProxyType

import numpy as np
import pytest

from tether_viz.scenario.case import from_dict
from tether_viz.run.simulation import simulate
from tether_viz.view.panel import nice_ticks, sig, tick_labels
from tether_viz.view.scene import FramesError, build_frames, quat_to_matrix, readout_text

SHORT = {
    "name": "short_20km",
    "tether": {"length_km": 20, "diameter_mm": 1.0, "links": 4},
    "run": {"end_altitude_km": 120, "output_step_s": 5.0},
}
BREAK_TOML = (
    'name = "paper_20km_1mm_break"\n[tether]\nlength_km = 20.0\ndiameter_mm = 1.0\nlinks = 4\n'
    'failure = "break"\n[run]\nend_altitude_km = 80\noutput_step_s = 5.0\n'
)
"""The paper's case down to 80 km with a tether that breaks: link 4 near 98 km, then link 1."""


def palette_colour(temperature, cold, limit):
    """The palette's colour (…, 3) for temperatures below the limit: linear between its stops."""
    from tether_viz.graphics.palette import TEMPERATURE_STOPS

    f = (np.asarray(temperature, float) - cold) / (limit - cold)
    return np.stack([np.interp(f, TEMPERATURE_STOPS[:, 0], TEMPERATURE_STOPS[:, k]) for k in (1, 2, 3)], -1)


def client_shows(sent):
    """What viser's client draws for line colours sent as uint8 (…, 3): three.js takes them as linear RGB, applies
    its ACES filmic tone mapping and writes sRGB (measured in Chromium: exact to the level for primaries and greys)."""
    c = np.asarray(sent, float) / 255.0 / 0.6
    c = c @ np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]]).T
    c = (c * (c + 0.0245786) - 0.000090537) / (c * (0.983729 * c + 0.4329510) + 0.238081)
    c = np.clip(
        c @ np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]]).T,
        0,
        1,
    )
    return 255 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def break_recording(directory):
    """Run BREAK_TOML through the CLI into an MCAP recording in ``directory``; returns its path."""
    import subprocess
    import sys

    toml = directory / "break.toml"
    toml.write_text(BREAK_TOML)
    mcap = directory / "break.mcap"
    run = subprocess.run(
        [sys.executable, "-m", "tether_viz", "run", str(toml), "-q", "--mcap", str(mcap), "--no-rrd"],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert run.returncode == 0 and mcap.exists(), run.stderr
    return mcap


@pytest.fixture(scope="module")
def result():
    return simulate(from_dict(SHORT))


@pytest.fixture(scope="module")
def frames(result):
    return build_frames(result)


def test_floating_origin_reconstructs_inertial_km(result, frames):
    nodes_km = np.asarray(result.series["nodes_r"]) / 1e3
    d = nodes_km.shape[-1]  # 3, or 2 for positions in the equatorial plane
    for i in range(0, frames.n, 37):
        o = frames.origin_km[i]
        segs = frames.tether_segments(i)
        assert segs.dtype == np.float32
        np.testing.assert_allclose(segs[:, 0, :d] + o[:d], nodes_km[i, :-1], atol=2e-3)  # 2 m: float32 of ≤ 20 km
        np.testing.assert_allclose(segs[:, 1, :d] + o[:d], nodes_km[i, 1:], atol=2e-3)
        assert np.abs(segs).max() < 1.01 * frames.tether_length_km  # small coordinates only
        np.testing.assert_allclose(frames.earth_local(i) + o, 0.0, atol=1e-9)
        st = frames.station_local(i)
        np.testing.assert_allclose(st[:d] + o[:d], np.asarray(result.series["station_r"][i]) / 1e3, atol=1e-9)
    np.testing.assert_allclose(frames.origin_km[:, :d], nodes_km[:, 0], atol=1e-12)
    assert d == 3 or np.all(frames.origin_km[:, 2] == 0)


def test_tether_scale_only_scales_offsets(frames):
    i = 100
    np.testing.assert_allclose(frames.tether_segments(i, 10.0), 10.0 * frames.tether_segments(i, 1.0), rtol=1e-6)
    np.testing.assert_allclose(frames.station_local(i, 5.0), 5.0 * frames.station_local(i, 1.0))


def test_earth_rotation(result, frames):
    ang = np.asarray(result.series["earth_angle"])
    q = frames.earth_wxyz
    np.testing.assert_allclose(2 * np.arctan2(q[:, 3], q[:, 0]) % (2 * np.pi), ang % (2 * np.pi), atol=1e-12)
    sc = result.scenario
    np.testing.assert_allclose(ang - ang[0], sc.earth_rotation * np.asarray(result.series["t"]), rtol=1e-9, atol=1e-12)
    # a point on the prime meridian at t=0 turns by the angle
    i = frames.n - 1
    p = quat_to_matrix(q[i]) @ np.array([1.0, 0, 0])
    np.testing.assert_allclose(p, [np.cos(ang[i]), np.sin(ang[i]), 0], atol=1e-12)


def test_camera_modes(frames):
    i = 250
    local = frames.nodes_rel[i, -1]
    # whole Earth: scene coordinates are inertial (Earth's centre at the scene origin)
    np.testing.assert_allclose(frames.scene_position(i, "earth", local), frames.nodes_km[i, -1], atol=1e-9)
    np.testing.assert_allclose(frames.scene_position(i, "earth", frames.earth_local(i)), 0.0, atol=1e-9)
    # follow: the capsule at the scene origin, inertial axes
    np.testing.assert_allclose(frames.scene_position(i, "follow", np.zeros(3)), 0.0)
    # local vertical: radial -> +z, flight direction -> +x
    e_r = frames.capsule_km[i] / np.linalg.norm(frames.capsule_km[i])
    np.testing.assert_allclose(frames.scene_position(i, "local_vertical", e_r), [0, 0, 1], atol=1e-9)
    v = np.asarray(frames.capsule_km[i + 1] - frames.capsule_km[i - 1])
    x = frames.scene_position(i, "local_vertical", v / np.linalg.norm(v))
    assert x[0] > 0.99
    for mode in ("follow", "local_vertical", "earth"):
        cam = frames.camera(mode)
        assert cam.near < cam.far
    with pytest.raises(ValueError):
        frames.world_transform(0, "nope")


def test_atmosphere_ring_in_the_orbital_plane(frames):
    """The 120 km ring's rotation takes the x axis to the capsule's local vertical and z to its orbit's normal."""
    for i in (0, 150, frames.n - 1):
        m = quat_to_matrix(frames.orbit_wxyz[i])
        r, v = frames.capsule_km[i], frames.capsule_km[min(i + 1, frames.n - 1)] - frames.capsule_km[max(i - 1, 0)]
        np.testing.assert_allclose(m @ [1.0, 0, 0], r / np.linalg.norm(r), atol=1e-6)
        h = np.cross(r, v)
        np.testing.assert_allclose(m @ [0, 0, 1.0], h / np.linalg.norm(h), atol=1e-6)


def test_event_jump_indices(result, frames):
    for kind in ("swing_start", "release", "peak_heat_flux", "end"):
        i = frames.event_index(kind)
        assert i is not None
        assert abs(frames.t[i] - result.event_time(kind)) < 1e-6
    assert frames.phase[frames.event_index("release")] == "reentry"
    assert frames.phase[frames.event_index("release") - 1] == "swing"
    assert frames.event_index("end") == frames.n - 1
    assert frames.index_at(-5) == 0 and frames.index_at(1e9) == frames.n - 1
    assert frames.index_at(12.0) == 2  # t = 10 s is the last frame at or before 12 s


def test_trails_reproduce_the_path(frames):
    i = 300
    vis = frames.trail_visible(frames.capsule_trail, i)
    pts = [c.points + c.anchor_km for c, v in zip(frames.capsule_trail, vis) if v]
    anchor, head = frames.trail_head("capsule", i, frames.capsule_trail)
    pts.append(head + anchor)
    allp = np.concatenate(pts)
    np.testing.assert_allclose(allp[:, 0], frames.capsule_km[:i], atol=2e-3)
    np.testing.assert_allclose(allp[:, 1], frames.capsule_km[1 : i + 1], atol=2e-3)
    assert all(np.abs(c.points).max() < 2000 for c in frames.capsule_trail)  # chunk-local coordinates


def test_decimation_keeps_events(result):
    fr = build_frames(result, max_frames=50)
    assert fr.n <= 55
    assert abs(fr.t[fr.event_index("release")] - result.event_time("release")) < 1e-9


def test_readout_text(frames):
    i = frames.event_index("release")
    txt = readout_text(frames.state(i))
    assert "phase = reentry" in txt and f"t = {frames.t[i]:.1f} s" in txt and "altitude = " in txt
    assert "4 of 4 links attached" in txt


def test_sig_and_ticks():
    """Readout values to 3 significant digits; at least 3 round ticks inside any axis range."""
    assert [sig(v) for v in (0.0412, 0.04, 1234.5, 999.6, 7.8049, -0.5)] == [
        "0.0412",
        "0.0400",
        "1230",
        "1000",
        "7.80",
        "-0.500",
    ]
    for lo, hi in ((95.0, 210.0), (7.2, 8.05), (0.0, 185.8), (280.0, 2100.0), (-1.0, 1.0), (0.0, 0.013)):
        t = nice_ticks(lo, hi)
        assert 3 <= len(t) <= 6 and lo <= t[0] and t[-1] <= hi, (lo, hi, t)
        labels = tick_labels(t)
        assert len(set(labels)) == len(t) and np.allclose([float(s_) for s_ in labels], t), labels


def test_plot_data_and_scales(frames):
    """What the viewer sends its uPlot plots: fixed x and y ranges over the data (the client's own ranging fails),
    finite curves, the cursor at the current time, the profile over the whole heat shield with its interfaces."""
    from tether_viz.view.viser_app import ClientView, serve

    app = serve(frames, host="127.0.0.1", port=0)
    try:
        view = ClientView(app, app.server)  # one view, without a browser
        i = frames.event_index("release")
        view.set_frame(i)
        assert [p.title for p in view.plots] == [
            "Altitude [km]",
            "Speed [km/s]",
            "Heat flux [kW/m²]",
            "Surface temperature [K]",
        ]
        assert [s_["stroke"] for s_ in view.plots[1].series[1:3]] == ["#2ca02c", "#9467bd"]
        for plot in view.plots:
            x, *ys, cursor = plot.data
            assert plot.scales["x"]["auto"] is False and plot.scales["y"]["auto"] is False
            assert plot.scales["x"]["range"] == pytest.approx((0.0, frames.t[-1]))
            lo, hi = plot.scales["y"]["range"]
            for y in ys:
                assert np.all(np.isfinite(y)) and lo < y.min() and y.max() < hi
            k = np.nonzero(np.isfinite(cursor))[0]
            assert len(k) == 2 and np.all(x[k] == frames.t[i]) and tuple(cursor[k]) == (lo, hi)
        prof = view.profile
        x, temp, *marks = prof.data
        assert prof.scales["x"]["range"] == pytest.approx((0.0, 185.8)) and x[0] == 0 and x[-1] == pytest.approx(185.8)
        np.testing.assert_allclose(np.interp(frames.depth * 1e3, x, temp), frames.temperature[i], rtol=0, atol=1e-9)
        lo, hi = prof.scales["y"]["range"]
        assert prof.scales["y"]["auto"] is False and lo < frames.temperature.min() and frames.temperature.max() < hi
        assert len(marks) == 4  # the interfaces of the paper's five layers
        for m, b in zip(marks, [152.4, 154.4, 158.4, 160.4]):
            k = np.nonzero(np.isfinite(m))[0]
            assert len(k) == 2 and x[k] == pytest.approx([b, b]) and tuple(m[k]) == (lo, hi)
    finally:
        app.stop()


def test_missing_channels(result):
    class Bare:
        scenario = result.scenario
        series = MappingProxyType({k: v for k, v in result.series.items() if k != "nodes_r"})
        events = ()
        depth = result.depth

    with pytest.raises(FramesError, match="nodes_r"):
        build_frames(Bare())


def test_cli_bad_input(tmp_path, capsys):
    from tether_viz.cli import main

    assert main(["view", str(tmp_path / "missing.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    assert main(["view", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
    assert main(["export", str(bad), "--html", str(tmp_path / "x.html")]) == 2
    assert main(["view", str(bad), "--host", "0.0.0.0"]) == 2
    assert "allow-remote" in capsys.readouterr().err


def test_port_in_use():
    from tether_viz.view.viser_app import ViewerError, start_server

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ViewerError, match="in use"):
            start_server("127.0.0.1", port)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    import subprocess
    import sys

    d = tmp_path_factory.mktemp("rec")
    toml = d / "short.toml"
    toml.write_text(
        'name = "short_20km"\n[tether]\nlength_km = 20\ndiameter_mm = 1.0\nlinks = 4\n'
        "[run]\nend_altitude_km = 120\noutput_step_s = 5.0\n"
    )
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "tether_viz",
            "run",
            str(toml),
            "-q",
            "--mcap",
            str(d / "r.mcap"),
            "--rrd",
            str(d / "r.rrd"),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert run.returncode == 0, run.stderr
    return d / "r.mcap", d / "r.rrd"


@pytest.mark.parametrize("which", [0, 1], ids=["mcap", "rrd"])
def test_frames_from_real_recording(recordings, frames, which):
    from tether_viz.record.readback import load

    fr = build_frames(load(recordings[which]))
    assert fr.n == frames.n
    np.testing.assert_allclose(fr.origin_km, frames.origin_km, atol=1e-6)
    np.testing.assert_allclose(fr.nodes_rel, frames.nodes_rel, atol=1e-6)
    assert [e[:2] for e in fr.events] == [e[:2] for e in frames.events]
    assert [e[3] for e in fr.events] == [e[3] for e in frames.events]


def test_cli_port_in_use_with_recording(recordings, capsys):
    from tether_viz.cli import main

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["view", str(recordings[0]), "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert f"port {port}" in err and "in use" in err and "Traceback" not in err


# ---- the tether's temperature colours, breaks and readout ---------------------------------------------------
@pytest.fixture(scope="module")
def broken(tmp_path_factory):
    """The break run, as the viewer gets it: recorded by the CLI and loaded back."""
    from tether_viz.record.readback import load

    return load(break_recording(tmp_path_factory.mktemp("break")))


@pytest.fixture(scope="module")
def broken_frames(broken):
    return build_frames(broken)


def test_break_recording_breaks_twice(broken):
    """The recording these tests rely on: hot links, two breaks, no tether at the end."""
    assert [e.kind for e in broken.events].count("tether_break") == 2
    assert np.nanmax(broken.series["tether_temperature"]) > 700
    assert np.all(np.isnan(broken.series["nodes_r"][-1, 1:]))


def test_tether_drawn_through_attached_links_in_their_colours(broken, broken_frames):
    """Each frame's segments are the links with both ends recorded, in order from the capsule; each is coloured by
    its recorded temperature on the palette (checked against the palette's stops); NaN nodes are never drawn."""
    from tether_viz.graphics.palette import temperature_rgb

    fr, s, sc = broken_frames, broken.series, broken.scenario
    cold, limit = sc.tether_initial_temperature, sc.material.max_temperature_K
    assert (fr.tether_cold_K, fr.tether_limit_K, fr.tether_material) == (cold, limit, "zylon")
    nodes_km = np.asarray(s["nodes_r"]) / 1e3
    d = nodes_km.shape[-1]
    counts = set()
    for i in range(fr.n):
        k = int(np.sum(np.all(np.isfinite(nodes_km[i, 1:]), axis=1)))
        counts.add(k)
        segs = fr.tether_segments(i)
        assert segs.shape == (k, 2, 3) and np.all(np.isfinite(segs))
        o = fr.origin_km[i, :d]
        np.testing.assert_allclose(segs[:, 0, :d] + o, nodes_km[i, :k], atol=2e-3)
        np.testing.assert_allclose(segs[:, 1, :d] + o, nodes_km[i, 1 : k + 1], atol=2e-3)
        np.testing.assert_allclose(fr.tether_masses(i)[:, :d] + o, nodes_km[i, 1 : k + 1], atol=2e-3)
        temps = s["tether_temperature"][i, :k]
        np.testing.assert_array_equal(fr.tether_rgb[i, :k], temperature_rgb(temps, cold, limit))
        hot = temps < limit
        assert (
            np.abs(fr.tether_rgb[i, :k][hot].astype(int) - palette_colour(temps[hot], cold, limit)).max(initial=0)
            <= 0.5
        )
    assert counts == {4, 3, 0}  # all, after link 4 broke, after link 1 broke
    assert np.ptp(fr.tether_rgb[:, 0, 0].astype(int)) > 100  # the colour does change with the heating


def test_tether_readout(broken, broken_frames):
    """Hottest attached link (K), safety factor 1 / the largest strength use, links attached; "broken" at the end."""
    fr, s = broken_frames, broken.series
    i_break = fr.event_index("tether_break")
    for i in (fr.event_index("release"), i_break - 1, i_break):
        st = fr.state(i)
        k = st["links_attached"]
        assert st["links"] == 4 and k == int(np.sum(~np.isnan(s["tether_temperature"][i])))
        assert st["tether_temperature_K"] == np.max(s["tether_temperature"][i, :k])
        assert st["tether_safety_factor"] == pytest.approx(1 / np.max(s["tether_strength_use"][i, :k]), rel=1e-12)
        txt = readout_text(st)
        assert f"hottest {sig(st['tether_temperature_K'])} K" in txt and f"{k} of 4 links attached" in txt
        assert f"safety factor {sig(st['tether_safety_factor'])}" in txt
    assert fr.state(i_break - 1)["links_attached"] == 4 and fr.state(i_break)["links_attached"] == 3
    end = fr.state(fr.n - 1)
    assert end["links_attached"] == 0 and np.isnan(end["tether_temperature_K"])
    assert "tether: broken, 0 of 4 links attached" in readout_text(end)


def test_break_events(broken, broken_frames):
    """Both breaks are events; the jump goes to the first frame that shows the first one."""
    fr = broken_frames
    breaks = [e for e in fr.events if e[0] == "tether_break"]
    assert [e[2] for e in breaks] == [e.t for e in broken.events if e.kind == "tether_break"]
    assert all(e[1] == "Tether break" and "links remain" in e[4] for e in breaks)
    i = fr.event_index("tether_break")
    assert i == breaks[0][3] and fr.t[i - 1] < breaks[0][2] <= fr.t[i]
    assert fr.link_attached[i].sum() == 3 and fr.link_attached[i - 1].all()
    assert fr.event_index("tether_would_break") is None


def test_would_break_on_an_unbreakable_tether():
    """failure = "none": no break, the summary's first crossing becomes a "Would break" event."""
    fr_none = build_frames(
        simulate(
            from_dict(
                {
                    **SHORT,
                    "tether": {**SHORT["tether"], "failure": "none"},
                    "run": {"end_altitude_km": 80, "output_step_s": 5.0},
                }
            )
        )
    )
    i = fr_none.event_index("tether_would_break")
    ev = next(e for e in fr_none.events if e[0] == "tether_would_break")
    assert ev[1] == "Would break" and "link 4 would break (tension)" in ev[4]
    assert fr_none.t[i - 1] < ev[2] <= fr_none.t[i] and fr_none.link_attached.all()
    assert fr_none.event_index("tether_break") is None
    assert np.nanmax(fr_none.tether_temperature) > fr_none.tether_limit_K  # past the limit: white
    assert (fr_none.tether_rgb[fr_none.tether_temperature > fr_none.tether_limit_K] == 255).all()


def test_recording_without_tether_temperatures(result):
    """A recording from before the tether's heating (its per-link series load as (n, 0)): the tether is drawn whole
    in the plain colour and the readout says its temperature and safety factor were not recorded."""
    from tether_viz.graphics.palette import TETHER_RGB

    per_link = ("tether_temperature", "tether_load", "tether_strength_use", "link_broken")

    class Old:
        scenario = result.scenario
        series = MappingProxyType({k: np.empty((len(v), 0)) if k in per_link else v for k, v in result.series.items()})
        events = result.events
        depth = result.depth

    fr = build_frames(Old())
    assert fr.link_attached.all() and np.all(fr.tether_rgb == TETHER_RGB)
    assert fr.tether_segments(5).shape == (4, 2, 3)
    assert "tether: hottest not recorded | safety factor not recorded | 4 of 4 links attached" in readout_text(
        fr.state(5)
    )


def test_no_break_no_break_events(frames):
    assert frames.event_index("tether_break") is None and frames.event_index("tether_would_break") is None


def test_display_rgb_shows_the_palette():
    """The colours sent make viser's client show the palette's colour; those it cannot reach (its tone mapping
    stops near 226 per channel) show dimmed with the same hue."""
    from tether_viz.graphics.palette import temperature_rgb
    from tether_viz.view.colours import display_rgb

    want = temperature_rgb(np.linspace(294.0, 923.0, 400), 294.0, 923.0).astype(float)
    shown = client_shows(display_rgb(want))
    exact = np.abs(shown - want).max(axis=1) <= 3.0
    assert exact[:280].all()  # the cold 70 % of the scale (up to about 800 K of zylon)
    assert not exact[-40:].any()  # pale yellow: out of reach
    lin = lambda c: np.where(c / 255 <= 0.04045, c / 255 / 12.92, ((c / 255 + 0.055) / 1.055) ** 2.4)
    srgb = lambda c: 255 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    k = lin(shown[~exact, :1]) / lin(want[~exact, :1])  # the dimming, in linear light, of the brightest channel
    assert np.all(k < 1) and np.abs(shown[~exact] - srgb(k * lin(want[~exact]))).max() <= 6


def test_scene_sends_link_colours_and_labels_the_breaks(broken_frames):
    """What the viewer (and the offline recording, which records show()) sends: per-segment colours of the attached
    links, no tether after the last break, one label for the two breaks (15 s apart) that gives each."""
    from tether_viz.view.colours import display_rgb
    from tether_viz.view.viser_app import ClientView, serve

    fr = broken_frames
    app = serve(fr, host="127.0.0.1", port=0)
    try:
        view = ClientView(app, app.server)  # one view, without a browser
        i = fr.event_index("tether_break")
        for j, k in ((i - 1, 4), (i, 3)):
            view.set_frame(j)
            assert view.nodes.tether.visible and view.nodes.tether.points.shape == (k, 2, 3)
            sent = np.asarray(view.nodes.tether.colors)
            assert sent.shape == (k, 2, 3) and np.all(sent[:, 0] == sent[:, 1])
            np.testing.assert_array_equal(sent[:, 0], display_rgb(fr.tether_rgb[j, :k]))
            assert len(view.nodes.tether_masses.points) == k
            np.testing.assert_allclose(view.nodes.atmosphere.wxyz, fr.orbit_wxyz[j])
        view.set_frame(fr.n - 1)
        assert not view.nodes.tether.visible and not view.nodes.tether_masses.visible
        labels = [lb.text for lb in view.nodes.event_labels if lb.text.startswith("Tether break")]
        assert len(labels) == 1 and labels[0].index("link 4 broke") < labels[0].index("link 1 broke")
        assert "Tether break" in [b.label for b in view.jump.values()]
        assert "zylon" in view.legend.content and "923 K" in view.legend.content
    finally:
        app.stop()


def test_ground_track_is_the_samples_latitude_and_longitude():
    """The drawn ground track lies under the capsule: Earth-fixed R (cos φ cos λ, cos φ sin λ, sin φ), which the
    frame's Earth rotation turns back onto the capsule's direction."""
    from tether_viz.scenario.case import from_dict
    from tether_viz.run.simulation import simulate
    from tether_viz.view.scene import build_frames

    r = simulate(
        from_dict(
            {
                "tether": {"length_km": 20.0, "diameter_mm": 1.0, "links": 0},
                "orbit": {"inclination_deg": 51.6},
                "run": {"end_altitude_km": 150.0},
            }
        )
    )
    fr = build_frames(r)
    assert 1 < len(fr.ground_km) <= 2000
    lat = np.arcsin(fr.ground_km[:, 2] / np.linalg.norm(fr.ground_km, axis=1))
    assert np.degrees(np.abs(lat)).max() == pytest.approx(np.degrees(np.abs(r.latitude)).max(), abs=0.5)
    # first point: under the capsule at the first sample
    a = r.earth_angle[0]
    g = fr.ground_km[0]
    turned = np.array([np.cos(a) * g[0] - np.sin(a) * g[1], np.sin(a) * g[0] + np.cos(a) * g[1], g[2]])
    c = r.nodes_r[0, 0]
    np.testing.assert_allclose(turned / np.linalg.norm(turned), c / np.linalg.norm(c), atol=1e-9)
