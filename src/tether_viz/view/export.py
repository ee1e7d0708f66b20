"""Offline replay: record the viewer's scene with viser's scene serialiser and embed it in one HTML file.

The HTML file is viser's prebuilt client (shipped inside the viser wheel) with the recording embedded
as base64, and beside the scene a panel of the page's own (``replay_panel``): the live viewer's readout
(time, phase, altitude, speeds, heat flux, surface temperature; the tether's hottest temperature,
safety factor and links attached), the tether's colour legend, and its five plots (altitude, speed,
heat flux, surface temperature against time with a cursor at the current time; the heat shield's
temperature profile). viser's client shows no GUI panel in an embedded playback, so the panel is SVG
drawn by inline JavaScript, driven by the recording itself: each frame's scene messages carry a call
that moves the panel to that frame, so it follows viser's playback bar (bottom), which scrubs, pauses
and changes the speed. The page opens straight from disk (file://) with no Python process and no
network. As in the live viewer, a label follows the capsule and events (release, each tether break,
peak heating) are labelled where they happened; every recorded frame carries the tether's attached
links and their temperature colours. Optionally the raw ``.viser`` recording is written too (play it
with viser's client: ``index.html?playbackPath=run.viser`` over http; the panel is not part of it).
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np

from tether_viz.record.whole_file import replacing
from tether_viz.view.replay_panel import frame_call, panel_data, panel_html
from tether_viz.view.scene import Frames, build_frames, decimate_index

MAX_FRAMES = 1500
DEFAULT_DURATION_S = 60.0


def client_html() -> str:
    import viser

    return (Path(viser.__file__).parent / "client" / "build" / "index.html").read_text()


def embed(scene_bytes: bytes, dark_mode: bool = True, title: str | None = None, body_extra: str = "") -> str:
    """viser's client page with a recording embedded (what StateSerializer.as_html does); ``body_extra`` (HTML)
    goes just before ``</body>``."""
    page = client_html()
    b64 = base64.b64encode(scene_bytes).decode("ascii")
    inject = (
        f'<script>window.__VISER_EMBED_DATA__="{b64}";'
        f"window.__VISER_EMBED_CONFIG__={{darkMode:{'true' if dark_mode else 'false'}}};</script>"
    )
    if title:
        import html as _h

        inject += f"<title>{_h.escape(title)}</title>"
    head_end = page.index("</head>")
    page = page[:head_end] + inject + page[head_end:]
    if body_extra:
        body_end = page.rindex("</body>")
        page = page[:body_end] + body_extra + page[body_end:]
    return page


def replay_index(frames: Frames, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """The frames a replay records: at most ``max_frames`` evenly spread, plus every event's frame."""
    idx = decimate_index(frames.n, max_frames)
    ev = sorted({e[3] for e in frames.events})
    return np.unique(np.concatenate([idx, ev])).astype(int)


def _run_javascript(server, source: str) -> None:
    """Queue JavaScript for the client, into the recording too. viser has no public call for this; its own
    ``add_plotly`` sends the same message, which its scene serialiser records and its player runs in time order
    (viser 1.1)."""
    from viser import _messages

    server._websock_server.queue_message(_messages.RunJavascriptMessage(source=source))


def record(
    frames: Frames,
    mode: str = "follow",
    scale: float = 1.0,
    duration_s: float = DEFAULT_DURATION_S,
    max_frames: int = MAX_FRAMES,
) -> bytes:
    """Serialise the scene played through the run (``duration_s`` of playback) into .viser bytes. At the replay's
    frame j (of ``replay_index``) the recording also runs ``frame_call(j)``, which moves the HTML page's panel."""
    from tether_viz.view.viser_app import SceneNodes, start_server

    server = start_server("127.0.0.1", 0)
    try:
        nodes = SceneNodes(server, frames, mode=mode, scale=scale)
        cam = frames.camera(mode, scale)
        ic = server.initial_camera
        ic.far, ic.near = cam.far, cam.near
        ic.position, ic.look_at, ic.up = cam.position, cam.look_at, cam.up
        nodes.show(0)
        ser = server.get_scene_serializer()
        idx = replay_index(frames, max_frames)
        t_span = max(float(frames.t[-1] - frames.t[0]), 1e-9)
        rate = float(duration_s) / t_span  # playback seconds per simulated second
        prev = frames.t[idx[0]]
        for j, i in enumerate(idx):
            ser.insert_sleep(max(0.0, float(frames.t[i] - prev) * rate))
            nodes.show(int(i))
            _run_javascript(server, frame_call(j))  # same time stamp as the frame's scene messages
            prev = frames.t[i]
        ser.insert_sleep(1.0)
        return ser.serialize()
    finally:
        server.stop()


def export_html(
    result, path, viser_path=None, mode: str = "follow", scale: float = 1.0, duration_s: float = DEFAULT_DURATION_S
) -> Path:
    """Write the self-contained offline HTML (and optionally the .viser recording); returns the HTML path."""
    frames = result if isinstance(result, Frames) else build_frames(result)
    data = record(frames, mode=mode, scale=scale, duration_s=duration_s)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    panel = panel_html(panel_data(frames, replay_index(frames), scale=scale))
    with replacing(path) as f:  # whole or not at all
        f.write(embed(data, title=f"tether_viz — {frames.name}", body_extra=panel).encode("utf-8"))
    if viser_path is not None:
        write_viser(data, viser_path)
    return path


def write_viser(data: bytes, path):
    """Write a .viser scene recording (viser's serialized playback), whole or not at all."""
    with replacing(path) as f:
        f.write(data)
