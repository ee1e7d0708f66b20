"""The 3-D scene of a run on a viser scene: ``SceneNodes`` creates it, ``show(i)`` moves it to frame i in one
``atomic()`` batch.

Its host is a viser server (every client sees it; what the offline exporter records) or one client's handle (that
client alone: the live viewer gives each browser its own). Its labels are laid out for one camera and canvas
(``view.annotations``): the client's own, or, before it reports one, the camera mode's on a nominal canvas.
"""

from __future__ import annotations

import numpy as np

from tether_viz.graphics import globe
from tether_viz.view.annotations import NOMINAL_CANVAS_PX, Annotations, mode_view
from tether_viz.view.colours import display_rgb, scene_legend
from tether_viz.view.layout import Viewport
from tether_viz.view.scene import CAMERA_MODES, Frames, readout_text


class SceneNodes:
    """The 3-D scene of a run on ``host`` (a viser server, or one client's handle); ``show(i)`` updates it to
    frame i."""

    def __init__(self, host, frames: Frames, mode: str = "follow", scale: float = 1.0, hud: bool = True):
        self.host, self.fr, self.mode, self.scale = host, frames, mode, scale
        self.i = -1
        sc = host.scene
        sc.set_up_direction("+z")
        fr = frames
        r = fr.earth_radius_km
        self.world = sc.add_frame("/world", show_axes=False)
        self.earth = sc.add_frame("/world/earth", show_axes=False)
        sc.add_icosphere("/world/earth/globe", radius=r, color=(35, 85, 170), subdivisions=4)
        lines, prime = globe.graticule(r * 1.0005, 15.0, 120)
        grid, prime = globe.segments(lines).astype(np.float32), globe.segments([prime * 1.0005]).astype(np.float32)
        sc.add_line_segments(
            "/world/earth/graticule", points=grid, colors=(150, 190, 235), thickness=1.0, thickness_units="screen"
        )
        sc.add_line_segments(
            "/world/earth/prime_meridian", points=prime, colors=(255, 210, 0), thickness=2.5, thickness_units="screen"
        )
        coast = globe.segments(globe.coastlines(r * 1.001)).astype(np.float32)
        sc.add_line_segments(
            "/world/earth/coastlines",
            points=coast,
            colors=tuple(display_rgb(globe.COAST_RGB).tolist()),
            thickness=1.5,
            thickness_units="screen",
        )
        if len(fr.ground_km) > 1:  # the whole ground track, Earth-fixed: it turns with the globe
            sc.add_line_segments(
                "/world/earth/ground_track",
                points=globe.segments([fr.ground_km]).astype(np.float32),
                colors=tuple(display_rgb(globe.GROUND_TRACK_RGB).tolist()),
                thickness=3.5,
                thickness_units="screen",
            )
        self.tether_rgb = display_rgb(fr.tether_rgb)  # (n, N, 3) what to send for each link's colour
        self.tether = sc.add_line_segments(
            "/world/tether",
            points=fr.tether_segments(0, scale),
            colors=self._tether_colors(0),
            thickness=5.0,
            thickness_units="screen",
        )
        self.tether_masses = sc.add_point_cloud(
            "/world/tether_masses",
            points=fr.tether_masses(0, scale),
            colors=(255, 255, 255),
            point_size=0.4,
            point_shape="circle",
            precision="float32",
        )
        self.capsule = sc.add_icosphere("/world/capsule", radius=0.25, color=(255, 90, 0), subdivisions=2)
        self.station = sc.add_box("/world/station", color=(200, 200, 60), dimensions=(0.6, 0.6, 0.6))
        self.inertial = sc.add_frame("/world/inertial", show_axes=False)  # at -origin: the Earth's centre
        # The top of the atmosphere: a ring in the capsule's orbital plane. (A translucent shell would tint the
        # tether's temperature colours wherever the client blends it over them.)
        self.atmosphere = sc.add_frame("/world/inertial/atmosphere", show_axes=False)
        u = np.linspace(0.0, 2 * np.pi, 721)
        ring = (r + globe.ATMOSPHERE_SHELL_KM) * np.stack([np.cos(u), np.sin(u), np.zeros_like(u)], axis=1)
        sc.add_line_segments(
            "/world/inertial/atmosphere/ring",
            points=np.stack([ring[:-1], ring[1:]], axis=1),
            colors=(120, 180, 255),
            thickness=1.5,
            thickness_units="screen",
        )
        # Trails: chunks with their own anchors under /world/inertial; finished chunks are static and toggled
        # visible, the unfinished head is resent each frame.
        self.chunks = {}
        for which, chunks, color, width in (
            ("capsule", fr.capsule_trail, (255, 150, 60), 3.0),
            ("station", fr.station_trail, (220, 220, 90), 2.0),
        ):
            hs = []
            for k, c in enumerate(chunks):
                hs.append(
                    sc.add_line_segments(
                        f"/world/inertial/{which}_trail/c{k}",
                        points=c.points,
                        colors=color,
                        thickness=width,
                        thickness_units="screen",
                        position=tuple(c.anchor_km),
                        visible=False,
                    )
                )
            head = sc.add_line_segments(
                f"/world/inertial/{which}_trail/head",
                points=np.zeros((1, 2, 3), np.float32),
                colors=color,
                thickness=width,
                thickness_units="screen",
                visible=False,
            )
            self.chunks[which] = (chunks, hs, [False] * len(hs), head)
        self.annotations = Annotations(sc, fr, hud)
        self.event_labels, self.hud = self.annotations.events, self.annotations.hud
        self.legend = scene_legend(fr)
        self.view: Viewport | None = None  # the viewing client's camera and canvas (None: the mode's camera)
        self.canvas_px = NOMINAL_CANVAS_PX

    def _tether_colors(self, i: int) -> np.ndarray:
        """(M, 2, 3) uint8 colours to send for the attached links of frame i."""
        return np.repeat(self.tether_rgb[i][self.fr.link_attached[i], None, :], 2, axis=1)

    def _hud_text(self, i: int) -> str:
        return f"{readout_text(self.fr.state(i), self.scale)}\n{self.legend}"

    def set_mode(self, mode: str):
        if mode not in CAMERA_MODES:
            raise ValueError(mode)
        self.mode = mode
        self.view = None  # until the client reports the mode's camera
        self.annotations.forget()
        if self.i >= 0:
            self.show(self.i, force=True)

    def set_scale(self, scale: float):
        self.scale = float(scale)
        self.view = None
        if self.i >= 0:
            self.show(self.i, force=True)

    def viewport(self) -> Viewport:
        """The camera and canvas the labels are laid out for."""
        return self.view or mode_view(self.fr, self.mode, self.scale, self.canvas_px)

    def set_view(self, view: Viewport):
        """Lay the labels out again for a client's camera and canvas."""
        if (view.width, view.height) != self.canvas_px:
            self.annotations.forget()  # a new canvas: lay out afresh
        self.view, self.canvas_px = view, (view.width, view.height)
        if self.i >= 0:
            with self.host.atomic():
                self._annotate(self.i)

    def _annotate(self, i: int):
        self.annotations.update(
            i, self.mode, self.scale, self.viewport(), self._hud_text(i) if self.hud is not None else None
        )

    def show(self, i: int, force: bool = False):
        fr = self.fr
        i = int(np.clip(i, 0, fr.n - 1))
        if i == self.i and not force:
            return
        wxyz, pos = fr.world_transform(i, self.mode)
        tether = fr.tether_segments(i, self.scale)
        masses = fr.tether_masses(i, self.scale)
        st = fr.station_local(i, self.scale)
        with self.host.atomic():
            self.world.wxyz = wxyz
            self.world.position = pos
            self.earth.position = fr.earth_local(i)
            self.earth.wxyz = fr.earth_wxyz[i]
            self.inertial.position = -fr.origin_km[i]
            self.atmosphere.wxyz = fr.orbit_wxyz[i]
            if len(tether):  # after the last break there is no tether to draw
                self.tether.points = tether
                self.tether.colors = self._tether_colors(i)
                self.tether_masses.points = masses
            self.tether.visible = self.tether_masses.visible = len(tether) > 0
            if st is None:
                self.station.visible = False
            else:
                self.station.position = st
                self.station.visible = True
            for which, (chunks, hs, vis, head) in self.chunks.items():
                for k, v in enumerate(fr.trail_visible(chunks, i)):
                    if v != vis[k]:
                        hs[k].visible = v
                        vis[k] = v
                anchor, segs = fr.trail_head(which, i, chunks)
                if len(segs):
                    head.position = anchor
                    head.points = segs
                    head.visible = True
                else:
                    head.visible = False
            self._annotate(i)
        self.i = i
