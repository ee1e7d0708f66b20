"""Human names, with units, of scenario keys, output columns and series: what figures put on their axes,
legends and titles instead of raw keys ("tether.length_km" -> "tether length (km)"); and the round tick values
the viewer's plots and the .rrd's figures put on their axes (``nice_ticks``, ``tick_labels``)."""

import math
import numbers

import numpy as np

QUANTITIES = {
    # scenario keys: (name, unit shown, factor from the stored value to that unit)
    "earth.mu_m3_s2": ("gravitational parameter μ", "m³/s²", 1.0),
    "earth.radius_km": ("Earth radius", "km", 1.0),
    "earth.rotation_rad_s": ("Earth rotation rate", "rad/s", 1.0),
    "orbit.altitude_km": ("orbit altitude", "km", 1.0),
    "station.mass_kg": ("station mass", "kg", 1.0),
    "capsule.mass_kg": ("capsule mass", "kg", 1.0),
    "capsule.diameter_m": ("capsule diameter", "m", 1.0),
    "capsule.nose_radius_m": ("capsule nose radius", "m", 1.0),
    "capsule.drag": ("capsule drag coefficient", "", 1.0),
    "capsule.drag_scale": ("capsule drag scale", "", 1.0),
    "tether.length_km": ("tether length", "km", 1.0),
    "tether.diameter_mm": ("tether diameter", "mm", 1.0),
    "tether.density_kg_m3": ("tether density", "kg/m³", 1.0),
    "tether.links": ("tether links", "", 1.0),
    "tether.skin_friction": ("tether skin-friction coefficient", "", 1.0),
    "tether.drag_points_per_link": ("Gauss points per link", "", 1.0),
    "tether.material": ("tether material", "", 1.0),
    "tether.tensile_strength_Pa": ("tether tensile strength", "GPa", 1e-9),
    "tether.youngs_modulus_Pa": ("tether Young's modulus", "GPa", 1e-9),
    "tether.specific_heat_J_kgK": ("tether specific heat", "J/(kg K)", 1.0),
    "tether.emissivity": ("tether emissivity", "", 1.0),
    "tether.max_temperature_K": ("tether temperature limit", "K", 1.0),
    "tether.strength_retention": ("tether strength retention", "", 1.0),
    "tether.accommodation": ("tether thermal accommodation coefficient", "", 1.0),
    "tether.initial_temperature_K": ("tether initial temperature", "K", 1.0),
    "tether.failure": ("tether failure model", "", 1.0),
    "release.swing_start_deg": ("swing start angle", "deg", 1.0),
    "release.cut_angle_deg": ("tether cut angle", "deg", 1.0),
    "release.altitude_km": ("release altitude", "km", 1.0),
    "release.speed_m_s": ("release speed", "m/s", 1.0),
    "release.flight_path_angle_deg": ("release flight path angle", "deg", 1.0),
    "atmosphere.density_scale": ("atmospheric density scale", "", 1.0),
    "heat_shield.emissivity": ("heat-shield emissivity", "", 1.0),
    "heat_shield.initial_temperature_K": ("heat-shield initial temperature", "K", 1.0),
    "run.end_altitude_km": ("end altitude", "km", 1.0),
    "run.max_time_s": ("maximum simulated time", "s", 1.0),
    "run.output_step_s": ("output step", "s", 1.0),
    "run.rtol": ("integrator relative tolerance", "", 1.0),
    # output columns of studies and dispersions
    "links": ("tether links", "", 1.0),
    "peak_heat_flux_W_m2": ("peak heat flux", "MW/m²", 1e-6),
    "peak_surface_temperature_K": ("peak surface temperature", "K", 1.0),
    "beta_equiv_kg_m2": ("equivalent ballistic coefficient", "kg/m²", 1.0),
    "min_tether_safety_factor": ("minimum tether safety factor", "", 1.0),
    "min_tether_hot_safety_factor": ("minimum tether safety factor at temperature", "", 1.0),
    "peak_tether_stress_Pa": ("peak tether stress", "GPa", 1e-9),
    "peak_tether_temperature_K": ("peak tether temperature", "K", 1.0),
    "peak_heat_flux_altitude_km": ("altitude of the peak heat flux", "km", 1.0),
    "tether_material": ("tether material", "", 1.0),
    "tether_failure": ("tether failure model", "", 1.0),
    "tether_tensile_strength_Pa": ("tether tensile strength", "GPa", 1e-9),
    "tether_max_temperature_K": ("tether temperature limit", "K", 1.0),
    "first_break_time_s": ("time of the first break", "s", 1.0),
    "first_break_altitude_km": ("capsule altitude at the first break", "km", 1.0),
    "first_break_link": ("first link to break", "", 1.0),
    "first_break_cause": ("cause of the first break", "", 1.0),
    "last_break_time_s": ("time of the last break", "s", 1.0),
    "last_break_altitude_km": ("capsule altitude at the last break", "km", 1.0),
    "last_break_link": ("last link to break", "", 1.0),
    "last_break_cause": ("cause of the last break", "", 1.0),
    "tether_length_at_end_km": ("tether length left at the end", "km", 1.0),
    "required_strength_Pa": ("required tensile strength", "GPa", 1e-9),
    "required_heated_strength_Pa": ("required room-temperature strength, weakening with heat", "GPa", 1e-9),
    "required_temperature_limit_K": ("required temperature limit", "K", 1.0),
    "tether_mass_kg": ("tether mass", "kg", 1.0),
    "flight_time_s": ("flight time from release", "s", 1.0),
    "downrange_km": ("ground track to end altitude", "km", 1.0),
    "end_longitude_deg": ("longitude at end altitude", "deg", 1.0),
    "end_latitude_deg": ("latitude at end altitude", "deg", 1.0),
    "release_longitude_deg": ("release longitude", "deg", 1.0),
    "release_latitude_deg": ("release latitude", "deg", 1.0),
    "tether_would_break_altitude_km": ("altitude where the tether breaks", "km", 1.0),
    "release_altitude_km": ("release altitude", "km", 1.0),
    "release_speed_m_s": ("release speed", "m/s", 1.0),
    "release_flight_path_angle_deg": ("release flight path angle", "deg", 1.0),
    "heat_flux_decrease_pct": ("decrease of peak heat flux", "%", 1.0),
    "surface_temperature_decrease_pct": ("decrease of peak surface temperature", "%", 1.0),
    "equivalent_mass_decrease_pct": ("equivalent capsule mass decrease", "%", 1.0),
    "equivalent_diameter_increase_pct": ("equivalent capsule diameter increase", "%", 1.0),
    # time series (SI as stored in a Result)
    "t": ("time since release", "s", 1.0),
    "altitude": ("altitude", "km", 1e-3),
    "speed": ("inertial speed", "km/s", 1e-3),
    "relative_speed": ("speed relative to the air", "km/s", 1e-3),
    "heat_flux": ("heat flux", "MW/m²", 1e-6),
    "surface_temperature": ("surface temperature", "K", 1.0),
}
"""Scenario key or output column -> (name, unit, factor); see quantity() for keys not listed."""

UNIT_SUFFIXES = (
    ("_kg_m3", "kg/m³"),
    ("_kg_m2", "kg/m²"),
    ("_W_m2", "W/m²"),
    ("_J_m2", "J/m²"),
    ("_m3_s2", "m³/s²"),
    ("_m2_s", "m²/s"),
    ("_W_mK", "W/(m K)"),
    ("_rad_s", "rad/s"),
    ("_m_s", "m/s"),
    ("_km", "km"),
    ("_mm", "mm"),
    ("_kg", "kg"),
    ("_deg", "deg"),
    ("_pct", "%"),
    ("_Pa", "Pa"),
    ("_m", "m"),
    ("_s", "s"),
    ("_K", "K"),
    ("_N", "N"),
    ("_J", "J"),
)
"""A key's unit suffix (as the scenario and outputs spell them) and the unit it stands for, longest first."""


def quantity(key: str) -> tuple[str, str, float]:
    """(name, unit, factor from the stored value to the unit) of a scenario key or output column.

    Listed keys come from QUANTITIES; ``untethered_X`` and ``unbreakable_X`` are X of a study's untethered
    and unbreakable twins; any other key is read as words (dots and underscores as spaces) with its unit
    suffix as the unit: "capsule.drag_scale" -> "capsule drag scale", "capsule.flap_angle_deg" -> "capsule
    flap angle" in deg.
    """
    if key in QUANTITIES:
        return QUANTITIES[key]
    if key.startswith("untethered_"):
        name, unit, factor = quantity(key.removeprefix("untethered_"))
        return f"untethered {name}", unit, factor
    if key.startswith("unbreakable_"):
        name, unit, factor = quantity(key.removeprefix("unbreakable_"))
        return f"{name}, unbreakable tether", unit, factor
    stem, unit = key, ""
    for suffix, u in UNIT_SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            stem, unit = key.removesuffix(suffix), u
            break
    return stem.replace(".", " ").replace("_", " "), unit, 1.0


def label(key: str) -> str:
    """Axis label of a key: its name with the unit in brackets, e.g. "tether length (km)"."""
    name, unit, _ = quantity(key)
    return f"{name} ({unit})" if unit else name


def scaled(key: str, value):
    """A stored value (a number or an array) of key in the unit of its label; anything else unchanged."""
    factor = quantity(key)[2]
    if isinstance(value, (numbers.Real, np.ndarray)) and not isinstance(value, bool):
        return value * factor
    return value


def value_text(key: str, value) -> str:
    """One value of a key for a title or legend, e.g. "tether length = 20 km"; a value that is text ``plain``."""
    name, unit, _ = quantity(key)
    v = scaled(key, value)
    if isinstance(v, numbers.Real) and not isinstance(v, bool):
        return f"{name} = {v:g} {unit}".rstrip()
    return f"{name} = {plain(str(v))}"


def plain(text: str) -> str:
    """Text from a file (a name, a string value) for a matplotlib title or legend, drawn as it is: its "$" escaped,
    so that a pair of them is not read as mathtext (which raises on what it cannot parse).

    >>> plain("$5 or $6")
    '\\\\$5 or \\\\$6'
    """
    return text.replace("$", r"\$")


def longitude_text(lon_deg: float) -> str:
    """A longitude (deg, any number of turns) as wrapped east/west degrees: 178 -> "178°E", 182 -> "178°W"."""
    w = (float(lon_deg) + 180.0) % 360.0 - 180.0
    w = round(w, 9)  # tick positions such as 180.10000000000002
    if w in (0.0, -180.0):
        return "0°" if w == 0.0 else "180°"
    return f"{abs(w):g}°{'E' if w > 0 else 'W'}"


def latitude_text(lat_deg: float) -> str:
    """A latitude (deg) as north/south degrees: 12.5 -> "12.5°N", -3 -> "3°S", 0 -> "0°"."""
    w = round(float(lat_deg), 9)
    return "0°" if w == 0.0 else f"{abs(w):g}°{'N' if w > 0 else 'S'}"


def nice_ticks(lo: float, hi: float, most: int = 6) -> np.ndarray:
    """Round tick values (steps of 1, 2, 2.5 or 5 × 10^k) inside [lo, hi]: at least 3 and at most `most`."""
    if not hi > lo:
        return np.array([lo])
    prev = np.array([lo, hi])
    for k in range(int(math.floor(math.log10(hi - lo))) + 1, -12, -1):
        for m in (5, 2.5, 2, 1):
            step = m * 10.0**k
            ticks = np.arange(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1) * step
            if len(ticks) > most:
                return prev
            prev = ticks
            if len(ticks) >= 4:
                return ticks
    return prev


def tick_labels(ticks: np.ndarray) -> list[str]:
    """The ticks as text with just the decimals their step needs (one more for a step of 2.5 × 10^k)."""
    step = float(np.min(np.diff(ticks))) if len(ticks) > 1 else 1.0
    e = math.floor(math.log10(step) + 1e-9)
    dec = max(0, -e + (round(step / 10.0**e, 6) not in (1, 2, 5)))
    return [f"{t + 0.0:.{dec}f}" for t in np.round(ticks, dec)]
