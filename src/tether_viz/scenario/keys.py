"""The scenario's keys: every key with its type, default, unit and allowed range (``SCHEMA``), the checks
of a value against them, the resource limits, and the reference tables that ``tether-viz keys`` prints.

``SCHEMA`` is the one place the defaults are written down (the README's scenario reference is generated
from it); ``scenario`` reads a document against it.
"""

import math
from dataclasses import dataclass
from typing import Any

from tether_viz import constants as c
from tether_viz.physics import conduction
from tether_viz.physics.conduction import TABLE1_EMISSIVITY, TABLE1_INITIAL_TEMPERATURE_K, Layer
from tether_viz.physics.elastic import DAMPING_RATIO
from tether_viz.physics.frames import SHAPES
from tether_viz.physics.materials import MATERIALS
from tether_viz.scenario.text import MAX_NAME_CHARS, MAX_TEXT_CHARS, text_problem

MATERIAL_KEYS = (
    "density_kg_m3",
    "tensile_strength_Pa",
    "youngs_modulus_Pa",
    "specific_heat_J_kgK",
    "emissivity",
    "max_temperature_K",
    "strength_retention",
)
"""The [tether] keys a material sets; any of them in the file overrides the material's value."""

# Resource limits: a scenario that would exceed them is refused before anything runs (README, "Limits").
MAX_SAMPLES = 1_000_000
"""Most samples a run may store: [run] max_time_s / [run] output_step_s (plus the release and the end)."""
MAX_STORED_VALUES = 300_000_000
"""Most numbers (float64, 2.4 GB) a run may store: samples times the numbers per sample, which grow with the
links, the drag points per link and the heat-shield nodes."""
MAX_HEAT_SHIELD_NODES = 5_000
"""Most nodes of the heat-shield conduction grid (Table 1 has 125); each costs work at every conduction step."""
MAX_LAYERS = 100
"""Most heat-shield layers."""
SHOWN_CHARS = 60
"""Most characters of a refused string an error message quotes (the rest is counted)."""


class ScenarioError(ValueError):
    """An invalid scenario: ``path`` is the file (or source name), ``key`` the dotted key at fault."""

    def __init__(self, path: str, key: str, message: str):
        self.path, self.key = path, key
        where = f"[{key.rsplit('.', 1)[0]}] {key.rsplit('.', 1)[1]}" if "." in key else key
        super().__init__(f"{path}: {where}: {message}" if key else f"{path}: {message}")


@dataclass(frozen=True)
class Key:
    """One scenario key: its type, default (``REQUIRED`` if none), bounds and a one-line help."""

    kind: type | tuple
    default: Any
    help: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False  # True: value must be > low (not >=)
    choices: tuple = ()
    multiline: bool = False  # a free string (no choices) of several lines (``text``'s rules), not one


REQUIRED = object()
DERIVED = object()  # default computed from other keys

SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key(str, DERIVED, "short name of the case (default: the file's stem)"),
        "description": Key(str, "", "free text", multiline=True),
        "epoch": Key(str, "2030-01-01T00:00:00Z", "UTC instant of t = 0 (ISO 8601), used for recordings' timestamps"),
    },
    "earth": {
        "mu_m3_s2": Key(float, c.EARTH_MU_M3_S2, "gravitational parameter μ (m³/s²)", 0, None, True),
        "radius_km": Key(float, c.EARTH_MEAN_RADIUS_KM, "spherical Earth radius (km)", 1000, 100000),
        "shape": Key(
            str,
            "sphere",
            "what altitude is measured from, for every atmosphere, the end and ground events and "
            'the logged altitude: "sphere", the sphere of radius_km (the paper\'s), or "wgs84", the WGS 84 '
            "ellipsoid (geodetic height; the air at the geodetic latitude); the orbit's and a given release "
            "altitude stay over the sphere",
            choices=SHAPES,
        ),
        "rotation_rad_s": Key(
            float, c.EARTH_ROTATION_RAD_S, "rotation rate of Earth and atmosphere (rad/s)", -1e-2, 1e-2
        ),
        "j2": Key(
            float,
            0.0,
            "second zonal harmonic J2 (0: the paper's point mass; Earth 1.08262668e-3, EGM96); needs "
            'the 3-D model ([tether] model = "elastic" or links = 0)',
            0,
            0.1,
        ),
    },
    "orbit": {
        "altitude_km": Key(
            float,
            c.ORBIT_ALTITUDE_KM,
            "circular orbit altitude of the system's centre of mass before the swing (km)",
            0,
            100000,
            True,
        ),
        "inclination_deg": Key(
            float, 0.0, 'orbit inclination (deg; other than 0 needs [tether] model = "elastic" or links = 0)', 0, 180
        ),
        "raan_deg": Key(float, 0.0, "right ascension of the ascending node (deg, from the inertial x axis)", -360, 360),
        "argument_of_latitude_deg": Key(
            float,
            0.0,
            "argument of latitude of the centre of mass where the swing starts "
            "(of the capsule where the release state is given) (deg)",
            -360,
            360,
        ),
    },
    "station": {
        "mass_kg": Key(float, c.STATION_MASS_KG, "station mass (kg)", 0, None, True),
    },
    "capsule": {
        "mass_kg": Key(float, c.CAPSULE_MASS_KG, "capsule mass (kg)", 0, None, True),
        "diameter_m": Key(
            float, c.CAPSULE_DIAMETER_M, "capsule diameter (m); frontal area π d²/4, Knudsen length d", 0, 100, True
        ),
        "nose_radius_m": Key(
            float, DERIVED, "nose radius for Sutton–Graves heating (m; default diameter/2)", 0, 100, True
        ),
        "drag": Key(
            (str, float),
            "bridging",
            '"bridging" (Knudsen bridging, Appendix A) or a constant C_D',
            0,
            10,
            True,
            ("bridging",),
        ),
        "drag_scale": Key(float, 1.0, "factor on the capsule's drag coefficient (dispersions)", 0, 10, True),
        "deorbit_isp_s": Key(
            float,
            c.DEORBIT_ISP_S,
            "specific impulse (s) of the retro burn the swing replaces: the summary's de-orbit propellant",
            0,
            10000,
            True,
        ),
    },
    "tether": {
        "length_km": Key(float, REQUIRED, "tether length (km); also sets the swing", 0, 1000, True),
        "diameter_mm": Key(
            float, REQUIRED, "tether diameter (mm); a tapered line's at the station's end", 0, 100, True
        ),
        "capsule_end_diameter_mm": Key(
            float,
            DERIVED,
            "a tapered line's diameter at the capsule's end (mm; default: diameter_mm, a uniform line); linear in "
            "length between the ends, each link's mass, drag, heating, strength and stiffness from its own",
            0,
            100,
            True,
        ),
        "material": Key(
            str,
            "zylon",
            'tether fibre: sets the six keys below and strength_retention (docs/materials.md); "custom" needs them all',
            choices=(*MATERIALS, "custom"),
        ),
        "density_kg_m3": Key(float, DERIVED, "tether material density (kg/m³; default: the material's)", 0, 1e5, True),
        "model": Key(
            str,
            "rigid",
            '"rigid": the paper\'s rigid links in the equatorial plane; "elastic": axial springs '
            "(EA/ℓ, no compression) in 3-D",
            choices=("rigid", "elastic"),
        ),
        "damping_ratio": Key(float, DAMPING_RATIO, "damping ratio ζ of each elastic link's axial oscillation", 0, 10),
        "links": Key(int, c.TETHER_LINKS, "number of links / lumped masses N (0: the untethered capsule)", 0, 4096),
        "skin_friction": Key(float, c.SKIN_FRICTION, "skin-friction drag coefficient C_f of the links", 0, 1),
        "drag_points_per_link": Key(
            int, 1, "Gauss points per link for the link drag (1: the paper's midpoint rule)", 1, 16
        ),
        "tensile_strength_Pa": Key(
            float, DERIVED, "room-temperature tensile strength (Pa; default: the material's)", 0, None, True
        ),
        "youngs_modulus_Pa": Key(float, DERIVED, "Young's modulus (Pa; default: the material's)", 0, None, True),
        "specific_heat_J_kgK": Key(float, DERIVED, "specific heat (J/kg K; default: the material's)", 0, None, True),
        "emissivity": Key(float, DERIVED, "infrared emissivity of the line (default: the material's)", 0, 1, True),
        "max_temperature_K": Key(
            float, DERIVED, "decomposition or melting temperature (K; default: the material's)", 0, 1e4, True
        ),
        "strength_retention": Key(
            list,
            DERIVED,
            "[[temperature_K, fraction], ...]: strength against temperature, "
            "piecewise linear (default: the material's)",
        ),
        "accommodation": Key(float, 1.0, "thermal accommodation coefficient α of free-molecular heating", 0, 1),
        "initial_temperature_K": Key(
            float,
            TABLE1_INITIAL_TEMPERATURE_K,
            "tether temperature at release, and of its radiative environment (K)",
            0,
            5000,
            True,
        ),
        "failure": Key(
            str,
            "none",
            '"none": the paper\'s unbreakable tether; "break": a link breaks when its load '
            "passes its strength at temperature or its temperature passes max_temperature_K",
            choices=("none", "break"),
        ),
        "cut_altitude_km": Key(
            float,
            DERIVED,
            "the capsule lets the whole tether go as it descends through this altitude (km; default: never): "
            "the line does the de-orbit swing and is dropped before it burns",
            0,
            1000,
        ),
    },
    "release": {
        "swing_start_deg": Key(
            float, c.SWING_START_DEG, "tether angle from the local vertical when the swing starts (deg)", 0, 90, True
        ),
        "cut_angle_deg": Key(
            float,
            0.0,
            "tether angle from the local vertical at which it is cut (deg; negative: before "
            "the vertical, positive: after it)",
            -45,
            45,
        ),
        "altitude_km": Key(float, None, "instead of the swing: release altitude of the capsule (km)", 0, 100000, True),
        "speed_m_s": Key(float, None, "instead of the swing: inertial release speed (m/s)", 0, 20000, True),
        "flight_path_angle_deg": Key(
            float, None, "instead of the swing: inertial flight path angle at release (deg)", -90, 90
        ),
    },
    "atmosphere": {
        "model": Key(
            str,
            "us1976",
            "atmosphere model: US 1976, NRLMSIS 2.1 (pymsis; the density follows the epoch, place "
            "and solar activity) or none",
            choices=("us1976", "nrlmsis2.1", "none"),
        ),
        "solar_activity": Key(
            str,
            "moderate",
            "NRLMSIS space weather preset (ECSS-E-ST-10-04C Table 6-3): low F10.7 = 65, "
            "Ap = 0; moderate 140, 15; high 250, 45 (the three keys below override it)",
            choices=("low", "moderate", "high"),
        ),
        "f107_sfu": Key(float, DERIVED, "NRLMSIS: daily F10.7 solar flux (sfu; default: the preset's)", 0, 1000, True),
        "f107a_sfu": Key(float, DERIVED, "NRLMSIS: 81-day mean F10.7 (sfu; default: the preset's)", 0, 1000, True),
        "ap": Key(float, DERIVED, "NRLMSIS: daily geomagnetic Ap index (default: the preset's)", 0, 400),
        "density_scale": Key(
            float,
            1.0,
            "factor on the model's density (dispersions; mean free path scales by its inverse)",
            0,
            100,
            True,
        ),
    },
    "heat_shield": {
        "emissivity": Key(float, TABLE1_EMISSIVITY, "surface emissivity ε", 0, 1, True),
        "initial_temperature_K": Key(
            float, TABLE1_INITIAL_TEMPERATURE_K, "uniform initial temperature (K)", 0, 5000, True
        ),
        "layers": Key(list, DERIVED, "layers from the surface inward (default: the paper's Table 1)"),
    },
    "run": {
        "end_altitude_km": Key(
            float, c.END_ALTITUDE_KM, "stop when the capsule descends through this altitude (km)", 0, 100000
        ),
        "max_time_s": Key(float, 20000.0, "bound on simulated time from the start of the run (s)", 0, 1e7, True),
        "output_step_s": Key(float, 1.0, "sampling interval of the stored and recorded series (s)", 0, 1e5, True),
        "rtol": Key(
            float, 1e-7, "relative tolerance of the reentry integrator (the swing always uses 1e-10)", 1e-14, 1e-3
        ),
        "method": Key(
            str,
            "RK45",
            "scipy integrator of the reentry (explicit Runge–Kutta: RK45 is the fastest here, "
            "DOP853 the most accurate at tight tolerances)",
            choices=("RK45", "DOP853", "LSODA"),
        ),
        "stepping": Key(
            str,
            "compiled",
            "how RK45 and DOP853 step: 'compiled' (scipy's step control ported to numba, "
            "hundreds of steps a call) or 'scipy' (scipy's solver a step at a time: the reference); "
            "LSODA always steps in scipy",
            choices=("compiled", "scipy"),
        ),
        "ensemble": Key(
            int,
            1,
            "members of the run's ensemble (1: a single run): member 0 is the run itself, member j "
            "starts from its release radius moved up by j ulps (round-off); summaries give the members' "
            'mean, std, min and max (docs/modelling.md, "Ensembles")',
            1,
            1024,
        ),
    },
}

LAYER_KEYS = {
    "material": Key(str, REQUIRED, "material name"),
    "thickness_mm": Key(float, REQUIRED, "layer thickness (mm)", 0, 1e4, True),
    "conductivity_W_mK": Key(float, REQUIRED, "thermal conductivity κ (W/m K)", 0, None, True),
    "diffusivity_m2_s": Key(float, REQUIRED, "thermal diffusivity η (m²/s)", 0, None, True),
}


def all_keys() -> list[str]:
    """Every dotted scenario key, e.g. ``tether.length_km``."""
    return [f"{t}.{k}" if t else k for t, keys in SCHEMA.items() for k in keys]


def reference_table() -> str:
    """Every scenario key with its default and what is allowed, as a Markdown table."""
    lines = ["| key | default | allowed | meaning |", "|---|---|---|---|"]
    for table, keys in SCHEMA.items():
        for key, spec in keys.items():
            name = f"[{table}] {key}" if table else key
            if spec.default is REQUIRED:
                default = "required"
            elif spec.default is DERIVED or spec.default is None:
                default = "—"
            else:
                default = f"`{spec.default!r}`".replace("'", '"')
            lines.append(f"| `{name}` | {default} | {describe(spec)} | {spec.help} |")
    for key, spec in LAYER_KEYS.items():
        lines.append(f"| `[[heat_shield.layers]] {key}` | required | {describe(spec)} | {spec.help} |")
    return "\n".join(lines)


def materials_table() -> str:
    """The tether materials and their values (docs/materials.md gives the sources), as a Markdown table."""
    head = ["material", *MATERIAL_KEYS, "burns in air from (K)"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for name, m in MATERIALS.items():
        retention = "`" + " ".join(f"[{t:g}, {f:g}]" for t, f in m.strength_retention) + "`"
        cells = [retention if k == "strength_retention" else f"{getattr(m, k):g}" for k in MATERIAL_KEYS]
        burns = "—" if m.oxidation_onset_K == math.inf else f"{m.oxidation_onset_K:g}"
        lines.append(f"| `{name}` | " + " | ".join([*cells, burns]) + " |")
    return "\n".join(lines)


def describe(spec: Key) -> str:
    if spec.choices and spec.kind is str:
        return "one of " + ", ".join(f'"{x}"' for x in spec.choices)
    parts = []
    if spec.low is not None:
        parts.append(f"{'>' if spec.low_open else '>='} {spec.low:g}")
    if spec.high is not None:
        parts.append(f"<= {spec.high:g}")
    kind = {int: "a whole number", float: "a number", str: "a string", list: "a list"}.get(spec.kind, "a value")
    if spec.kind is str:
        kind += (
            f", at most {MAX_TEXT_CHARS:,} characters (newlines and tabs allowed)"
            if spec.multiline
            else f", one line, at most {MAX_NAME_CHARS} characters"
        )
    text = kind + (" " + " and ".join(parts) if parts else "")
    if spec.choices:
        text = " or ".join(f'"{x}"' for x in spec.choices) + " or " + text
    return text


def check_value(path: str, dotted: str, value: Any, spec: Key) -> Any:
    """Return the value converted to the key's type, or raise ScenarioError."""

    def fail(why: str = ""):
        if isinstance(value, int) and value.bit_length() > 64:
            shown = f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
        elif isinstance(value, str) and len(value) > SHOWN_CHARS:
            shown = f"{value[:SHOWN_CHARS]!r}… ({len(value):,} characters)"
        else:
            shown = repr(value)
        raise ScenarioError(
            path, dotted, f"{shown} is not allowed{': ' + why if why else ''}; must be {describe(spec)}"
        )

    kinds = spec.kind if isinstance(spec.kind, tuple) else (spec.kind,)
    if isinstance(value, bool):
        fail("a boolean")
    if str in kinds and isinstance(value, str):
        if spec.choices and value not in spec.choices:
            fail()
        limit = MAX_TEXT_CHARS if spec.multiline else MAX_NAME_CHARS
        problem = "" if spec.choices else text_problem(value, spec.multiline, limit)
        if problem:
            raise ScenarioError(path, dotted, f"{problem}; must be {describe(spec)}")
        return value
    if float in kinds and isinstance(value, (int, float)):
        try:
            value = float(value)
        except OverflowError:
            fail("too large")
        if not math.isfinite(value):
            fail("not finite")
    elif int in kinds and isinstance(value, int):
        pass
    elif int in kinds and isinstance(value, float):
        fail("a fractional number" if not value.is_integer() else "write it without a decimal point")
    elif list in kinds and isinstance(value, list):
        return value
    else:
        fail(f"wrong type ({type(value).__name__})")
    if spec.low is not None and (value <= spec.low if spec.low_open else value < spec.low):
        fail()
    if spec.high is not None and value > spec.high:
        fail()
    return value


def read_table(path: str, prefix: str, doc: Any, schema: dict[str, Key]) -> dict[str, Any]:
    if not isinstance(doc, dict):
        raise ScenarioError(path, prefix, f"must be a table of keys, got {type(doc).__name__}")
    unknown = [k for k in doc if k not in schema]
    if unknown:
        dotted = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise ScenarioError(path, dotted, f"unknown key; allowed here: {', '.join(schema)}")
    out = {}
    for key, spec in schema.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if key in doc:
            out[key] = check_value(path, dotted, doc[key], spec)
        elif spec.default is REQUIRED:
            raise ScenarioError(path, dotted, f"missing; it has no default and must be {describe(spec)}")
        else:
            out[key] = spec.default
    return out


def values_per_sample(links: int, drag_points: int, heat_shield_nodes: int) -> int:
    """Numbers stored per sample: coordinates and rates, node states, tensions, per-point tether state,
    the heat-shield profile and about 30 scalars."""
    return 6 * links + 4 * (links + 1) + 3 * links * drag_points + heat_shield_nodes + 40


def check_budget(path: str, run: dict, tether: dict, layers: tuple[Layer, ...]) -> None:
    """Refuse a scenario whose run would store more than the limits above, naming the keys that set it."""
    samples = run["max_time_s"] / run["output_step_s"] + 2
    if samples > MAX_SAMPLES:
        raise ScenarioError(
            path,
            "run.output_step_s",
            f"[run] max_time_s = {run['max_time_s']!r} with "
            f"[run] output_step_s = {run['output_step_s']!r} imply up to {samples:.3g} samples; "
            f"the limit is {MAX_SAMPLES:,}: raise output_step_s or lower max_time_s",
        )
    if len(layers) > MAX_LAYERS:
        raise ScenarioError(path, "heat_shield.layers", f"{len(layers)} layers; the limit is {MAX_LAYERS}")
    try:
        nodes = conduction.make_grid(layers).x.size
    except ValueError as err:  # e.g. a layer so thin that its thickness in metres underflows to 0
        raise ScenarioError(path, "heat_shield.layers", str(err)) from None
    if nodes > MAX_HEAT_SHIELD_NODES:
        raise ScenarioError(
            path,
            "heat_shield.layers",
            f"the layers' total thickness "
            f"{sum(la.thickness for la in layers) * 1e3:g} mm needs {nodes:,} conduction nodes; "
            f"the limit is {MAX_HEAT_SHIELD_NODES:,}",
        )
    per_sample = values_per_sample(tether["links"], tether["drag_points_per_link"], nodes)
    if samples * per_sample > MAX_STORED_VALUES:
        raise ScenarioError(
            path,
            "tether.links",
            f"[tether] links = {tether['links']} with drag_points_per_link = "
            f"{tether['drag_points_per_link']}, {nodes} heat-shield nodes and up to {samples:.3g} "
            f"samples ([run] max_time_s / output_step_s) imply {samples * per_sample:.3g} stored "
            f"numbers; the limit is {MAX_STORED_VALUES:.3g}: fewer links or a coarser output_step_s",
        )
