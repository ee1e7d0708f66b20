"""Figures of a dispersion: output histograms, the landing footprint on a map, input sensitivity.

Longitudes are drawn unwrapped about the circular mean of everything on their axis, ticks labelled as E/W
degrees, so a cloud across ±180° stays together.
"""

import math

import numpy as np

from tether_viz.graphics import globe
from tether_viz.graphics.labels import label, latitude_text, longitude_text, plain, quantity, scaled
from tether_viz.studies.plots import pyplot, longitude_axis
from tether_viz.studies.stats import circular_mean_deg, is_longitude, sigma_ellipse, unwrap_deg

POPULATIONS = (("", "tethered", "o", "C0"), ("untethered_", "untethered twin", "x", "C1"))
"""(column prefix, name, marker, colour) of the samples and of their untethered twins."""
COAST_COLOUR = "#7a5a2e"
"""The coastlines on the footprint map (drawn without antialiasing, so their pixels have exactly this colour)."""
PERCENTILES = ((5, ":"), (50, "--"), (95, "-."))
"""Percentiles of the end longitude marked on the map, with their line styles."""
MAP_MARGIN_DEG = 1.0
"""Least margin (deg) around the landing points and their ellipses on the map."""
SENSITIVITY_WIDTH_IN = 10.5
"""Width (in) of sensitivity.png: 1155 px at DPI, readable at page width."""
FONT_PT = 9
"""The smallest font size (pt) of the footprint and sensitivity figures."""


def figure_set(name: str, rows, sensitivity, inputs, outputs, twins: bool) -> dict:
    """The figures {file name: Figure} of a dispersion ``name`` from its rows (``untethered_`` columns with
    ``twins``) and its ``sensitivity`` ranks (``stats.sensitivity``): histograms.png (each of the
    ``outputs``), footprint.png (``footprint_figure``) and sensitivity.png (``sensitivity_figure``)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    populations = POPULATIONS if twins else POPULATIONS[:1]
    fig = histogram_figure(ok, outputs, populations)
    fig.suptitle(f"{plain(name)}: {len(ok)} of {len(rows)} samples ok")
    fig.tight_layout()
    return {
        "histograms.png": fig,
        "footprint.png": footprint_figure(ok, populations),
        "sensitivity.png": sensitivity_figure(sensitivity, inputs, outputs, twins),
    }


def histogram_figure(ok, outputs, populations):
    """One histogram per output over the ok rows, one series per population."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(14, 7))
    for ax, key in zip(axes.flat, outputs):
        cols = [np.array([r[p + key] for r in ok if r.get(p + key) is not None], float) for p, *_ in populations]
        if is_longitude(key):
            both = np.concatenate(cols)
            ref = circular_mean_deg(both) if len(both) else 0.0
            cols = [unwrap_deg(x, ref) for x in cols]
            longitude_axis(ax.xaxis)
        for x, (_, what, _, colour), alpha in zip(cols, populations, (0.7, 0.5)):
            if len(x):
                ax.hist(scaled(key, x), bins=min(30, max(5, len(x) // 5)), alpha=alpha, color=colour, label=what)
        ax.set_xlabel(label(key))
        ax.set_ylabel("samples")
        ax.grid(alpha=0.3)
        if len(populations) > 1 and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    return fig


def landing_points(ok, prefix: str) -> np.ndarray:
    """(n, 2) end longitudes and latitudes (deg, wrapped) of the rows with a landing point."""
    pts = [
        (r[prefix + "end_longitude_deg"], r[prefix + "end_latitude_deg"])
        for r in ok
        if r.get(prefix + "end_longitude_deg") is not None and r.get(prefix + "end_latitude_deg") is not None
    ]
    return np.array(pts, float).reshape(-1, 2)


def coastline_segments(ref_deg: float, extent) -> list:
    """The coastlines (lon, lat) deg with longitudes unwrapped about ref_deg, split where they jump a turn,
    keeping the pieces that reach into extent (lon0, lon1, lat0, lat1)."""
    lon0, lon1, lat0, lat1 = extent
    out = []
    for line in globe.coastlines_lonlat():
        lon = unwrap_deg(line[:, 0], ref_deg)
        cuts = np.flatnonzero(np.abs(np.diff(lon)) > 180.0) + 1
        for x, y in zip(np.split(lon, cuts), np.split(line[:, 1], cuts)):
            if len(x) > 1 and x.max() >= lon0 and x.min() <= lon1 and y.max() >= lat0 and y.min() <= lat1:
                out.append(np.column_stack([x, y]))
    return out


def stacked_labels(ax, marks) -> list:
    """Label vertical marks [(x, text, colour)] at the top of ax, each in the highest row where its box meets
    no other label's, so that coinciding marks stay readable. Call once the axes' layout is final."""
    renderer = ax.figure.canvas.get_renderer()
    placed, texts = [], []
    for x, text, colour in sorted(marks, key=lambda m: m[0]):
        t = ax.text(
            x,
            0.98,
            text,
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="top",
            color=colour,
            fontsize=FONT_PT,
            zorder=5,
            bbox=dict(boxstyle="round,pad=0.2", fc="white", ec=colour, alpha=0.9),
        )
        box = t.get_window_extent(renderer).expanded(1.05, 1.4)
        row = 0
        while any(box.overlaps(b) for b in placed):
            row += 1
            t.set_y(0.98 - row * 1.5 * box.height / 1.4 / ax.bbox.height)
            box = t.get_window_extent(renderer).expanded(1.05, 1.4)
        placed.append(box)
        texts.append(t)
    return texts


def footprint_figure(ok, populations):
    """The landing points of each population on a longitude-latitude map with coastlines, their 1- and
    2-sigma ellipses and the 5th, 50th and 95th percentiles of their end longitudes; beside it, downrange
    against peak heat flux."""
    plt = pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 5.5), gridspec_kw={"width_ratios": [1.7, 1]})
    clouds = {p: landing_points(ok, p) for p, *_ in populations}
    every = np.concatenate(list(clouds.values()))
    ref = circular_mean_deg(every[:, 0]) if len(every) else 0.0
    lons, lats = ([], [every[:, 1]]) if len(every) else ([np.array([ref])], [np.zeros(1)])
    marks = []
    for prefix, what, marker, colour in populations:
        pts = clouds[prefix]
        if len(pts):
            lon = unwrap_deg(pts[:, 0], ref)
            ax.scatter(lon, pts[:, 1], marker=marker, color=colour, alpha=0.7, s=18, label=what, zorder=3)
            lons.append(lon)
            for k, ls in ((1, "-"), (2, "--")) if len(pts) >= 3 else ():
                e_lon, e_lat = sigma_ellipse(lon, pts[:, 1], k)
                e_lon = unwrap_deg(e_lon, ref)
                ax.plot(e_lon, e_lat, ls=ls, color=colour, lw=1.2, zorder=4)
                lons.append(e_lon)
                lats.append(e_lat)
            for (p, ls), x in zip(PERCENTILES, np.percentile(lon, [p for p, _ in PERCENTILES])):
                ax.axvline(x, ls=ls, color=colour, lw=1.0, zorder=2)
                marks.append((x, f"{what.split()[0]} p{p:02d} {longitude_text(round(float(x), 2))}", colour))
        flown = [r for r in ok if r.get(prefix + "downrange_km") is not None]
        ax2.scatter(
            [r[prefix + "downrange_km"] for r in flown],
            [scaled("peak_heat_flux_W_m2", r[prefix + "peak_heat_flux_W_m2"]) for r in flown],
            marker=marker,
            color=colour,
            alpha=0.7,
            label=what,
        )
    extent = _map_extent(np.concatenate(lons), np.concatenate(lats))
    ax.add_collection(_coast_collection(coastline_segments(ref, extent)))
    ax.set_facecolor("#eef4fa")
    longitude_axis(ax.xaxis)
    ax.yaxis.set_major_formatter(plt.FuncFormatter(lambda y, pos: latitude_text(y)))
    ax.set_xlabel(f"{quantity('end_longitude_deg')[0]}, Earth-fixed")
    ax.set_ylabel(quantity("end_latitude_deg")[0])
    ax.set_title(
        "landing footprint: points, 1σ (solid) and 2σ (dashed) ellipses,\n"
        "5th, 50th, 95th percentiles of longitude (dotted, dashed, dash-dot)",
        fontsize=FONT_PT + 1,
    )
    ax2.set_xlabel(label("downrange_km"))
    ax2.set_ylabel(label("peak_heat_flux_W_m2"))
    for a in (ax, ax2):
        a.grid(alpha=0.3)
        a.tick_params(labelsize=FONT_PT)
        a.xaxis.label.set_size(FONT_PT + 1)
        a.yaxis.label.set_size(FONT_PT + 1)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=FONT_PT, loc="lower right")
    fig.tight_layout()
    _fit_map(ax, extent)
    fig.tight_layout()
    fig.canvas.draw()
    stacked_labels(ax, marks)
    return fig


def _fit_map(ax, extent):
    """Set ax's limits to extent (lon0, lon1, lat0, lat1), widened in one direction to fill the axes at the
    local scale (a degree of longitude drawn cos(latitude) times as long as a degree of latitude)."""
    lon0, lon1, lat0, lat1 = extent
    c = max(math.cos(math.radians((lat0 + lat1) / 2)), 0.05)
    box = ax.get_position()
    grow = (
        box.width
        * ax.figure.get_figwidth()
        / (box.height * ax.figure.get_figheight())
        / ((lon1 - lon0) * c / (lat1 - lat0))
    )
    if grow > 1:
        mid, half = (lon0 + lon1) / 2, (lon1 - lon0) * grow / 2
        lon0, lon1 = mid - half, mid + half
    else:
        mid, half = (lat0 + lat1) / 2, (lat1 - lat0) / grow / 2
        lat0, lat1 = max(mid - half, -90.0), min(mid + half, 90.0)
    ax.set_xlim(lon0, lon1)
    ax.set_ylim(lat0, lat1)
    ax.set_aspect(1.0 / c, adjustable="box")


def _map_extent(lon, lat) -> tuple:
    """(lon0, lon1, lat0, lat1) deg around the points and ellipses drawn, with a margin."""
    pad_x = max(0.15 * np.ptp(lon), MAP_MARGIN_DEG)
    pad_y = max(0.15 * np.ptp(lat), MAP_MARGIN_DEG)
    return (lon.min() - pad_x, lon.max() + pad_x, max(lat.min() - pad_y, -90.0), min(lat.max() + pad_y, 90.0))


def _coast_collection(segments):
    from matplotlib.collections import LineCollection

    return LineCollection(segments, colors=COAST_COLOUR, linewidths=1.5, antialiaseds=False, zorder=1)


def sensitivity_figure(sensitivity, inputs, outputs, twins: bool):
    """Spearman ρ of each input with each output, one horizontal bar chart per output in two columns (the
    untethered twins' beside the tethered samples' with twins); SENSITIVITY_WIDTH_IN wide."""
    plt = pyplot()
    keys = list(inputs)
    ncols = 2
    nrows = math.ceil(len(outputs) / ncols)
    height = nrows * (0.24 * len(keys) * (1.6 if twins else 1.0) + 1.1) + 0.6
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(SENSITIVITY_WIDTH_IN, height), sharex=True, sharey=True, squeeze=False
    )
    by = {(d["output"], d["input"]): d["spearman_rho"] for d in sensitivity}
    series = (("", "tethered", "C0"), ("untethered_", "untethered twin", "C1")) if twins else (("", "tethered", "C0"),)
    width = 0.8 / len(series)
    y = np.arange(len(keys))
    for ax, o in zip(axes.flat, outputs):
        for j, (prefix, what, colour) in enumerate(series):
            rho = np.nan_to_num(np.array([by.get((prefix + o, k), np.nan) for k in keys], float))
            ax.barh(y + (j - (len(series) - 1) / 2) * width, rho, height=width, color=colour, label=what)
        ax.set_yticks(y, [label(k) for k in keys])
        ax.set_xlim(-1, 1)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_title(label(o), fontsize=FONT_PT + 1)
        ax.grid(alpha=0.3, axis="x")
        ax.tick_params(labelsize=FONT_PT)
    axes[0, 0].invert_yaxis()
    for ax in axes[-1]:
        ax.set_xlabel("Spearman ρ", fontsize=FONT_PT)
    for ax in axes.flat[len(outputs) :]:
        ax.set_visible(False)
        axes[-2, ax.get_subplotspec().colspan.start].xaxis.set_tick_params(labelbottom=True)
    if twins:
        fig.legend(
            *axes[0, 0].get_legend_handles_labels(), loc="upper center", ncols=2, fontsize=FONT_PT, frameon=False
        )
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / height) if twins else None)
    return fig
