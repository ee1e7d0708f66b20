"""RerunRecorder: a simulate() sink that streams the run into a Rerun .rrd file (rerun-sdk 0.41).

Samples are buffered and sent with the columnar ``send_columns`` every ``flush_every`` samples and at
the end (about 80x cheaper than per-step ``log``), then flushed to disk, so the file grows as the run
goes and a killed run loses at most the unflushed batch. ``write(columns)`` takes samples already
stacked into columns (``record.columns``), as ``record.process.RecorderProcess`` hands them over. The file
sink writes through ``record.rrd_file``, so that a write the disk refuses is an OSError naming the file, raised
at the next flush, and the file holds what came before it.

Scene: kilometres in the inertial frame, origin at the Earth's centre (float32 in km is good to
~0.5 m at Earth's radius, and the viewer's camera and point radii behave). The Earth is a true-scale
two-tone globe with a graticule and Natural Earth's coastlines under ``/world/earth``, rotated per step by Ω t. The
tether is one strip a link still attached to the capsule, coloured by the link's temperature on the shared scale of
``tether_viz.graphics.palette`` (explained by the colour bar and swatches of ``/legend/tether``, and in words by the
``/world/tether/legend`` text); broken links are not drawn. ``/world/local`` turns with the capsule's local
axes and ``/world/local/capsule`` moves up to the capsule: the frames of the blueprint's globe and follow views
(``record.rrd_blueprint``), which so keep the capsule in view wherever it is on its orbit.
Exact SI copies of every Sample field are kept as Scalars under ``/data/<field>`` for
``tether_viz.record.readback.load``.

Temperature profile: a few layer-interface series (surface, each interface, back face) as time series
read best next to the other plots and are fully columnar; a depth x time heat map (a Tensor resampled
evenly in depth and time from the entry interface on, re-logged statically every ``HEATMAP_EVERY``
flushes and at the end) gives the overview, shown as a 2-D figure with depth and time ticks and a colour bar
(``record.rrd_figures``: Rerun's TensorView has no ticks); a decimated BarChart of the current profile (sent
as columns too) can be scrubbed with the time cursor.

Live: the same recording stream also goes to Rerun viewers over gRPC (``connect``: their URLs; ``spawn``: a
viewer started here, ``record.live.RERUN_SPAWN_PORT``), one stream with a file sink and a gRPC sink each
(``set_sinks``), so the viewers get exactly what the file gets. Batches are then also sent every
``LIVE_SEND_S`` of wall time, so that the viewer follows the run, and flushed with a timeout: a viewer that is
not there (or goes away) costs a warning and ``LIVE_FLUSH_TIMEOUT_S`` a flush, batches then going only when
full (as with no viewer) until a flush goes through; never the run. The file is complete when it is closed
(rerun-sdk then tries an absent viewer for 5 s more); a killed run may lose one more batch, whose flush timed out.
"""

import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from tether_viz.graphics import globe
from tether_viz.graphics.palette import link_rgb
from tether_viz.record import channels as C
from tether_viz.record import integrity
from tether_viz.record.columns import Buffer, length
from tether_viz.record.live import RERUN_SPAWN_PORT, say
from tether_viz.record.rrd_blueprint import SERIES_RGB, SERIES_WIDTH, blueprint
from tether_viz.record.rrd_figures import heatmap_figure, local_frames, tether_scale_figure
from tether_viz.record.rrd_file import RrdFile
from tether_viz.run.result import SERIES

if not rr.__version__.startswith(C.RERUN_SDK_PIN + "."):  # pragma: no cover
    raise ImportError(f"tether_viz's .rrd layout needs rerun-sdk {C.RERUN_SDK_PIN}.*, found {rr.__version__}")

HEATMAP_ROWS = 200  # depth rows of the heat map (even in depth, surface first)
HEATMAP_COLUMNS = 400  # time columns of the heat map at most (even in time)
HEATMAP_GAMMA = 0.5  # colour of ((T - min) / (max - min)) ** gamma: the soak shows beside the surface's peak
TRAIL_POINTS = 120  # points in a trail
TRAIL_SPACING_S = 10.0  # seconds between trail points
BAR_EVERY_S = 10.0  # seconds between current-profile bar charts
HEATMAP_EVERY = 4  # flushes of flush_every samples between re-logs of the heat map (and at the end): each
# costs ~2 ms and ~0.1 MB
LIVE_SEND_S = 0.5  # wall-clock seconds between batches sent when streaming live
LIVE_FLUSH_TIMEOUT_S = 0.5  # a flush waits at most this long for the live viewers
_STRIP_TYPE = rr.components.LineStrip3DBatch([]).as_arrow_array().type
_TENSOR_TYPE = rr.components.TensorDataBatch(np.zeros(1)).as_arrow_array().type


TETHER_SERIES = ("max_tether_temperature_K", "max_tether_strength_use")  # plotted only when there is a tether


def heatmap(t, temps, depth, rows: int = HEATMAP_ROWS, columns: int = HEATMAP_COLUMNS):
    """Temperatures (rows x columns, K) on even depth and time grids (linear between samples and nodes).

    ``temps[i]`` is the profile on the nodes ``depth`` at ``t[i]``; returns the grid and its depth and time axes.
    """
    t = np.asarray(t, float)
    tt = np.linspace(t[0], t[-1], min(columns, len(t)))
    dd = np.linspace(depth[0], depth[-1], rows)
    hi = np.minimum(np.searchsorted(t, tt), len(t) - 1)
    lo = np.maximum(hi - 1, 0)
    span = t[hi] - t[lo]
    w = np.divide(tt - t[lo], span, out=np.zeros_like(tt), where=span > 0)
    at_t = [(1 - wi) * temps[a] + wi * temps[b] for a, b, wi in zip(lo, hi, w)]
    return np.array([np.interp(dd, depth, p) for p in at_t]).T, dd, tt


def strips(points, lengths) -> pa.Array:
    """A LineStrip3D batch: consecutive runs of ``lengths`` of the (k, 3) ``points`` (km), as one Arrow array
    (rerun-sdk takes it as it is; its own conversion loops over the strips in Python)."""
    offsets = np.zeros(len(lengths) + 1, np.int32)
    np.cumsum(lengths, out=offsets[1:])
    values = pa.FixedSizeListArray.from_arrays(
        pa.array(np.asarray(points, np.float32).reshape(-1)), type=_STRIP_TYPE.value_type
    )
    return pa.ListArray.from_arrays(pa.array(offsets), values, type=_STRIP_TYPE)


def bar_charts(values) -> pa.Array:
    """A TensorData batch: one 1-D float64 tensor a row of ``values`` (n, k), as one Arrow array (rerun-sdk's own
    conversion takes one tensor at a time, about 0.5 ms each)."""
    n, k = values.shape
    union = _TENSOR_TYPE.field("buffer").type
    f64 = [f.name for f in union].index("F64")
    children = [pa.nulls(0, type=f.type) for f in union]
    children[f64] = pa.ListArray.from_arrays(
        pa.array(np.arange(0, n * k + 1, k, dtype=np.int32)),
        pa.array(np.asarray(values, np.float64).ravel()),
        type=union[f64].type,
    )
    buffer = pa.Array.from_buffers(
        union,
        n,
        [
            None,
            pa.array(np.full(n, union.type_codes[f64], np.int8)).buffers()[1],
            pa.array(np.arange(n, dtype=np.int32)).buffers()[1],
        ],
        children=children,
    )
    shape = pa.ListArray.from_arrays(
        pa.array(np.arange(n + 1, dtype=np.int32)),
        pa.array(np.full(n, k, np.uint64)),
        type=_TENSOR_TYPE.field("shape").type,
    )
    return pa.StructArray.from_arrays(
        [shape, pa.nulls(n, _TENSOR_TYPE.field("names").type), buffer], fields=list(_TENSOR_TYPE)
    )


def trails(history, points, take, show):
    """One trail a row of a batch: the last TRAIL_POINTS of ``history`` (k, 3) and of the batch's ``points``
    (n, 3) where ``take`` (n,) up to that row, then the row's own point where ``show`` (n,).

    Returns the trails' points (consecutive), their lengths, and the history to carry to the next batch."""
    full = np.concatenate([history, points[take]])
    count = len(history) + np.cumsum(take)  # history points up to each row
    start = np.maximum(count - TRAIL_POINTS, 0)
    kept = count - start
    lengths = kept + show
    row = np.repeat(np.arange(len(points)), lengths)
    j = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)  # position within the trail
    index = np.where(j < kept[row], start[row] + j, len(full) + row)  # past the history: the row's own point
    return np.concatenate([full, points])[index], lengths, full[-TRAIL_POINTS:]


def _uv_sphere(radius: float, n_lat: int = 48, n_lon: int = 96):
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)
    lon = np.linspace(0, 2 * np.pi, n_lon + 1)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    unit = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], -1).reshape(-1, 3)
    idx = np.arange((n_lat + 1) * (n_lon + 1)).reshape(n_lat + 1, n_lon + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    tris = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    sector = (np.floor(lo / (np.pi / 6)).astype(int) + np.floor((la + np.pi / 2) / (np.pi / 6)).astype(int)) % 2
    colors = np.where(sector.reshape(-1, 1) == 0, [[30, 80, 180]], [[40, 130, 90]]).astype(np.uint8)
    return (unit * radius).astype(np.float32), tris.astype(np.uint32), unit.astype(np.float32), colors


class RerunRecorder:
    """Write the run to ``path`` (.rrd) as it is simulated. See the README's entity table."""

    def __init__(
        self,
        path,
        flush_every: int = C.RRD_FLUSH_EVERY,
        recording_id: str | None = None,
        connect: tuple = (),
        spawn: bool = False,
    ):
        """``path``: the .rrd (None: no file); ``connect``: gRPC URLs of running viewers
        (rerun+http://HOST:PORT/proxy); ``spawn``: start a viewer and stream to it as well."""
        if path is None and not connect and not spawn:
            raise ValueError("RerunRecorder: give a path, a viewer to connect to, spawn=True, or more")
        self.path = Path(path) if path is not None else None
        self.connect, self.spawn = tuple(connect), spawn
        self.live = bool(connect or spawn)
        self.sent_at = 0.0  # time.monotonic() of the last batch sent
        self.stalled = False  # the last flush timed out: batches only when full, until one goes through
        self.warned = False
        self.flush_every = max(1, int(flush_every))
        self.recording_id = recording_id
        self.rec = None
        self.file = None  # the RrdFile the FileSink writes through
        self.buffer = Buffer()
        self.n_sent = 0
        self.events = []

    # --- Sink -------------------------------------------------------------------------------------------
    def start(self, scenario):
        from tether_viz.physics.conduction import make_grid

        self.scenario = scenario
        self.depth = make_grid(scenario.layers).x
        # profile series at the surface, each layer interface and the back face
        bounds = np.cumsum([0.0] + [layer.thickness for layer in scenario.layers])
        self.layer_cols = sorted({int(np.argmin(np.abs(self.depth - b))) for b in bounds})
        names = (
            ["surface"]
            + [
                f"{scenario.layers[i].material.split('(')[-1].rstrip(')')}/"
                f"{scenario.layers[i + 1].material.split('(')[-1].rstrip(')')}"
                for i in range(len(scenario.layers) - 1)
            ]
            + ["back face"]
        )
        self.layer_names = (
            [f"{n} ({self.depth[c] * 1e3:.1f} mm)" for n, c in zip(names, self.layer_cols)]
            if len(names) == len(self.layer_cols)
            else [f"{self.depth[c] * 1e3:.1f} mm" for c in self.layer_cols]
        )
        step = scenario.output_step
        self.trail_every = max(1, int(round(TRAIL_SPACING_S / step)))
        self.bar_every = max(1, int(round(BAR_EVERY_S / step)))
        self.trail_cap, self.trail_sta = np.empty((0, 3), np.float32), np.empty((0, 3), np.float32)
        self.ground = []  # the ground track so far: Earth-fixed points (km) under the capsule
        self.heat_t, self.heat_T = [], []  # the heat map's history: the whole run until the entry interface
        self.heat_range = [np.inf, -np.inf]
        self.heat_logged = True
        self.entered = False
        self.heat_next = HEATMAP_EVERY * self.flush_every  # samples sent before the next re-log of the heat map

        rec = self.rec = rr.RecordingStream(C.RERUN_APP_ID, recording_id=self.recording_id)
        if hasattr(rec, "set_log_time_enabled"):
            rec.set_log_time_enabled(False)
        if hasattr(rec, "set_log_tick_enabled"):
            rec.set_log_tick_enabled(False)
        self.series = tuple(k for k in C.RRD_SERIES if scenario.links or k not in TETHER_SERIES)
        self.tether_range = C.tether_temperature_range(scenario)
        self._open(
            rec,
            blueprint(
                self.series, scenario.tether_length * C.KM if scenario.links else 0.0, scenario.earth_radius * C.KM
            ),
        )
        meta = C.metadata(scenario)
        rec.send_recording_name(f"tether_viz {scenario.name}")
        rec.send_property(C.METADATA_NAME, rr.AnyValues(**meta))
        rec.log(C.E_META, rr.AnyValues(**meta), static=True)
        rec.log(C.E_DATA, rr.AnyValues(metadata_crc32=integrity.text_crc32(integrity.non_empty(meta))), static=True)
        rec.log(
            C.E_META + "/scenario",
            rr.TextDocument(scenario.text or json.dumps(C.scenario_doc(scenario), indent=2), media_type="text/plain"),
            static=True,
        )
        rec.log(C.E_META + "/depth_m", rr.Scalars(self.depth), static=True)
        rec.log(C.E_WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        r_km = scenario.earth_radius * C.KM
        v, tri, nrm, col = _uv_sphere(r_km)
        rec.log(
            C.E_GLOBE,
            rr.Mesh3D(vertex_positions=v, triangle_indices=tri, vertex_normals=nrm, vertex_colors=col),
            static=True,
        )
        lines, prime = globe.graticule(r_km * 1.002, points=180)
        rec.log(
            C.E_GRATICULE,
            rr.LineStrips3D([*lines, prime], colors=[255, 220, 60], radii=rr.Radius.ui_points(1.0)),
            static=True,
        )
        rec.log(
            C.E_COASTLINES,
            rr.LineStrips3D(globe.coastlines(r_km * 1.002), colors=[*globe.COAST_RGB], radii=rr.Radius.ui_points(1.2)),
            static=True,
        )
        shell, shell_prime = globe.graticule(r_km + globe.ATMOSPHERE_SHELL_KM, 45.0, 180)
        rec.log(
            C.E_ATMOSPHERE,
            rr.LineStrips3D([*shell, shell_prime], colors=[120, 200, 255, 90], radii=rr.Radius.ui_points(0.7)),
            static=True,
        )
        rec.log(C.E_CAPSULE, rr.Points3D.from_fields(colors=[255, 110, 0], radii=rr.Radius.ui_points(6.0)), static=True)
        rec.log(
            C.E_STATION, rr.Points3D.from_fields(colors=[220, 220, 220], radii=rr.Radius.ui_points(5.0)), static=True
        )
        # no static colours here: static data would hide the per-step colours of the links
        rec.log(C.E_TETHER, rr.LineStrips3D.from_fields(radii=rr.Radius.ui_points(1.5)), static=True)
        rec.log(C.E_TETHER_LEGEND, rr.TextDocument(C.tether_legend(scenario), media_type="text/markdown"), static=True)
        if scenario.links:
            tether_scale_figure(rec, *self.tether_range)
        rec.log(
            C.E_CAPSULE_TRAIL,
            rr.LineStrips3D.from_fields(colors=[255, 160, 60], radii=rr.Radius.ui_points(2.0)),
            static=True,
        )
        rec.log(
            C.E_STATION_TRAIL,
            rr.LineStrips3D.from_fields(colors=[160, 160, 160], radii=rr.Radius.ui_points(1.0)),
            static=True,
        )
        rec.log(
            C.E_GROUND_POINT, rr.Points3D.from_fields(colors=[255, 110, 0], radii=rr.Radius.ui_points(4.0)), static=True
        )
        for k in self.series:
            label, unit = C.RRD_SERIES[k]
            rec.log(
                f"{C.E_SERIES}/{k}",
                rr.SeriesLines(
                    names=f"{label} [{unit}]" if unit else label, colors=[*SERIES_RGB[k]], widths=SERIES_WIDTH
                ),
                static=True,
            )
        rec.log(C.E_PROFILE_LAYERS, rr.SeriesLines(names=self.layer_names), static=True)
        self._flush()

    def sample(self, s):
        self.buffer.add(s)
        if self._due():
            self._send()

    def write(self, columns: dict):
        """Record a batch of samples stacked into columns."""
        self.buffer.extend(columns)
        if self._due():
            self._send()

    def event(self, e):
        self.events.append(e)
        self.rec.set_time("sim_time", duration=e.t)
        self.rec.log(
            C.E_EVENTS,
            rr.TextLog(
                f"{e.kind}: {e.detail}" if e.detail else e.kind,
                level="WARN" if e.kind in ("tether_break", "tether_cut", "end") else "INFO",
            ),
            rr.AnyValues(t_s=e.t, kind=e.kind, detail=e.detail, crc32=integrity.text_crc32([e.t, e.kind, e.detail])),
        )
        self.rec.reset_time()

    def finish(self, result):
        self._send()
        self._log_heatmap()
        if self.ground:  # the whole ground track, on the turning globe
            self.rec.log(
                C.E_GROUND_TRACK,
                rr.LineStrips3D(
                    [np.concatenate(self.ground)], colors=[*globe.GROUND_TRACK_RGB], radii=rr.Radius.ui_points(2.5)
                ),
                static=True,
            )
        summary = C.summary_message(result)
        self.rec.log(C.E_SUMMARY, rr.TextDocument(json.dumps(summary, indent=2), media_type="text/plain"), static=True)
        text = json.dumps(summary)
        self.rec.log(
            C.E_SUMMARY,
            rr.AnyValues(complete="true", summary_json=text, summary_crc32=integrity.text_crc32(text)),
            static=True,
        )
        self._flush()

    def close(self):
        if self.rec is None:
            return
        try:
            self._send()
            self._log_heatmap()
        finally:
            try:
                self._flush()
            finally:
                self.rec.disconnect()  # a live viewer not there: up to 5 s of rerun-sdk's last attempt
                self.rec = None
                if self.file is not None:
                    file, self.file = self.file, None
                    file.close()  # raises the error of a write the file refused

    # ----------------------------------------------------------------------------------------------------
    def _open(self, rec, default_blueprint):
        """Attach the sinks: the file, and the live viewers (spawned first, if asked)."""
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.file = RrdFile(self.path)
        if not self.live:
            rec.save(self.file.sink_path, default_blueprint=default_blueprint)
            return
        urls = list(self.connect)
        if self.spawn:
            rr.spawn(
                port=RERUN_SPAWN_PORT,
                connect=False,
                recording=rec,
                executable_path=shutil.which("rerun") or str(Path(sys.executable).with_name("rerun")),
            )
            urls.append(f"rerun+http://127.0.0.1:{RERUN_SPAWN_PORT}/proxy")
        urls = list(dict.fromkeys(urls))  # set_sinks refuses two sinks to one URL
        sinks = [rr.FileSink(self.file.sink_path)] if self.file is not None else []
        rec.set_sinks(*sinks, *(rr.GrpcSink(url) for url in urls))
        # sent after the sinks are set: set_sinks(default_blueprint=...) with a gRPC sink waits for this blueprint to
        # reach a viewer, forever if none is there (rerun-sdk 0.41)
        rec.send_blueprint(default_blueprint, make_active=False, make_default=True)
        for url in urls:
            say(f"streaming to the Rerun viewer at {url}")

    def _due(self) -> bool:
        """Whether the buffer is to be sent now: it is full, or it is streamed live to viewers that take it and
        LIVE_SEND_S have gone."""
        return len(self.buffer) >= self.flush_every or (
            self.live and not self.stalled and time.monotonic() - self.sent_at >= LIVE_SEND_S
        )

    def _flush(self):
        """Flush to the file (all of it; an OSError if it refused a write) and to the live viewers (waiting at most
        LIVE_FLUSH_TIMEOUT_S)."""
        if not self.live:
            self.rec.flush()
        else:
            try:
                self.rec.flush(timeout_sec=LIVE_FLUSH_TIMEOUT_S)
                self.stalled = False
            except RuntimeError as err:  # a viewer not there or not keeping up: it gets what it can, the file all
                self.stalled = True
                if not self.warned:
                    say(f"warning: a Rerun viewer does not take the stream ({err}); the run and the file go on")
                    self.warned = True
        if self.file is not None:
            self.file.drain()

    def _send(self):
        c = self.buffer.take()
        if c is None:
            return
        rec = self.rec
        n = length(c)
        t = c["t"]
        steps = np.arange(self.n_sent, self.n_sent + n)
        self.n_sent += n
        idx = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=t)]
        km = C.KM

        def cols(entity, values):  # Scalars, one or more per row
            values = np.asarray(values, float).reshape(n, -1)
            col = rr.Scalars.columns(scalars=values.ravel())
            if values.shape[1] != 1:
                col = col.partition(np.full(n, values.shape[1]))
            rec.send_columns(entity, indexes=idx, columns=col)

        def pad3(xy):  # (..., 2) in the orbit plane or (..., 3) -> (..., 3), km, float32
            return globe.as_km3(xy).astype(np.float32)

        # exact copies of every Sample field (shapes recorded once, for the reader)
        phase = np.where(c["phase"] == C.PHASES[1], 1.0, 0.0)
        exact = [np.asarray(phase if name == "phase" else c[name], float).reshape(n, -1) for name in SERIES]
        for name, values in zip(SERIES, exact):
            cols(f"{C.E_DATA}/{name}", values)
        cols(C.E_DATA_CRC, integrity.values_crc32(np.concatenate(exact, axis=1)))  # found by the reader if altered
        if self.n_sent == n:
            shapes = {name: list(c[name].shape[1:]) for name in SERIES if name != "phase"}
            rec.log(C.E_DATA, rr.AnyValues(shapes_json=json.dumps(shapes)), static=True)

        # plots
        caps = C.capsule_state(c)
        for k in self.series:
            if k == "phase":
                cols(f"{C.E_SERIES}/phase", phase)
            else:  # a gap where the value is not finite (e.g. no strength left: strength in use = inf)
                v = np.asarray(caps[k], float)
                cols(f"{C.E_SERIES}/{k}", np.where(np.isfinite(v), v, np.nan))

        # 3-D scene
        half = 0.5 * c["earth_angle"]  # about z: quaternion (x, y, z, w) = (0, 0, sin θ/2, cos θ/2)
        zero = np.zeros(n)
        rec.send_columns(
            C.E_EARTH,
            indexes=idx,
            columns=rr.Transform3D.columns(quaternion=np.stack([zero, zero, np.sin(half), np.cos(half)], 1)),
        )
        nodes = pad3(c["nodes_r"])  # (n, N+1, 3); in the swing the last node is the station
        cap = nodes[:, 0]
        sta = pad3(c["station_r"])
        attached = np.arange(nodes.shape[1] - 1) < caps["tether_links_attached"][:, None]  # (n, N)
        segments = np.stack([nodes[:, :-1], nodes[:, 1:]], 2)[attached]  # (links drawn, 2, 3)
        colors = link_rgb(c["tether_temperature"][attached], c["tether_strain"][attached], *self.tether_range)
        links = strips(segments.reshape(-1, 3), np.full(len(segments), 2))
        rec.send_columns(
            C.E_TETHER,
            indexes=idx,
            columns=rr.LineStrips3D.columns(strips=links, colors=colors).partition(attached.sum(1)),
        )
        rec.send_columns(C.E_CAPSULE, indexes=idx, columns=rr.Points3D.columns(positions=cap))
        rec.send_columns(
            C.E_LOCAL,
            indexes=idx,
            columns=rr.Transform3D.columns(quaternion=local_frames(cap, pad3(c["nodes_v"][:, 0]))),
        )
        rec.send_columns(
            C.E_FOLLOW,
            indexes=idx,
            columns=rr.Transform3D.columns(translation=np.c_[zero, zero, np.linalg.norm(cap, axis=1)]),
        )
        take = steps % self.trail_every == 0
        ground = C.ground_point_km(c["latitude"], c["longitude"], self.scenario.earth_radius)
        rec.send_columns(C.E_GROUND_POINT, indexes=idx, columns=rr.Points3D.columns(positions=ground))
        self.ground.append(ground[take])
        ok = np.all(np.isfinite(sta), axis=1)
        if ok.any():
            idx_ok = [rr.TimeColumn("step", sequence=steps[ok]), rr.TimeColumn("sim_time", duration=t[ok])]
            rec.send_columns(C.E_STATION, indexes=idx_ok, columns=rr.Points3D.columns(positions=sta[ok]))
        points, lengths, self.trail_cap = trails(self.trail_cap, cap, take, np.ones(n, bool))
        rec.send_columns(
            C.E_CAPSULE_TRAIL,
            indexes=idx,
            columns=rr.LineStrips3D.columns(strips=strips(points, lengths)).partition(np.ones(n, int)),
        )
        points, lengths, self.trail_sta = trails(self.trail_sta, sta, take & ok, ok)
        rec.send_columns(
            C.E_STATION_TRAIL,
            indexes=idx,
            columns=rr.LineStrips3D.columns(strips=strips(points, lengths)).partition(np.ones(n, int)),
        )

        # temperature profile
        temps = c["temperature"]
        rec.send_columns(
            C.E_PROFILE_LAYERS,
            indexes=idx,
            columns=rr.Scalars.columns(scalars=temps[:, self.layer_cols].ravel()).partition(
                np.full(n, len(self.layer_cols))
            ),
        )
        bars = steps % self.bar_every == 0
        if bars.any():
            rec.send_columns(
                C.E_PROFILE_CURRENT,
                indexes=[rr.TimeColumn("step", sequence=steps[bars]), rr.TimeColumn("sim_time", duration=t[bars])],
                columns=rr.BarChart.columns(values=bar_charts(temps[bars])),
            )
        keep = 0
        if not self.entered:
            inside = np.flatnonzero(c["altitude"] * km <= globe.ATMOSPHERE_SHELL_KM)
            if inside.size:
                self.entered, keep = True, int(inside[0])
                self.heat_t, self.heat_T, self.heat_range = [], [], [np.inf, -np.inf]
        self.heat_t.extend(t[keep:].tolist())
        self.heat_T.extend(temps[keep:])
        self.heat_range = [min(self.heat_range[0], temps[keep:].min()), max(self.heat_range[1], temps[keep:].max())]
        self.heat_logged = False
        if self.n_sent >= self.heat_next:
            self.heat_next = self.n_sent + HEATMAP_EVERY * self.flush_every
            self._log_heatmap()
        self._flush()
        self.sent_at = time.monotonic()

    def _log_heatmap(self):
        """Log the heat map of the history so far (static: the last one logged stays), unless it is logged."""
        if self.heat_logged or not self.heat_t:
            return
        heat, dd, tt = heatmap(self.heat_t, self.heat_T, self.depth)
        lo, hi = self.heat_range
        dt = (tt[-1] - tt[0]) / max(1, len(tt) - 1)
        window = f" below {globe.ATMOSPHERE_SHELL_KM:.0f} km" if self.entered else ""
        dims = [
            f"depth 0-{dd[-1] * 1e3:.1f} mm ({(dd[1] - dd[0]) * 1e3:.2f} mm/row)",
            f"time {tt[0]:.0f}-{tt[-1]:.0f} s{window} ({dt:.1f} s/column)",
        ]
        hi = max(hi, lo + 1.0)  # a constant map: 1 K wide
        heat = heat.astype(np.float32)  # the figure's colours are those of the values logged
        self.rec.log(C.E_PROFILE_HEATMAP, rr.Tensor(heat, dim_names=dims, value_range=(lo, hi)), static=True)
        heatmap_figure(self.rec, heat, dd, tt, lo, hi, HEATMAP_GAMMA, self.entered)
        self.heat_logged = True
