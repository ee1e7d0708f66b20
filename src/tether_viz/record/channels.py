"""Names shared by the recorders, the reader (tether_viz.record.readback) and the tests.

MCAP topics and their message fields, Rerun entity paths, the recording metadata, and the message
builders (one place that says how samples become logged values), which take a batch of samples
stacked into columns (``record.columns.stack``) and give each field over the batch.
"""

import json
import math

import numpy as np

from tether_viz.graphics import palette

FORMAT = "tether_viz.recording"
FORMAT_VERSION = 1
"""Version of the recording layout below; a reader refuses a newer one (or an unknown format)."""

RERUN_APP_ID = "tether_viz"
RERUN_SDK_PIN = "0.41"
"""Minor version of rerun-sdk the .rrd layout is written and read with (pyproject pins rerun-sdk==0.41.*)."""

METADATA_NAME = "tether_viz"
"""Name of the MCAP metadata record (and the Rerun recording property) that says how a recording was made."""

KM = 1e-3
"""Scene unit: positions in both 3-D scenes are in kilometres in the inertial frame, origin at the Earth's centre."""

MCAP_CHUNK_SIZE = 256 * 1024
"""Uncompressed bytes per MCAP chunk: a killed writer loses at most one open chunk (about 25 samples at N = 4,
10 kB each). Larger chunks compress better: 256 KiB gives a 15 % smaller file than 64 KiB, 1 MiB only 3 % less
again (the default run)."""

RRD_FLUSH_EVERY = 1000
"""Samples buffered by the Rerun recorder before they are sent as columns and flushed to disk: a killed run loses
at most these (1000 s at the default 1 s step). Each batch is some 45 send_columns calls and a heat map, so
batches of 1000 rather than 250 take a fifth less CPU and make a 9 % smaller file (the default run)."""

# --- MCAP topics ------------------------------------------------------------------------------------------
CAPSULE = "/capsule/state"
TETHER = "/tether/links"
STATION = "/station/state"
PROFILE = "/heatshield/profile"
EVENTS = "/events"
SUMMARY = "/summary"
SAMPLE = "/sample"  # every Sample field, exact, SI units (what recording.load rebuilds the Result from)
# Protobuf, Foxglove's well-known schemas:
SCENE = "/scene"  # foxglove.SceneUpdate: tether line list, capsule and station spheres (inertial, km)
EARTH_SCENE = "/scene/earth"  # foxglove.SceneUpdate, once: globe, graticule, coastlines, atmosphere shell ("earth")
TF = "/tf"  # foxglove.FrameTransforms: inertial -> earth (rotation), inertial -> capsule
TETHER_NODES = "/tether/nodes"  # foxglove.PointCloud: the capsule and the attached links' nodes (inertial, km)
LOCATION = "/capsule/location"  # foxglove.LocationFix: the ground track (latitude, longitude deg; altitude m)

FRAME_INERTIAL = "inertial"
FRAME_EARTH = "earth"
FRAME_CAPSULE = "capsule"

_NUM = {"type": "number"}
_NUM_OR_NULL = {"type": ["number", "null"]}  # null: not finite (msgspec writes NaN and ±inf as null)
_INT = {"type": "integer"}
_STR = {"type": "string"}
_VEC3 = {"type": ["array", "null"], "items": _NUM, "minItems": 3, "maxItems": 3}
_VEC3_OR_NULLS = {"type": "array", "items": _NUM_OR_NULL, "minItems": 3, "maxItems": 3}


def _list(items: dict) -> dict:
    return {"type": "array", "items": items}


CAPSULE_FIELDS = {  # name -> (JSON schema type, description)
    "t_s": (_NUM, "time from the start of the run (s)"),
    "phase": (_STR, '"swing" or "reentry"'),
    "position_km": (_VEC3, "[x, y, z] inertial position (km)"),
    "velocity_m_s": (_VEC3, "[x, y, z] inertial velocity (m/s)"),
    "altitude_km": (_NUM, "altitude (km) over the run's [earth] shape: the sphere, or the WGS 84 ellipsoid (geodetic)"),
    "latitude_deg": (_NUM, "geocentric latitude (deg), Earth-fixed"),
    "longitude_deg": (
        _NUM,
        "longitude east (deg, [-180, 180)), Earth-fixed: the Earth rotation angle at the epoch plus Ω t",
    ),
    "speed_m_s": (_NUM, "inertial speed (m/s)"),
    "relative_speed_m_s": (_NUM, "speed relative to the rotating atmosphere (m/s)"),
    "density_kg_m3": (_NUM, "air density at the capsule (kg/m³; 0 in the swing, which has no air)"),
    "flight_path_angle_deg": (_NUM, "inertial flight-path angle (deg)"),
    "drag_N": (_NUM, "aerodynamic drag on the capsule (N)"),
    "tether_force_N": (_NUM, "tether force on the capsule (N)"),
    "knudsen": (_NUM_OR_NULL, "capsule Knudsen number (null: infinite, in vacuum)"),
    "cd": (_NUM_OR_NULL, "capsule drag coefficient C_D"),
    "heat_flux_W_m2": (_NUM, "Sutton-Graves stagnation heat flux (W/m²)"),
    "surface_temperature_K": (_NUM, "heat-shield surface temperature (K)"),
    "back_face_temperature_K": (_NUM, "heat-shield back-face temperature (K)"),
    "max_tension_N": (_NUM, "largest link tension (N)"),
    "energy_J": (_NUM, "mechanical energy of the phase's system (J)"),
    "angular_momentum_kg_m2_s": (_NUM, "angular momentum of the phase's system (kg m²/s)"),
    "absorbed_heat_J_m2": (_NUM, "convective heat absorbed since release (J/m²)"),
    "radiated_heat_J_m2": (_NUM, "heat radiated since release (J/m²)"),
    "tether_links_attached": (_INT, "links still attached to the capsule (N until a break; 0 for the bare capsule)"),
    "max_tether_temperature_K": (
        _NUM_OR_NULL,
        "hottest drag point of the attached links (K; null when none is attached)",
    ),
    "max_tether_strength_use": (
        _NUM_OR_NULL,
        "largest load / strength left at temperature over the attached links "
        "(1: breaking; null when infinite, no strength left, or none attached)",
    ),
}
TETHER_FIELDS = {
    "t_s": (_NUM, "time (s)"),
    "links": (_INT, "number of links N of the run (the arrays keep N entries after a break)"),
    "attached": (_INT, "links still attached to the capsule: links 1..attached are intact, the rest are gone"),
    "nodes_km": (
        _list(_VEC3_OR_NULLS),
        "[[x, y, z], ...] capsule then tether masses: the link end points (km; "
        "[null, null, null] for a mass gone with a broken link)",
    ),
    "angles_deg": (
        _list(_NUM_OR_NULL),
        "link angles α_1..α_N (deg; the generalised coordinates q[2:]; null once broken)",
    ),
    "tension_N": (_list(_NUM), "tension in each link (N; 0 once broken)"),
    "temperature_K": (_list(_NUM_OR_NULL), "each link's hottest drag point (K; null once broken)"),
    "load_N": (
        _list(_NUM),
        "force at each link's inner end (N; link 1: the force the tether exerts on the capsule; 0 once broken)",
    ),
    "strength_use": (
        _list(_NUM_OR_NULL),
        "each link's load / strength left at its temperature (1: breaking; null "
        "when infinite, no strength left; 0 once broken)",
    ),
    "broken": (_list({"type": "boolean"}), "whether each link has broken off (or gone with a link nearer the capsule)"),
}
STATION_FIELDS = {
    "t_s": (_NUM, "time (s)"),
    "phase": (_STR, '"swing" (station holds the tether) or "reentry" (station on its own orbit after release)'),
    "swing_angle_deg": (
        _NUM_OR_NULL,
        "the swinging tether's angle, generalised coordinate q[2] (deg; about "
        "±swing_start_deg at the start, 0 at release; null after release)",
    ),
    "position_km": (_VEC3, "[x, y, z] inertial position (km; null when the release state was given directly)"),
    "velocity_m_s": (_VEC3, "[x, y, z] inertial velocity (m/s; null likewise)"),
    "altitude_km": (_NUM_OR_NULL, "altitude (km; null likewise)"),
}
PROFILE_FIELDS = {
    "t_s": (_NUM, "time (s)"),
    "depth_mm": (_list(_NUM), "depth below the surface of each node (mm)"),
    "temperature_K": (_list(_NUM), "temperature at each depth (K)"),
}
EVENT_FIELDS = {
    "t_s": (_NUM, "time (s)"),
    "kind": (_STR, '"swing_start", "release", "tether_break", "tether_cut", "peak_heat_flux" or "end"'),
    "detail": (
        _STR,
        'text (for "tether_break": which link broke, why, where, and how many remain; for "tether_cut": where)',
    ),
    "stop_reason": (
        {"type": ["string", "null"]},
        'for "end": the run\'s stop reason (e.g. "end altitude", "interrupted")',
    ),
}


# --- Tether colour: the shared scale of tether_viz.graphics.palette, for the Rerun strips and the MCAP scene
# -----------
def tether_temperature_range(scenario) -> tuple[float, float]:
    """The (cold, limit) ends of the tether colour scale (K): the tether's initial temperature and its material's
    max_temperature_K."""
    return float(scenario.tether_initial_temperature), float(scenario.material.max_temperature_K)


def tether_legend(scenario) -> str:
    """Markdown: what the tether's colours mean, with the temperature (K) of each stop of the scale."""
    cold, limit = tether_temperature_range(scenario)
    rows = "\n".join(
        f"| {cold + f * (limit - cold):.0f} | #{int(r):02X}{int(g):02X}{int(b):02X} |"
        for f, r, g, b in palette.TEMPERATURE_STOPS
    )
    over = "#{:02X}{:02X}{:02X}".format(*palette.OVER_LIMIT_RGB)
    return (
        f"**Tether colour: the temperature of each link's hottest drag point.**\n\n{palette.legend(cold, limit)}."
        f" The limit is {scenario.material.name}'s max_temperature_K (no strength left). RGB is linear in "
        f"temperature between the stops below; broken links are not drawn.\n\n"
        f"| K | RGB |\n|---|---|\n{rows}\n| > {limit:.0f} | {over} |\n"
    )


# --- Rerun entity paths -----------------------------------------------------------------------------------
E_WORLD = "/world"
E_EARTH = "/world/earth"  # Transform3D per step: rotation Ω t about z
E_GLOBE = "/world/earth/globe"  # Mesh3D, static, true scale (km), two-tone
E_GRATICULE = "/world/earth/graticule"  # LineStrips3D, static: meridians every 30°, parallels every 30°
E_COASTLINES = "/world/earth/coastlines"  # LineStrips3D, static: Natural Earth 1:110m coastlines, Earth-fixed
E_ATMOSPHERE = "/world/atmosphere"  # LineStrips3D, static: the entry-interface shell
E_TETHER = "/world/tether"  # LineStrips3D per step: one strip a link still attached, by temperature
E_TETHER_LEGEND = "/world/tether/legend"  # TextDocument, static: the tether colour scale, as text
E_TETHER_SCALE = "/legend/tether"  # 2-D figure, static: the tether colour scale as a colour bar and swatches
E_LOCAL = "/world/local"  # Transform3D per step: the capsule's local axes (x along track, y orbit
# normal, z up) at the Earth's centre, the globe view's frame
E_FOLLOW = "/world/local/capsule"  # Transform3D per step: up to the capsule, the follow view's frame
E_CAPSULE = "/world/capsule"  # Points3D per step
E_GROUND_POINT = "/world/earth/ground_point"  # Points3D per step: under the capsule, Earth-fixed (turns with the globe)
E_GROUND_TRACK = "/world/earth/ground_track"  # LineStrips3D, static at the end: the whole ground track
E_CAPSULE_TRAIL = "/world/capsule/trail"  # LineStrips3D per step: the last few hundred seconds
E_STATION = "/world/station"
E_STATION_TRAIL = "/world/station/trail"
E_SERIES = "/series"  # /series/<name>: Scalars
E_PROFILE_LAYERS = "/profile/layers"  # Scalars, one series per layer interface
E_PROFILE_HEATMAP = "/profile/heatmap"  # Tensor depth x time, static, re-logged every few flushes
E_HEATMAP_FIGURE = "/profile/heatmap_figure"  # 2-D figure of the heat map, static, re-logged with it: image, depth and
# time ticks, colour bar
E_PROFILE_CURRENT = "/profile/current"  # BarChart, decimated steps
E_EVENTS = "/events"  # TextLog at each event
E_DATA = "/data"  # /data/<Sample field>: Scalars, exact SI copies for recording.load
E_DATA_CRC = "/data/crc32"  # Scalars: each step's CRC-32 of its /data values (record.integrity.values_crc32)
E_META = "/meta"  # static TextDocument: scenario text and how the recording was made
E_SUMMARY = "/summary"  # static TextDocument (JSON) at the end

RRD_SERIES = {  # entity name -> (label, unit)
    "altitude_km": ("altitude", "km"),
    "speed_m_s": ("inertial speed", "m/s"),
    "relative_speed_m_s": ("relative speed", "m/s"),
    "density_kg_m3": ("air density", "kg/m³"),
    "heat_flux_W_m2": ("heat flux", "W/m²"),
    "surface_temperature_K": ("surface temperature", "K"),
    "drag_N": ("capsule drag", "N"),
    "tether_force_N": ("tether force on capsule", "N"),
    "max_tension_N": ("largest link tension", "N"),
    "max_tether_temperature_K": ("hottest tether link", "K"),
    "max_tether_strength_use": ("tether strength in use (1: breaking)", ""),
    "knudsen": ("Knudsen number", ""),
    "cd": ("C_D", ""),
    "energy_J": ("energy", "J"),
    "phase": ("phase (0 swing, 1 reentry)", ""),
}

RRD_PLOTS = {  # the blueprint's plots: title -> the /series entities it shows (those of a run that it has)
    "altitude [km]": ("altitude_km",),
    "speed [m/s]": ("speed_m_s", "relative_speed_m_s"),
    "air density [kg/m³]": ("density_kg_m3",),
    "heat flux [W/m²]": ("heat_flux_W_m2",),
    "temperature [K]": ("surface_temperature_K", "max_tether_temperature_K"),
    "force [N]": ("drag_N", "tether_force_N", "max_tension_N"),
    "strength in use (1: breaking)": ("max_tether_strength_use",),
    "Knudsen number": ("knudsen",),
    "C_D": ("cd",),
    "energy [J]": ("energy_J",),
    "phase (0 swing, 1 reentry)": ("phase",),
}

PHASES = ("swing", "reentry")


def object_schema(title: str, fields: dict) -> dict:
    """A JSON schema for one of our own channels from ``{name: (type, description)}``; every field is required."""
    return {
        "title": title,
        "type": "object",
        "required": list(fields),
        "properties": {k: {**kind, "description": d} for k, (kind, d) in fields.items()},
    }


def vectors(a) -> np.ndarray:
    """Vectors (n, 2) in the orbit plane or (n, 3) as (n, 3) floats (z = 0 for the plane)."""
    a = np.asarray(a, float)
    return a if a.shape[-1] == 3 else np.concatenate([a, np.zeros(a.shape[:-1] + (1,))], axis=-1)


def vector_rows(a) -> list:
    """Rows of vectors (n, 3) as [x, y, z] lists, None for a row that is not finite (JSON null)."""
    rows = a.tolist()
    for i in np.flatnonzero(~np.isfinite(a).all(axis=1)).tolist():
        rows[i] = None
    return rows


VECTOR_FIELDS = ("position_km", "velocity_m_s")
"""The fields of /capsule/state and /station/state that are [x, y, z] (null when not finite)."""


def json_lists(columns: dict) -> list[list]:
    """Each field of ``{field: array over the batch}`` as a list over the batch, ready for JSON (numbers as they
    are: the JSON encoder writes NaN and ±inf as null; a vector that is not finite as null)."""
    return [
        vector_rows(v) if k in VECTOR_FIELDS else v.tolist() if isinstance(v, np.ndarray) else v
        for k, v in columns.items()
    ]


def attached_links(link_broken) -> np.ndarray:
    """Links still attached to the capsule (n,) from link_broken (n, N): the leading run of unbroken links."""
    broken = np.asarray(link_broken, bool)
    if broken.shape[1] == 0:
        return np.zeros(len(broken), int)
    return np.where(broken.any(axis=1), np.argmax(broken, axis=1), broken.shape[1])


def ground_point_km(latitude, longitude, earth_radius: float) -> np.ndarray:
    """Earth-fixed points (n, 3) (km, float32) just above the surface under latitudes, longitudes (rad)."""
    r = earth_radius * KM * 1.002
    lat, lon = np.asarray(latitude), np.asarray(longitude)
    return np.stack((r * np.cos(lat) * np.cos(lon), r * np.cos(lat) * np.sin(lon), r * np.sin(lat)), -1).astype(
        np.float32
    )


def _attached_max(values, k) -> np.ndarray:
    """The largest of each row's first k[i] values (n, N); NaN where none is attached."""
    if values.shape[1] == 0:
        return np.full(len(values), math.nan)
    attached = np.arange(values.shape[1]) < k[:, None]
    return np.where(k > 0, np.where(attached, values, -np.inf).max(axis=1), math.nan)


def capsule_state(c) -> dict:
    """The /capsule/state fields of a batch (``columns.stack``), each an array over it (vectors (n, 3); NaN where
    the message has null)."""
    k = attached_links(c["link_broken"])
    tension = c["tension"]
    return {
        "t_s": c["t"],
        "phase": c["phase"],
        "position_km": vectors(c["nodes_r"][:, 0]) * KM,
        "velocity_m_s": vectors(c["nodes_v"][:, 0]),
        "altitude_km": c["altitude"] * KM,
        "latitude_deg": np.degrees(c["latitude"]),
        "longitude_deg": np.degrees(c["longitude"]),
        "speed_m_s": c["speed"],
        "relative_speed_m_s": c["relative_speed"],
        "density_kg_m3": c["density"],
        "flight_path_angle_deg": np.degrees(c["flight_path_angle"]),
        "drag_N": c["drag"],
        "tether_force_N": c["tether_force"],
        "knudsen": c["knudsen"],
        "cd": c["cd"],
        "heat_flux_W_m2": c["heat_flux"],
        "surface_temperature_K": c["temperature"][:, 0],
        "back_face_temperature_K": c["temperature"][:, -1],
        "max_tension_N": tension.max(axis=1) if tension.shape[1] else np.zeros(len(tension)),
        "energy_J": c["energy"],
        "angular_momentum_kg_m2_s": c["angular_momentum"],
        "absorbed_heat_J_m2": c["absorbed_heat"],
        "radiated_heat_J_m2": c["radiated_heat"],
        "tether_links_attached": k,
        "max_tether_temperature_K": _attached_max(c["tether_temperature"], k),
        "max_tether_strength_use": _attached_max(c["tether_strength_use"], k),
    }


def station_state(c, earth) -> dict:
    """The /station/state fields of a batch, each an array over it (vectors (n, 3); NaN where the message has
    null); its altitude over ``earth`` (``physics.frames.Earth``: the scenario's shape)."""
    r = vectors(c["station_r"])
    swing = (c["phase"] == "swing") & (c["q"].shape[1] > 2)
    q2 = c["q"][:, 2] if c["q"].shape[1] > 2 else np.zeros(len(r))
    return {
        "t_s": c["t"],
        "phase": c["phase"],
        "swing_angle_deg": np.where(swing, np.degrees(q2), math.nan),
        "position_km": r * KM,
        "velocity_m_s": vectors(c["station_v"]),
        "altitude_km": earth.altitude(r[:, 0], r[:, 1], r[:, 2]) * KM,
    }


def tether_links(c) -> dict:
    """The /tether/links fields of a batch, each an array over it (NaN where the message has null)."""
    nodes = vectors(c["nodes_r"]) * KM
    nodes[np.isnan(nodes[..., 0]), 2] = np.nan  # a mass gone with a broken link: all of it null
    n, links = c["tension"].shape
    return {
        "t_s": c["t"],
        "links": [links] * n,
        "attached": attached_links(c["link_broken"]),
        "nodes_km": nodes,
        "angles_deg": np.degrees(c["q"][:, 2:]),
        "tension_N": c["tension"],
        "temperature_K": c["tether_temperature"],
        "load_N": c["tether_load"],
        "strength_use": c["tether_strength_use"],
        "broken": c["link_broken"],
    }


def summary_record(summary) -> dict:
    """The /summary message: the run's summary with numpy scalars as plain numbers and non-finite values as
    null (strict JSON), as ``tether-viz run --json`` prints it."""
    out = {}
    for k, v in summary.items():
        v = v.item() if hasattr(v, "item") else v
        out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    return out


def summary_message(result) -> dict:
    """The /summary message of a finished run: its ``summary_record`` and, for the unperturbed member of an
    ensemble ([run] ensemble > 1), the statistics over its members under "ensemble" (``Result.ensemble``:
    members, mean, std, min, max, count, perturbation), as ``tether-viz run --json`` prints them."""
    out = summary_record(result.summary)
    if result.ensemble is not None:
        out["ensemble"] = result.ensemble
    return out


def sample_record(c) -> dict:
    """Every Sample field of a batch in SI units, a list over it (arrays as nested lists; non-finite numbers as
    "nan", "inf", "-inf"): the /sample messages."""
    out = {}
    for name, value in c.items():
        rows = value.tolist()
        if value.dtype.kind == "f":
            for index in zip(*np.nonzero(~np.isfinite(value))):
                *outer, last = index
                row = rows
                for i in outer:
                    row = row[i]
                row[last] = str(row[last])
        out[name] = rows
    return out


def scenario_doc(scenario) -> dict:
    """The scenario's validated document (``scenario.values``) as plain JSON-ready dicts."""

    def plain(v):
        if hasattr(v, "items"):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return plain(scenario.values)


def metadata(scenario, summary_keys=None) -> dict:
    """What both formats store to say how a recording was made (all values are strings)."""
    from tether_viz import __version__

    try:
        import rerun

        rerun_version = rerun.__version__
    except ImportError:  # pragma: no cover
        rerun_version = ""
    try:
        from importlib.metadata import version

        mcap_version = version("mcap")
    except Exception:  # pragma: no cover
        mcap_version = ""
    return {
        "format": FORMAT,
        "format_version": str(FORMAT_VERSION),
        "tether_viz_version": __version__,
        "rerun_sdk_version": rerun_version,
        "mcap_version": mcap_version,
        "scenario_name": scenario.name,
        "scenario_source": scenario.source,
        "scenario_text": scenario.text,
        "scenario_values_json": json.dumps(scenario_doc(scenario)),
        "epoch": scenario.epoch.isoformat(),
        "scene_units": "km, inertial frame, origin at the Earth's centre, z along the Earth's axis",
        "tether_colour_scale": tether_legend(scenario),
    }
