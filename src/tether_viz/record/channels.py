"""Names shared by the recorders, the reader (tether_viz.recording) and the tests.

MCAP topics and their message fields, Rerun entity paths, the recording metadata, and the per-sample
message builders (one place that says how a Sample becomes logged values).
"""

import json
import math
from importlib import resources

import numpy as np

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

ATMOSPHERE_SHELL_KM = 120.0
"""Altitude of the drawn atmosphere shell: the conventional entry interface, where drag and heating start to matter."""

MCAP_CHUNK_SIZE = 64 * 1024
"""Uncompressed bytes per MCAP chunk: a killed writer loses at most one open chunk (about 10-20 steps)."""

RRD_FLUSH_EVERY = 250
"""Samples buffered by the Rerun recorder before they are sent as columns and flushed to disk."""

# --- MCAP topics ------------------------------------------------------------------------------------------
CAPSULE = "/capsule/state"
TETHER = "/tether/links"
STATION = "/station/state"
PROFILE = "/heatshield/profile"
EVENTS = "/events"
SUMMARY = "/summary"
SAMPLE = "/sample"              # every Sample field, exact, SI units (what recording.load rebuilds the Result from)
SCENE = "/scene"                # foxglove.SceneUpdate: tether line strip, capsule and station spheres (inertial, km)
EARTH_SCENE = "/scene/earth"    # foxglove.SceneUpdate, once: globe, graticule and atmosphere shell (frame "earth")
TF = "/tf"                      # foxglove.FrameTransforms: inertial -> earth (rotation), inertial -> capsule

FRAME_INERTIAL = "inertial"
FRAME_EARTH = "earth"
FRAME_CAPSULE = "capsule"

CAPSULE_FIELDS = {
    "t_s": "time from the start of the run (s)",
    "phase": '"swing" or "reentry"',
    "position_km": "[x, y, z] inertial position (km)",
    "velocity_m_s": "[x, y, z] inertial velocity (m/s)",
    "altitude_km": "altitude above the spherical Earth (km)",
    "speed_m_s": "inertial speed (m/s)",
    "relative_speed_m_s": "speed relative to the rotating atmosphere (m/s)",
    "flight_path_angle_deg": "inertial flight-path angle (deg)",
    "drag_N": "aerodynamic drag on the capsule (N)",
    "tether_force_N": "tether force on the capsule (N)",
    "knudsen": "capsule Knudsen number",
    "cd": "capsule drag coefficient C_D",
    "heat_flux_W_m2": "Sutton-Graves stagnation heat flux (W/m²)",
    "surface_temperature_K": "heat-shield surface temperature (K)",
    "back_face_temperature_K": "heat-shield back-face temperature (K)",
    "max_tension_N": "largest link tension (N)",
    "energy_J": "mechanical energy of the phase's system (J)",
    "angular_momentum_kg_m2_s": "angular momentum of the phase's system (kg m²/s)",
    "absorbed_heat_J_m2": "convective heat absorbed since release (J/m²)",
    "radiated_heat_J_m2": "heat radiated since release (J/m²)",
}
TETHER_FIELDS = {
    "t_s": "time (s)",
    "links": "number of links N",
    "nodes_km": "[[x, y, z], ...] capsule then tether masses: the link end points (km)",
    "angles_deg": "link angles α_1..α_N (deg; the generalised coordinates q[2:])",
    "tension_N": "tension in each link (N)",
}
STATION_FIELDS = {
    "t_s": "time (s)",
    "phase": '"swing" (station holds the tether) or "reentry" (station on its own orbit after release)',
    "swing_angle_deg": "the swinging tether's angle, generalised coordinate q[2] (deg; about ±swing_start_deg at the "
                       "start, 0 at release; null after release)",
    "position_km": "[x, y, z] inertial position (km; null when the release state was given directly)",
    "velocity_m_s": "[x, y, z] inertial velocity (m/s; null likewise)",
    "altitude_km": "altitude (km; null likewise)",
}
PROFILE_FIELDS = {
    "t_s": "time (s)",
    "depth_mm": "depth below the surface of each node (mm)",
    "temperature_K": "temperature at each depth (K)",
}
EVENT_FIELDS = {
    "t_s": "time (s)",
    "kind": '"swing_start", "release", "peak_heat_flux" or "end"',
    "detail": "text",
    "stop_reason": 'for "end": the run\'s stop reason (e.g. "end altitude", "interrupted")',
}

# --- Rerun entity paths -----------------------------------------------------------------------------------
E_WORLD = "/world"
E_EARTH = "/world/earth"                 # Transform3D per step: rotation Ω t about z
E_GLOBE = "/world/earth/globe"           # Mesh3D, static, true scale (km), two-tone
E_GRATICULE = "/world/earth/graticule"   # LineStrips3D, static: meridians every 30°, parallels every 30°
E_ATMOSPHERE = "/world/atmosphere"       # LineStrips3D, static: the entry-interface shell
E_TETHER = "/world/tether"               # LineStrips3D per step: capsule -> tether masses
E_CAPSULE = "/world/capsule"             # Points3D per step
E_CAPSULE_TRAIL = "/world/capsule/trail"  # LineStrips3D per step: the last few hundred seconds
E_STATION = "/world/station"
E_STATION_TRAIL = "/world/station/trail"
E_SERIES = "/series"                     # /series/<name>: Scalars
E_PROFILE_LAYERS = "/profile/layers"     # Scalars, one series per layer interface
E_PROFILE_HEATMAP = "/profile/heatmap"   # Tensor depth x time, static, re-logged at each flush
E_PROFILE_CURRENT = "/profile/current"   # BarChart, decimated steps
E_EVENTS = "/events"                     # TextLog at each event
E_DATA = "/data"                         # /data/<Sample field>: Scalars, exact SI copies for recording.load
E_META = "/meta"                         # static TextDocument: scenario text and how the recording was made
E_SUMMARY = "/summary"                   # static TextDocument (JSON) at the end

RRD_SERIES = {  # entity name -> (label, unit)
    "altitude_km": ("altitude", "km"),
    "speed_m_s": ("inertial speed", "m/s"),
    "relative_speed_m_s": ("relative speed", "m/s"),
    "heat_flux_W_m2": ("heat flux", "W/m²"),
    "surface_temperature_K": ("surface temperature", "K"),
    "drag_N": ("capsule drag", "N"),
    "tether_force_N": ("tether force on capsule", "N"),
    "max_tension_N": ("largest link tension", "N"),
    "knudsen": ("Knudsen number", ""),
    "cd": ("C_D", ""),
    "energy_J": ("energy", "J"),
    "phase": ("phase (0 swing, 1 reentry)", ""),
}

PHASES = ("swing", "reentry")


def foxglove_schema(name: str) -> dict:
    """A vendored Foxglove JSON schema (SceneUpdate, FrameTransforms, PosesInFrame)."""
    text = resources.files("tether_viz.record").joinpath("schemas", f"{name}.json").read_text(encoding="utf-8")
    return json.loads(text)


def object_schema(title: str, fields: dict) -> dict:
    """A JSON schema for one of our own channels, each field described."""
    return {"title": title, "type": "object", "properties": {k: {"description": d} for k, d in fields.items()}}


def xyz_km(r) -> list:
    """A (2,) in-plane position (m) as [x, y, z] in km; None if not finite."""
    r = np.asarray(r, float)
    if not np.all(np.isfinite(r)):
        return None
    return [float(r[0]) * KM, float(r[1]) * KM, 0.0]


def xyz(v) -> list:
    v = np.asarray(v, float)
    if not np.all(np.isfinite(v)):
        return None
    return [float(v[0]), float(v[1]), 0.0]


def capsule_state(s) -> dict:
    return {
        "t_s": s.t,
        "phase": s.phase,
        "position_km": xyz_km(s.nodes_r[0]),
        "velocity_m_s": xyz(s.nodes_v[0]),
        "altitude_km": s.altitude * KM,
        "speed_m_s": s.speed,
        "relative_speed_m_s": s.relative_speed,
        "flight_path_angle_deg": math.degrees(s.flight_path_angle),
        "drag_N": s.drag,
        "tether_force_N": s.tether_force,
        "knudsen": _num(s.knudsen),
        "cd": _num(s.cd),
        "heat_flux_W_m2": s.heat_flux,
        "surface_temperature_K": s.surface_temperature,
        "back_face_temperature_K": s.back_face_temperature,
        "max_tension_N": float(np.max(s.tension)) if len(s.tension) else 0.0,
        "energy_J": s.energy,
        "angular_momentum_kg_m2_s": s.angular_momentum,
        "absorbed_heat_J_m2": s.absorbed_heat,
        "radiated_heat_J_m2": s.radiated_heat,
    }


def station_state(s, earth_radius: float) -> dict:
    r = np.asarray(s.station_r, float)
    finite = bool(np.all(np.isfinite(r)))
    return {
        "t_s": s.t,
        "phase": s.phase,
        "swing_angle_deg": math.degrees(float(s.q[2])) if s.phase == "swing" and len(s.q) > 2 else None,
        "position_km": xyz_km(r),
        "velocity_m_s": xyz(s.station_v),
        "altitude_km": (float(np.hypot(*r)) - earth_radius) * KM if finite else None,
    }


def tether_links(s) -> dict:
    return {
        "t_s": s.t,
        "links": int(len(s.tension)),
        "nodes_km": [[float(x) * KM, float(y) * KM, 0.0] for x, y in np.asarray(s.nodes_r)],
        "angles_deg": [math.degrees(a) for a in np.asarray(s.q[2:], float)],
        "tension_N": [float(x) for x in np.asarray(s.tension)],
    }


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def sample_record(s) -> dict:
    """Every Sample field in SI units, arrays as (nested) lists; non-finite numbers as "nan", "inf", "-inf"."""
    out = {}
    for name, value in vars(s).items():
        if isinstance(value, np.ndarray):
            out[name] = _exact(value.tolist()) if not np.all(np.isfinite(value)) else value.tolist()
        elif isinstance(value, float):
            out[name] = value if math.isfinite(value) else str(value)
        else:
            out[name] = value
    return out


def _exact(x):
    if isinstance(x, list):
        return [_exact(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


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
    }
