"""Figures of a study (matplotlib, imported lazily; files only, nothing shown on screen)."""

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _groups(rows, key):
    out = {}
    for row in rows:
        out.setdefault(row.get(key), []).append(row)
    return out


def study_figures(study, rows, out_dir: Path):
    """Write the paper's Figs. 6–10 analogues (when length and diameter are swept) and generic ones."""
    plt = _plt()
    out_dir = Path(out_dir)
    swept = list(study.sweep)
    length_key, diam_key = "tether.length_km", "tether.diameter_mm"
    ok = [r for r in rows if r["status"] == "ok"]

    # Figs. 6 and 7: heat flux and surface temperature against time, one panel per case (first diameter)
    first_d = ok[0].get(diam_key) if ok else None
    panel_rows = [r for r in ok if r.get(diam_key) == first_d] if diam_key in swept else ok
    for quantity, label, scale, fname in (("heat_flux", "heat flux (MW/m²)", 1e-6, "fig6_heat_flux.png"),
                                          ("surface_temperature", "surface temperature (K)", 1.0,
                                           "fig7_surface_temperature.png")):
        n = max(1, len(panel_rows))
        cols = min(n, 2)
        fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(6 * cols, 3.2 * ((n + cols - 1) // cols)),
                                 squeeze=False)
        for ax, row in zip(axes.flat, panel_rows):
            tethered, bare = row["_curves"]
            for curves, style, name in ((bare, "--", "untethered"), (tethered, "-", "tethered")):
                if curves is not None:
                    m = curves["altitude"] <= 130e3  # the paper plots from about 130 km down
                    ax.plot(curves["t"][m], curves[quantity][m] * scale, style, label=name)
            ax.set_title(", ".join(f"{k.split('.')[-1]} = {row[k]}" for k in swept), fontsize=9)
            ax.set_xlabel("time since release (s)")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        for ax in list(axes.flat)[len(panel_rows):]:
            ax.set_visible(False)
        fig.tight_layout()
        fig.savefig(out_dir / fname, dpi=110)
        plt.close(fig)

    x_key = length_key if length_key in swept else swept[0]
    series_key = diam_key if diam_key in swept and x_key != diam_key else None
    groups = _groups(ok, series_key) if series_key else {None: ok}

    def lines(ax, ykey, ylabel, logy=False):
        for value, grp in groups.items():
            grp = sorted(grp, key=lambda r: r[x_key])
            x = [r[x_key] for r in grp]
            y = [np.nan if r.get(ykey) is None else r[ykey] for r in grp]
            ax.plot(x, y, "o-", label=f"{series_key.split('.')[-1]} = {value}" if series_key else None)
        ax.set_xlabel(x_key)
        ax.set_ylabel(ylabel)
        if logy:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        if series_key:
            ax.legend(fontsize=8)

    for fname, panels in (
        ("fig8_reduction.png", (("heat_flux_decrease_pct", "decrease of peak heat flux (%)"),
                                ("surface_temperature_decrease_pct", "decrease of peak surface temperature (%)"))),
        ("fig9_equivalents.png", (("equivalent_mass_decrease_pct", "equivalent capsule mass decrease (%)"),
                                  ("equivalent_diameter_increase_pct", "equivalent capsule diameter increase (%)"))),
    ):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, (k, lab) in zip(axes, panels):
            lines(ax, k, lab)
        fig.tight_layout()
        fig.savefig(out_dir / fname, dpi=110)
        plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    lines(axes[0], "beta_equiv_kg_m2", "β_equiv (kg/m²)")
    if ok and ok[0].get("untethered_beta_equiv_kg_m2") is not None:
        axes[0].axhline(ok[0]["untethered_beta_equiv_kg_m2"], color="k", ls="--", lw=1, label="untethered")
        axes[0].legend(fontsize=8)
    lines(axes[1], "min_tether_safety_factor", "minimum tether safety factor", logy=True)
    axes[1].axhline(1.0, color="r", lw=1)
    axes[1].text(axes[1].get_xlim()[0], 1.05, " breaks below this line", color="r", fontsize=8, va="bottom")
    fig.tight_layout()
    fig.savefig(out_dir / "fig10_beta_and_safety.png", dpi=110)
    plt.close(fig)

    # Fig. 5 style: speed against altitude for every case and its twin
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for row in ok:
        tethered, bare = row["_curves"]
        label = ", ".join(f"{k.split('.')[-1]}={row[k]}" for k in swept)
        line, = ax.plot(tethered["speed"] / 1e3, tethered["altitude"] / 1e3, "-", label=f"tethered {label}")
        ax.plot(bare["speed"] / 1e3, bare["altitude"] / 1e3, "--", color=line.get_color(), lw=1)
    ax.set_xlabel("inertial speed (km/s)")
    ax.set_ylabel("altitude (km)")
    ax.set_title("speed against altitude (dashed: untethered twin)", fontsize=9)
    ax.grid(alpha=0.3)
    if len(ok) <= 6:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "speed_altitude.png", dpi=110)
    plt.close(fig)
