"""CZML export of a run for CesiumJS, built with czml3's models: ``write_czml(result, path)``.

Positions are Earth-fixed (CZML ``referenceFrame`` FIXED, metres, cartesian): each sample's inertial position
turned about z by −earth_angle, the run's own Earth rotation angle, so the track lies over the ground the run
flew over on Cesium's globe. Times are seconds since the scenario's epoch (UTC). The packets:

- ``document``: the scenario's name and the clock over the run (epoch + first to last t, ×60 real time).
- ``capsule``: sampled position (it is also node 0 of the tether), an orange point and its path so far.
- ``station``: the samples where its position is known (availability accordingly), a point and its path.
- ``node_1`` … ``node_N``: the tether's lumped masses, sampled while the link inside them hangs from the
  capsule (during the swing node N is the station's end of the tether).
- ``link_1`` … ``link_N``: a straight polyline whose positions are ``references`` to its two end nodes'
  positions, coloured on the viewer's temperature scale (``tether_viz.graphics.palette``) from its hottest point's
  temperature, sampled at each written time; its availability, and its outer node's, ends at its break.

At most about ``max_samples`` samples are written, evenly spaced from the first to the last, plus the samples
either side of every event (release, tether breaks, peak heating) and each link's last attached sample.
"""

from __future__ import annotations

from datetime import timedelta
from html import escape
from pathlib import Path

import numpy as np
from czml3 import Document, Packet
from czml3.enums import ArcTypes, ClockRanges, ClockSteps, InterpolationAlgorithms, ReferenceFrames
from czml3.properties import Clock, Color, Point, Polyline, PolylineMaterial, Position, PositionList, SolidColorMaterial
from czml3.properties import Path as TrailPath
from czml3.types import TimeInterval, TimeIntervalCollection

from tether_viz.graphics.palette import legend, temperature_rgb
from tether_viz.record.whole_file import replacing

MAX_SAMPLES = 2000
CLOCK_MULTIPLIER = 60.0
"""Simulated seconds per real second when the document opens."""
POSITION_DECIMALS = 4
"""Positions are written rounded to 0.1 mm."""
CAPSULE_RGB, CAPSULE_TRAIL_RGB = (255, 90, 0), (255, 150, 60)  # as the viser viewer draws them
STATION_RGB, STATION_TRAIL_RGB = (200, 200, 60), (220, 220, 90)
MASS_RGB = (255, 255, 255)


def earth_fixed(r, earth_angle) -> np.ndarray:
    """Inertial positions (n, …, 3) (m) -> Earth-fixed (n, …, 3) (m), turned about z by −earth_angle (n,) (rad)."""
    r = np.asarray(r, float)
    a = np.asarray(earth_angle, float).reshape((-1,) + (1,) * (r.ndim - 2))
    c, s = np.cos(a), np.sin(a)
    x, y = r[..., 0], r[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y, r[..., 2]], axis=-1)


def sample_indices(t, event_times, max_samples: int = MAX_SAMPLES, keep=()) -> np.ndarray:
    """Sorted indices of the samples to write: ``max_samples`` evenly spaced over t (s) with the first and the
    last, the samples either side of each event time (s), and the indices ``keep``."""
    t = np.asarray(t, float)
    n = len(t)
    even = np.linspace(0, n - 1, min(n, max_samples)).round().astype(int)
    after = np.searchsorted(t, np.asarray(event_times, float))
    idx = np.concatenate([even, after - 1, after, np.asarray(keep, int)])
    return np.unique(np.clip(idx, 0, n - 1))


def attached_links(nodes_r, link_broken) -> np.ndarray:
    """(n, N) bool: the link still hangs from the capsule (unbroken, both ends known, and so are those inside it)."""
    finite = np.all(np.isfinite(nodes_r), axis=2)
    ok = finite[:, :-1] & finite[:, 1:] & ~np.asarray(link_broken, bool)
    return np.logical_and.accumulate(ok, axis=1)


def _runs(mask) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in a 1-D mask."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(int)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def _sampled_position(epoch, t, xyz) -> Position:
    """A FIXED-frame sampled position: t (k,) s since epoch, xyz (k, 3) m."""
    values = np.column_stack([t, np.round(xyz, POSITION_DECIMALS)]).ravel().tolist()
    return Position(
        epoch=epoch,
        referenceFrame=ReferenceFrames.FIXED,
        cartesian=values,
        interpolationAlgorithm=InterpolationAlgorithms.LAGRANGE,
        interpolationDegree=5,
    )


def _solid(rgb) -> PolylineMaterial:
    return PolylineMaterial(solidColor=SolidColorMaterial(color=Color(rgba=[*map(int, rgb), 255])))


def czml_document(result, max_samples: int = MAX_SAMPLES) -> Document:
    """The run as a czml3 Document (packets as in the module docstring), at most about max_samples samples."""
    sc = result.scenario
    epoch = sc.epoch
    t_all = np.asarray(result.t, float)
    nodes_all = np.asarray(result.nodes_r, float)
    attached_all = attached_links(nodes_all, result.link_broken)
    n_links = attached_all.shape[1]
    breaks = [e.t for e in result.events if e.kind in ("tether_break", "tether_cut")]
    last_attached = [np.flatnonzero(link)[-1] for link in attached_all.T if link.any()]
    idx = sample_indices(t_all, [e.t for e in result.events], max_samples, keep=last_attached)

    t = t_all[idx]
    ang = np.asarray(result.earth_angle, float)[idx]
    nodes = earth_fixed(nodes_all[idx], ang)
    station = earth_fixed(np.asarray(result.station_r, float)[idx], ang)
    attached = attached_all[idx]
    colours = temperature_rgb(
        np.asarray(result.tether_temperature, float)[idx],
        float(sc.tether_initial_temperature),
        float(sc.material.max_temperature_K),
    )

    def at(seconds):
        return epoch + timedelta(seconds=float(seconds))

    def interval(start, end):
        return TimeInterval(start=at(start), end=at(end))

    def end_of(last):
        """The end (s) of a run of attached samples ending at kept sample ``last``: the tether break between it
        and the next sample, or the sample itself."""
        if last + 1 < len(t):
            inside = [b for b in breaks if t[last] < b <= t[last + 1]]
            if inside:
                return max(inside)
        return t[last]

    duration = float(t[-1] - t[0])
    scale = legend(float(sc.tether_initial_temperature), float(sc.material.max_temperature_K))
    packets = [
        Packet(
            id="document",
            name=str(sc.name),
            version="1.0",
            description=f"<p>{escape(sc.description or sc.name)}</p><p>{escape(scale)}</p>",
            clock=Clock(
                interval=interval(t[0], t[-1]),
                currentTime=at(t[0]),
                multiplier=CLOCK_MULTIPLIER,
                range=ClockRanges.LOOP_STOP,
                step=ClockSteps.SYSTEM_CLOCK_MULTIPLIER,
            ),
        )
    ]
    packets.append(
        Packet(
            id="capsule",
            name="capsule",
            availability=interval(t[0], t[-1]),
            position=_sampled_position(epoch, t, nodes[:, 0]),
            point=Point(pixelSize=9, color=Color(rgba=[*CAPSULE_RGB, 255])),
            path=TrailPath(leadTime=0, trailTime=duration, width=2, resolution=10, material=_solid(CAPSULE_TRAIL_RGB)),
        )
    )
    known = np.all(np.isfinite(station), axis=1)
    if known.any():
        packets.append(
            Packet(
                id="station",
                name="station",
                availability=TimeIntervalCollection(values=[interval(t[a], t[b]) for a, b in _runs(known)]),
                position=_sampled_position(epoch, t[known], station[known]),
                point=Point(pixelSize=7, color=Color(rgba=[*STATION_RGB, 255])),
                path=TrailPath(
                    leadTime=0, trailTime=duration, width=1.5, resolution=10, material=_solid(STATION_TRAIL_RGB)
                ),
            )
        )
    for k in range(n_links):
        on = attached[:, k]
        if not on.any():
            continue
        first, last = np.flatnonzero(on)[[0, -1]]
        available = interval(t[first], end_of(last))
        packets.append(
            Packet(
                id=f"node_{k + 1}",
                name=f"tether mass {k + 1}",
                availability=available,
                position=_sampled_position(epoch, t[on], nodes[on, k + 1]),
                point=Point(pixelSize=3, color=Color(rgba=[*MASS_RGB, 255])),
            )
        )
        rgba = [v for ti, c in zip(t[on], colours[on, k]) for v in (float(ti), *map(int, c), 255)]
        inner = "capsule" if k == 0 else f"node_{k}"
        packets.append(
            Packet(
                id=f"link_{k + 1}",
                name=f"tether link {k + 1}",
                availability=available,
                polyline=Polyline(
                    positions=PositionList(references=[f"{inner}#position", f"node_{k + 1}#position"]),
                    arcType=ArcTypes.NONE,
                    width=2,
                    material=PolylineMaterial(solidColor=SolidColorMaterial(color=Color(epoch=epoch, rgba=rgba))),
                ),
            )
        )
    return Document(packets=packets)


def write_czml(result, path, max_samples: int = MAX_SAMPLES) -> Path:
    """Write the run's CZML document (see the module docstring) to path (compact JSON); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = czml_document(result, max_samples).model_dump_json(exclude_none=True, indent=None)  # as Document.save
    with replacing(path) as f:  # whole or not at all
        f.write(text.encode("utf-8"))
    return path
