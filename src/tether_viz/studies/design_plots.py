"""The design search's figure: every trial in the plane of its first two objectives, coloured by material, the
designs that keep a tether on at peak heating filled, the feasible non-dominated front joined."""

from tether_viz.graphics.labels import label, plain, quantity
from tether_viz.studies.plots import pyplot

MARKERS = "osD^vP*Xh<>"
"""One marker a material, in the order of the design's material choices."""
WIDTH_IN, HEIGHT_IN = 9.0, 5.6
"""front.png's size (in): 990 x 616 px at plots.DPI."""


def front_figure(design, rows: list, front: list):
    """front.png: objective 1 (x) against objective 2 (y) of every finished trial; colour and marker by material
    (the ``tether.material`` variable, or the base's), filled where a tether is on at peak heating, hollow where
    not, crossed where a constraint fails; the front as a line through its designs."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(WIDTH_IN, HEIGHT_IN))
    (mx, _), (my, _) = design.objectives[0], design.objectives[min(1, len(design.objectives) - 1)]
    material_var = next((v for v in design.variables if v.key == "tether.material"), None)
    materials = list(material_var.choices) if material_var else [design.base.material.name]
    fx, fy = quantity(mx)[2], quantity(my)[2]
    ok = [
        {**r, mx: r[mx] * fx, my: r[my] * fy}
        for r in rows
        if r.get("status") == "ok" and r.get(mx) is not None and r.get(my) is not None
    ]
    on_front = {r["trial"] for r in front}
    front = [r for r in ok if r["trial"] in on_front]
    for k, name in enumerate(materials):
        colour, marker = f"C{k % 10}", MARKERS[k % len(MARKERS)]
        mine = [r for r in ok if r.get("tether.material", materials[0]) == name]
        for survives, face in ((True, colour), (False, "none")):
            pts = [r for r in mine if bool(r.get("attached_at_peak_heating")) == survives and r.get("feasible")]
            if pts:
                ax.scatter(
                    [r[mx] for r in pts],
                    [r[my] for r in pts],
                    s=46,
                    marker=marker,
                    facecolors=face,
                    edgecolors=colour,
                    linewidths=1.3,
                    label=f"{name}, {'tether on at peak heating' if survives else 'tether gone by then'}",
                )
        bad = [r for r in mine if not r.get("feasible")]
        if bad:
            ax.scatter(
                [r[mx] for r in bad],
                [r[my] for r in bad],
                s=30,
                marker="x",
                color=colour,
                alpha=0.6,
                label=f"{name}, a constraint fails",
            )
    if front:
        front.sort(key=lambda r: r[mx])
        ax.plot(
            [r[mx] for r in front],
            [r[my] for r in front],
            "-",
            color="0.3",
            lw=1.0,
            zorder=0,
            label=f"non-dominated front ({len(front)} designs)",
        )
    ax.set_xlabel(label(mx))
    ax.set_ylabel(label(my))
    ax.grid(True, alpha=0.3)
    if mx.endswith("_kg"):
        ax.set_xscale("log")
    if ax.get_legend_handles_labels()[0]:  # no finished trial: an empty plane, no legend
        ax.legend(fontsize=8, loc="best")
    ax.set_title(f"{plain(design.name)}: {len(ok)} trials ({design.sampler})")
    fig.tight_layout()
    return fig
