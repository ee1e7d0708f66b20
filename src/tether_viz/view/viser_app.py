"""The live viser viewer: every browser gets its own view of a run, and scrubs it on its own.

``ViewerApp`` runs the server: the GUI panel's theme and place (docked on the right, so that the canvas, and the
camera's centre, is the part of the window the panel leaves free), the plots' data computed once for all views, one
playback thread, and a ``ClientView`` for each browser, built when it connects and dropped when it leaves.

A ``ClientView`` is one browser's scene (``SceneNodes`` on its client handle, seen by that browser alone), GUI and
time: one user's slider, Play, jump or camera moves no other browser's view, and its labels are laid out for its own
camera and canvas. A window too narrow to leave MIN_SCENE_PX beside the panel starts with the panel collapsed to a
strip. The GUI holds the time slider, play/pause, speed, jump buttons (the first tether break, or where an
unbreakable tether would have broken), camera modes, tether scale, readout (with the tether's temperature, safety
factor and links attached), the tether's colour legend, plots with a cursor, and the heat-shield temperature profile.
"""

from __future__ import annotations

import collections
import contextlib
import html
import io
import socket
import threading
import time
import warnings

import numpy as np

from tether_viz.view.colours import legend_html
from tether_viz.view.layout import Viewport
from tether_viz.view.panel import cursor_data, plot_options, readout_rows, span
from tether_viz.view.scene import CAMERA_MODES, Camera, Frames, decimate_index, tether_readout
from tether_viz.view.scene_nodes import SceneNodes

LOOPBACK = ("127.0.0.1", "localhost", "::1")
SPEEDS = {"10x": 10.0, "30x": 30.0, "100x": 100.0, "300x": 300.0, "1000x": 1000.0}
DEFAULT_SPEED = "100x"
SCALES = {"×1 (true)": 1.0, "×5": 5.0, "×20": 20.0, "×100": 100.0}
PLOT_POINTS = 300
FPS = 30.0
MIN_SCENE_PX = 600
"""A client whose canvas beside the docked panel is narrower than this (CSS px) starts with the panel collapsed."""
NARROW_CHECK_S = 30.0
"""For how long after it connects a client's canvas width may collapse the panel, once (it first reports its whole
window, then its canvas beside the docked panel)."""
CLOSED_WRITE = r"Queued a \w+ on a closed connection"
"""viser's warning for a message queued for a client that has left (once per connection)."""
LATENCIES_KEPT = 1000
"""How many of a view's latest frame updates keep their time (for benchmarks); all of them would grow the server by
one entry a frame for as long as it runs."""


class ViewerError(RuntimeError):
    """A problem the command line reports without a traceback (e.g. the port is in use)."""


def port_free(host: str, port: int) -> bool:
    fam = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(fam, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def start_server(host: str = "127.0.0.1", port: int = 8080):
    """A ViserServer on exactly host:port (port 0: any free port); ViewerError if it is taken."""
    import viser

    if not 0 <= int(port) <= 65535:
        raise ViewerError(f"port {port} is out of range (0-65535; 0 picks a free port)")
    if port != 0 and not port_free(host, port):
        raise ViewerError(f"port {port} on {host} is in use; pick another with --port (or --port 0 for any free port)")
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner even when not verbose
            server = viser.ViserServer(host=host, port=port, verbose=False)
    except OSError as err:
        raise ViewerError(f"cannot listen on {host}:{port}: {err}") from None
    if port != 0 and server.get_port() != port:  # viser moves on to the next port when one is busy
        got = server.get_port()
        server.stop()
        raise ViewerError(
            f"port {port} on {host} is in use (viser would have moved to {got}); pick another with --port (or --port 0)"
        )
    return server


def point_camera(camera, cam: Camera) -> None:
    """Point a client's camera (viser ``CameraHandle``) or the server's ``initial_camera`` at ``cam``."""
    camera.far, camera.near = cam.far, cam.near
    camera.position, camera.look_at = cam.position, cam.look_at
    if hasattr(camera, "up_direction"):  # a client's camera; the initial camera calls it ``up``
        camera.up_direction = cam.up
    else:
        camera.up = cam.up


class ViewerApp:
    """The live viewer: a server on which each browser gets its own ``ClientView`` (``views``, by client id)."""

    def __init__(self, server, frames: Frames, mode: str = "follow", scale: float = 1.0):
        self.server, self.fr, self.mode, self.scale = server, frames, mode, scale
        fr = frames
        server.gui.configure_theme(control_width="large", dark_mode=True)
        server.gui.main_panel.dock_right()  # the canvas ends where the panel starts
        point_camera(server.initial_camera, fr.camera(mode, scale))
        # What every view's plots share, computed once: the time plots (decimated) and the heat-shield profile.
        self.pi = decimate_index(fr.n, PLOT_POINTS)
        self.plot_x = fr.t[self.pi]
        self.plot_defs = [  # title, y label, curves, their legend labels and colours
            ("Altitude [km]", "altitude [km]", [fr.altitude[self.pi] / 1e3], ["altitude"], ["#1f77b4"]),
            (
                "Speed [km/s]",
                "speed [km/s]",
                [fr.speed[self.pi] / 1e3, fr.relative_speed[self.pi] / 1e3],
                ["inertial", "air-relative"],
                ["#2ca02c", "#9467bd"],
            ),
            ("Heat flux [kW/m²]", "heat flux [kW/m²]", [fr.heat_flux[self.pi] / 1e3], ["heat flux"], ["#d62728"]),
            (
                "Surface temperature [K]",
                "temperature [K]",
                [fr.surface_temperature[self.pi]],
                ["temperature"],
                ["#ff7f0e"],
            ),
        ]
        self.plot_spans = [span(d[2], pad=0.05) for d in self.plot_defs]
        self.depth_mm = fr.depth * 1e3
        self.t_range = span([fr.temperature], pad=0.05)
        self.interfaces_mm = fr.layer_bounds[1:-1] * 1e3
        # the depth grid plus each interface twice: a vertical marker series per interface (NaN elsewhere)
        self.profile_x = np.sort(np.concatenate([self.depth_mm, np.repeat(self.interfaces_mm, 2)]))
        self.profile_marks = []
        for b in self.interfaces_mm:
            m = np.full(len(self.profile_x), np.nan)
            k = int(np.searchsorted(self.profile_x, b))
            m[k], m[k + 1] = self.t_range
            self.profile_marks.append(m)
        self.views: dict[int, ClientView] = {}
        self._lock = threading.Lock()
        # A frame being sent when its client leaves: viser drops the rest of it, and says so.
        warnings.filterwarnings("ignore", message=CLOSED_WRITE, category=UserWarning)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True, name="tether-viz-play")
        self._thread.start()

    def _on_connect(self, client):
        view = ClientView(self, client)
        with self._lock:
            if client.client_id in self.server.get_clients():  # it may have left while its view was built
                self.views[client.client_id] = view

    def _on_disconnect(self, client):
        with self._lock:
            self.views.pop(client.client_id, None)

    def _loop(self):
        """Advance every playing view, FPS times a second."""
        while not self._stop.is_set():
            t0 = time.perf_counter()
            self._tick(t0)
            self._stop.wait(max(0.0, 1.0 / FPS - (time.perf_counter() - t0)))

    def _tick(self, now: float):
        """One step of playback for every view whose client is still connected (viser drops a client before it
        calls ``_on_disconnect``, and warns of a message queued for one that left). A method, so that no view
        outlives its client in the loop's locals."""
        connected = self.server.get_clients()
        with self._lock:
            views = [v for k, v in self.views.items() if k in connected]
        for view in views:
            view.tick(now)

    def stop(self):
        self._stop.set()
        self.server.stop()


class ClientView:
    """One view of the run, with its own scene, GUI and time, on ``host``: a browser's ``ClientHandle`` (that
    browser alone sees it), or the server (every browser sees it, which is how a script drives a view without one).
    ``set_frame(i)`` is what its time slider does."""

    def __init__(self, app: ViewerApp, host):
        import viser
        from viser import uplot

        self.app, self.host, self.fr = app, host, app.fr
        self.latencies: collections.deque[float] = collections.deque(maxlen=LATENCIES_KEPT)
        self.playing = False
        self.frame = 0  # what its scene and readout are built at
        self._lock = threading.RLock()
        self._since: float | None = time.monotonic()  # when it connected, until its canvas width was checked
        fr = self.fr
        self.nodes = SceneNodes(host, fr, app.mode, app.scale)
        gui = host.gui
        gui.add_markdown(f"**tether_viz — {html.escape(fr.name)}**  \n{fr.n} frames, t = 0 … {fr.t[-1]:.1f} s")
        self.readout = gui.add_markdown(self._readout_md(0))
        self.legend = gui.add_html(legend_html(fr))
        t_end = float(fr.t[-1])
        self.slider = gui.add_slider(
            "Time [s]", min=0.0, max=round(t_end, 1) if t_end > 0 else 1.0, step=0.1, initial_value=0.0
        )
        self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
        self.speed = gui.add_dropdown("Speed", options=list(SPEEDS), initial_value=DEFAULT_SPEED)
        with gui.add_folder("Jump to"):
            self.jump = {}
            for kind, label, t_ev, i_ev, _ in fr.events:
                if kind in self.jump:
                    continue
                b = gui.add_button(label, hint=f"t = {t_ev:.1f} s")
                b.on_click(lambda _e, i=i_ev: self.jump_to(i))
                self.jump[kind] = b
        with gui.add_folder("View"):
            self.camera_mode = gui.add_dropdown(
                "Camera", options=list(CAMERA_MODES.values()), initial_value=CAMERA_MODES[app.mode]
            )
            self.scale_dd = gui.add_dropdown(
                "Tether drawn",
                options=list(SCALES),
                initial_value=next((k for k, v in SCALES.items() if v == app.scale), list(SCALES)[0]),
            )
            gui.add_markdown(
                "Tether scale exaggerates only the drawing of the tether and station offsets from the "
                "capsule; trails and readouts are true."
            )
        self.plots = []
        with gui.add_folder("Plots"):
            for (title, y_label, ys, labels, colors), y_range in zip(app.plot_defs, app.plot_spans):
                series = [uplot.Series(label="time [s]")]
                series += [uplot.Series(label=lb, stroke=c, width=1.5) for lb, c in zip(labels, colors)]
                series.append(uplot.Series(label="now", stroke="#ffffff", width=1))
                self.plots.append(
                    gui.add_uplot(
                        data=cursor_data(app.plot_x, ys, fr.t[0], y_range),
                        series=tuple(series),
                        title=title,
                        aspect=1.6,
                        **plot_options("time [s]", span([app.plot_x]), y_label, y_range, legend=len(ys) > 1),
                    )
                )
        with gui.add_folder("Heat shield profile"):
            names = "; ".join(
                f"{b * 1e3:.1f}–{b2 * 1e3:.1f} mm {html.escape(n)}"  # markdown shows raw HTML
                for b, b2, n in zip(fr.layer_bounds[:-1], fr.layer_bounds[1:], fr.layer_names)
            )
            gui.add_markdown(
                f"Temperature through the layers at the current time (surface at 0 mm; grey lines: "
                f"layer interfaces). Layers: {names}"
            )
            self.profile = gui.add_uplot(
                data=self._profile_data(0),
                title="T [K] vs depth [mm]",
                aspect=1.4,
                series=(
                    uplot.Series(label="depth mm"),
                    uplot.Series(label="T K", stroke="#d62728", width=2),
                    *(
                        uplot.Series(label=f"interface {b:.1f} mm", stroke="#888888", width=1)
                        for b in app.interfaces_mm
                    ),
                ),
                **plot_options("depth [mm]", span([app.depth_mm]), "temperature [K]", app.t_range, legend=False),
            )
        self.slider.on_update(lambda _e: self._on_slider())
        self.play.on_click(lambda _e: self.toggle_play())
        self.camera_mode.on_update(lambda _e: self._on_camera())
        self.scale_dd.on_update(lambda _e: self._on_scale())
        if host is not app.server:
            host.camera.on_update(self._on_client_camera)
        self._apply_camera()
        self.set_frame(self._slider_frame())  # frame 0, unless the user moved the slider while the view was built

    # ---- helpers --------------------------------------------------------------------------------------
    def _readout_md(self, i: int) -> str:
        st = self.fr.state(i)
        rows = readout_rows(st)
        rows += [(f"tether {k}", v) for k, v in tether_readout(st).items()]
        if self.nodes.scale != 1.0:
            rows.append(("tether drawing", f"exaggerated ×{self.nodes.scale:g}"))
        return "| state | |\n|---|---|\n" + "\n".join(f"| {k} | {v} |" for k, v in rows)

    def _profile_data(self, i: int):
        """(depth, T, interface markers...) of frame i for the profile plot."""
        app = self.app
        return (app.profile_x, np.interp(app.profile_x, app.depth_mm, self.fr.temperature[i]), *app.profile_marks)

    def _on_client_camera(self, cam):
        """The client's camera or canvas changed: collapse the panel if its window is narrow (once, just after it
        connected), and lay the labels out for this camera."""
        if cam.image_width <= 0 or cam.image_height <= 0:
            return
        with self._lock:
            if self._since is not None:
                if time.monotonic() - self._since >= NARROW_CHECK_S:
                    self._since = None
                elif cam.image_width < MIN_SCENE_PX:
                    self.host.gui.main_panel.minimize()
                    self._since = None  # else the next report may be its canvas beside the docked panel
            self.nodes.set_view(
                Viewport.looking_at(
                    cam.position, cam.look_at, cam.up_direction, cam.fov, cam.image_width, cam.image_height
                )
            )

    def _apply_camera(self):
        """Point the client's camera (the server's initial camera for a shared view) for the view's mode."""
        cam = self.fr.camera(self.nodes.mode, self.nodes.scale)
        if self.host is self.app.server:
            point_camera(self.host.initial_camera, cam)
            return
        point_camera(self.host.camera, cam)
        try:
            self.host.camera.max_orbit_distance = 100 * self.fr.earth_radius_km
        except Exception:
            pass

    # ---- actions ---------------------------------------------------------------------------------------
    def set_frame(self, i: int):
        """Update scene, readout and plots to frame i; records the latency."""
        t0 = time.perf_counter()
        with self._lock:
            fr, app = self.fr, self.app
            i = int(np.clip(i, 0, fr.n - 1))
            with self.host.atomic():
                self.nodes.show(i, force=True)
                self.readout.content = self._readout_md(i)
                tc = float(fr.t[i])
                for plot, d, y_range in zip(self.plots, app.plot_defs, app.plot_spans):
                    plot.data = cursor_data(app.plot_x, d[2], tc, y_range)
                self.profile.data = self._profile_data(i)
            self.frame = i
        self.latencies.append(time.perf_counter() - t0)

    def _slider_frame(self) -> int:
        """The frame at the slider's value (shown to 0.1 s: the last frame within 0.05 s after it)."""
        return self.fr.index_at(float(self.slider.value), tol=0.05 + 1e-9)

    def _on_slider(self):
        i = self._slider_frame()
        if i != self.frame:
            self.set_frame(i)

    def _set_slider_to(self, i: int):
        v = round(float(self.fr.t[i]), 1)
        v = min(v, self.slider.max)
        if abs(self.slider.value - v) < 1e-9:
            self.set_frame(i)
        else:
            self.slider.value = v  # calls _on_slider
        if self.frame != i:
            self.set_frame(i)

    def jump_to(self, i: int):
        self.pause()
        self._set_slider_to(i)

    def toggle_play(self):
        if self.playing:
            self.pause()
        else:
            self.start_play()

    def start_play(self):
        import viser

        if self.frame >= self.fr.n - 1:
            self._set_slider_to(0)
        self._play_t = float(self.fr.t[self.frame])
        self._play_wall = time.perf_counter()
        self.playing = True
        self.play.label = "Pause"
        self.play.icon = viser.Icon.PLAYER_PAUSE

    def pause(self):
        import viser

        if self.playing:
            self.playing = False
            self.play.label = "Play"
            self.play.icon = viser.Icon.PLAYER_PLAY

    def tick(self, now: float):
        """Playback: show the frame of wall time ``now`` (time.perf_counter()) at the chosen speed."""
        if not self.playing:
            return
        t_sim = self._play_t + (now - self._play_wall) * SPEEDS.get(self.speed.value, 100.0)
        if t_sim >= self.fr.t[-1]:
            self._set_slider_to(self.fr.n - 1)
            self.pause()
        else:
            i = self.fr.index_at(t_sim)
            if i != self.frame:
                self._set_slider_to(i)

    def _on_camera(self):
        mode = next(k for k, v in CAMERA_MODES.items() if v == self.camera_mode.value)
        with self._lock:
            self.nodes.set_mode(mode)
            self._apply_camera()

    def _on_scale(self):
        with self._lock:
            self.nodes.set_scale(SCALES[self.scale_dd.value])
            self._apply_camera()
            self.set_frame(self.frame)


def wait_forever(app: "ViewerApp") -> None:
    """Block until Ctrl+C or SIGTERM, then stop the server."""
    import signal

    def _term(_sig, _frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, _term)
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        app.stop()


def serve(
    frames: Frames,
    host: str = "127.0.0.1",
    port: int = 8080,
    mode: str = "follow",
    scale: float = 1.0,
    allow_remote: bool = False,
) -> ViewerApp:
    if host not in LOOPBACK and not allow_remote:
        raise ViewerError(
            f"refusing to listen on {host}: only loopback by default; pass --allow-remote to expose "
            "the viewer on the network"
        )
    server = start_server(host, port)
    try:
        return ViewerApp(server, frames, mode=mode, scale=scale)
    except Exception:
        server.stop()
        raise
