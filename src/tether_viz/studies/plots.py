"""Figures of studies (matplotlib, imported lazily; files only, nothing shown on screen); a dispersion's
are drawn by ``dispersion_plots``.

Each ``*_figure_set`` draws from table rows and returns {file name: Figure}; ``save`` writes them. Axes,
legends and titles carry the human names of ``labels``.
"""

from pathlib import Path

import numpy as np

from tether_viz.graphics.labels import label, longitude_text, scaled, value_text


def longitude_axis(axis):
    """Label the ticks of a matplotlib axis showing unwrapped longitudes (deg) as wrapped E/W degrees."""
    from matplotlib.ticker import FuncFormatter

    axis.set_major_formatter(FuncFormatter(lambda x, pos: longitude_text(x)))


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


DPI = 110
"""Resolution (dots per inch) of the saved figures."""


def save(figures: dict, out_dir: Path):
    """Write figures {file name: Figure} into out_dir (PNG, DPI) and close them. A figure that cannot be written
    (a full disk) is removed and raised as an OSError naming it."""
    plt = pyplot()
    for name, fig in figures.items():
        path = Path(out_dir) / name
        try:
            fig.savefig(path, dpi=DPI)
        except OSError as err:
            path.unlink(missing_ok=True)
            raise OSError(err.errno, err.strerror, str(path)) from None
        finally:
            plt.close(fig)


def _varying(swept: list, rows) -> list:
    """The swept keys that take more than one value in rows (all of them if none does)."""
    return [k for k in swept if len({r.get(k) for r in rows}) > 1] or list(swept)


def _series(rows, keys: list) -> dict:
    """Rows grouped by their values of keys: {(value, ...): [row, ...]} in first-seen order."""
    out = {}
    for row in rows:
        out.setdefault(tuple(row.get(k) for k in keys), []).append(row)
    return out


def _series_text(keys: list, values: tuple) -> str:
    return ", ".join(value_text(k, v) for k, v in zip(keys, values))


def study_figure_set(swept: list, rows, curves) -> dict:
    """The figures {file name: Figure} of a study over the keys swept, from its rows and, for each row,
    the reentry curves (``batch.CURVES``) of its tethered run and of its untethered twin (a pair).

    Curves against the first swept key that varies (the tether length if it does), one line per
    combination of the other varying keys."""
    plt = pyplot()
    length_key = "tether.length_km"
    pairs = [(r, c) for r, c in zip(rows, curves) if r["status"] == "ok"]
    ok = [r for r, _ in pairs]
    varying = _varying(swept, rows)
    figures = {}

    def case_text(row):
        return _series_text(varying, tuple(row[k] for k in varying))

    # Figs. 6 and 7: heat flux and surface temperature against time, one panel per value of the first
    # varying key, the other keys at their first values
    panels = [(r, c) for r, c in pairs if all(r.get(k) == ok[0].get(k) for k in varying[1:])]
    for quantity_key, fname in (
        ("heat_flux", "fig6_heat_flux.png"),
        ("surface_temperature", "fig7_surface_temperature.png"),
    ):
        n = max(1, len(panels))
        cols = min(n, 2)
        fig, axes = plt.subplots(
            (n + cols - 1) // cols, cols, figsize=(6 * cols, 3.2 * ((n + cols - 1) // cols)), squeeze=False
        )
        for ax, (row, (tethered, bare)) in zip(axes.flat, panels):
            for series, style, name in ((bare, "--", "untethered"), (tethered, "-", "tethered")):
                if series is not None:
                    m = series["altitude"] <= 130e3  # the paper plots from about 130 km down
                    ax.plot(series["t"][m], scaled(quantity_key, series[quantity_key][m]), style, label=name)
            ax.set_title(case_text(row), fontsize=9)
            ax.set_xlabel(label("t"))
            ax.set_ylabel(label(quantity_key))
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        for ax in list(axes.flat)[len(panels) :]:
            ax.set_visible(False)
        fig.tight_layout()
        figures[fname] = fig

    x_key = length_key if length_key in varying else varying[0]
    series_keys = [k for k in varying if k != x_key]
    groups = _series(ok, series_keys)

    def lines(ax, ykey, logy=False):
        for values, grp in groups.items():
            grp = sorted(grp, key=lambda r: r[x_key])
            x = [scaled(x_key, r[x_key]) for r in grp]
            y = [np.nan if r.get(ykey) is None else scaled(ykey, r[ykey]) for r in grp]
            ax.plot(x, y, "o-", label=_series_text(series_keys, values) if series_keys else None)
        ax.set_xlabel(label(x_key))
        ax.set_ylabel(label(ykey))
        if logy:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        if series_keys:
            ax.legend(fontsize=8 if len(groups) <= 4 else 6)

    for fname, keys in (
        ("fig8_reduction.png", ("heat_flux_decrease_pct", "surface_temperature_decrease_pct")),
        ("fig9_equivalents.png", ("equivalent_mass_decrease_pct", "equivalent_diameter_increase_pct")),
    ):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, k in zip(axes, keys):
            lines(ax, k)
        fig.tight_layout()
        figures[fname] = fig

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    lines(axes[0], "beta_equiv_kg_m2")
    if ok and ok[0].get("untethered_beta_equiv_kg_m2") is not None:
        axes[0].axhline(
            scaled("beta_equiv_kg_m2", ok[0]["untethered_beta_equiv_kg_m2"]),
            color="k",
            ls="--",
            lw=1,
            label="untethered",
        )
        axes[0].legend(fontsize=8)
    lines(axes[1], "min_tether_safety_factor", logy=True)
    axes[1].axhline(1.0, color="r", lw=1)
    axes[1].text(axes[1].get_xlim()[0], 1.05, " breaks below this line", color="r", fontsize=8, va="bottom")
    fig.tight_layout()
    figures["fig10_beta_and_safety.png"] = fig

    # Fig. 5 style: speed against altitude for every case and its twin
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for row, (tethered, bare) in pairs:
        (line,) = ax.plot(
            scaled("speed", tethered["speed"]),
            scaled("altitude", tethered["altitude"]),
            "-",
            label=f"tethered, {case_text(row)}",
        )
        ax.plot(
            scaled("speed", bare["speed"]), scaled("altitude", bare["altitude"]), "--", color=line.get_color(), lw=1
        )
    ax.set_xlabel(label("speed"))
    ax.set_ylabel(label("altitude"))
    ax.set_title("speed against altitude (dashed: untethered twin)", fontsize=9)
    ax.grid(alpha=0.3)
    if len(ok) <= 6:
        ax.legend(fontsize=7)
    fig.tight_layout()
    figures["speed_altitude.png"] = fig
    return figures


def survival_figure_set(swept: list, rows) -> dict:
    """The survival figures {file name: Figure} of a study with unbreakable twins, one panel per tether
    material, against the first varying swept key (the tether length if it varies), one line per
    combination of the other varying keys:

    - survival_required_strength.png: the tensile strength the unbreakable tether needs (log scale) with the
      material's strength, and the temperature limit it needs with the material's;
    - survival_break_altitude.png: the capsule's altitude at the first and the last break, with the
      altitude of the untethered twin's peak heat flux.
    """
    plt = pyplot()
    ok = [r for r in rows if r["status"] == "ok"]
    varying = [k for k in _varying(swept, rows) if k != "tether.material"] or ["tether.length_km"]
    x_key = "tether.length_km" if "tether.length_km" in varying else varying[0]
    series_keys = [k for k in varying if k != x_key]
    materials = _series(ok, ["tether_material"])
    n = max(1, len(materials))

    def x_of(grp):
        return [scaled(x_key, r[x_key]) for r in grp]

    def y_of(grp, key):
        return [np.nan if r.get(key) is None else scaled(key, r[key]) for r in grp]

    def each_series(grp):
        for values, line_rows in _series(grp, series_keys).items():
            text = _series_text(series_keys, values) if series_keys else None
            yield text, sorted(line_rows, key=lambda r: r[x_key])

    figures = {}
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 7.0), squeeze=False, sharey="row")
    for col, ((name,), grp) in enumerate(materials.items()):
        top, bottom = axes[0, col], axes[1, col]
        for text, line_rows in each_series(grp):
            (line,) = top.plot(x_of(line_rows), y_of(line_rows, "required_strength_Pa"), "o-", label=text)
            bottom.plot(
                x_of(line_rows),
                y_of(line_rows, "required_temperature_limit_K"),
                "o-",
                color=line.get_color(),
                label=text,
            )
        strength = scaled("tether_tensile_strength_Pa", grp[0]["tether_tensile_strength_Pa"])
        limit = grp[0]["tether_max_temperature_K"]
        top.axhline(strength, color="k", ls="--", lw=1, label=f"{name} tensile strength ({strength:g} GPa)")
        bottom.axhline(limit, color="k", ls="--", lw=1, label=f"{name} temperature limit ({limit:g} K)")
        top.set_yscale("log")
        top.set_title(value_text("tether.material", name), fontsize=9)
        for ax, key in ((top, "required_strength_Pa"), (bottom, "required_temperature_limit_K")):
            ax.set_xlabel(label(x_key))
            ax.set_ylabel(label(key))
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    fig.suptitle("what the unbreakable tether needs to hold through the reentry", fontsize=10)
    fig.tight_layout()
    figures["survival_required_strength.png"] = fig

    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.0), squeeze=False, sharey="row")
    for col, ((name,), grp) in enumerate(materials.items()):
        ax = axes[0, col]
        for text, line_rows in each_series(grp):
            suffix = f", {text}" if text else ""
            (line,) = ax.plot(
                x_of(line_rows), y_of(line_rows, "first_break_altitude_km"), "o-", label=f"first break{suffix}"
            )
            ax.plot(
                x_of(line_rows),
                y_of(line_rows, "last_break_altitude_km"),
                "s--",
                mfc="none",
                color=line.get_color(),
                label=f"last break{suffix}",
            )
        twin_rows = sorted(grp, key=lambda r: r[x_key])
        ax.plot(
            x_of(twin_rows),
            y_of(twin_rows, "untethered_peak_heat_flux_altitude_km"),
            ":",
            color="0.4",
            label="untethered peak heat flux",
        )
        ax.set_title(value_text("tether.material", name), fontsize=9)
        ax.set_xlabel(label(x_key))
        ax.set_ylabel(label("altitude"))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle("capsule altitude when the tether breaks", fontsize=10)
    fig.tight_layout()
    figures["survival_break_altitude.png"] = fig
    return figures
