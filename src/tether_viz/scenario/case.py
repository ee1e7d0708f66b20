"""Scenario files (TOML) -> validated, immutable ``Scenario`` objects.

Every key, its unit, default and allowed range is in ``schema.SCHEMA``: that table is the one place the
defaults are written down (README's scenario reference is generated from it). A missing key with no
default, an unknown key, a wrong type or a value out of range raises ``ScenarioError`` naming the file,
the key, the value and what is allowed.
"""

import math
import re
import tomllib
import dataclasses
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from types import MappingProxyType

import numpy as np
from typing import Any

from tether_viz.physics.conduction import TABLE1_LAYERS, Layer
from tether_viz.physics.materials import MATERIALS, Material
from tether_viz.scenario.keys import (
    DERIVED,
    LAYER_KEYS,
    MATERIAL_KEYS,
    SCHEMA,
    ScenarioError,
    all_keys,
    check_budget,
    read_table,
)
from tether_viz.scenario.text import text_problem


@dataclass(frozen=True)
class Scenario:
    """A validated case, in SI units. ``source`` is the file it came from; ``text`` its TOML text."""

    name: str
    description: str
    epoch: datetime
    mu: float
    earth_radius: float
    earth_shape: str  # "sphere" or "wgs84": what altitude is measured from (frames.Earth)
    earth_rotation: float
    j2: float
    orbit_altitude: float
    inclination: float  # rad
    raan: float  # rad
    argument_of_latitude: float  # rad
    station_mass: float
    capsule_mass: float
    capsule_diameter: float
    nose_radius: float
    capsule_cd: float | None  # None: Knudsen bridging
    capsule_cd_scale: float
    deorbit_isp: float  # s, of the retro burn the swing replaces
    tether_length: float
    tether_diameter: float  # m; the station's end of a tapered line
    capsule_end_diameter: float | None  # m, a tapered line's diameter at the capsule; None: uniform
    material: Material
    tether_model: str  # "rigid" or "elastic"
    damping_ratio: float
    links: int
    skin_friction: float
    drag_points_per_link: int
    accommodation: float
    tether_initial_temperature: float
    failure: str  # "none" or "break"
    cut_altitude: float | None  # m: the capsule drops the tether descending through it; None: never
    swing_start: float | None  # rad; None when the release state is given
    cut_angle: float  # rad, tether angle from the vertical at the cut (swing only)
    release_altitude: float | None
    release_speed: float | None
    release_flight_path_angle: float | None
    atmosphere: str
    density_scale: float
    space_weather: tuple[float, float, float]  # NRLMSIS (F10.7 sfu, 81-day F10.7 sfu, Ap)
    emissivity: float
    initial_temperature: float
    layers: tuple[Layer, ...]
    end_altitude: float
    max_time: float
    output_step: float
    rtol: float
    method: str
    stepping: str
    ensemble: int  # members of the run's ensemble ([run] ensemble; simulate() runs one, ensemble.run_ensemble all)
    source: str = "<scenario>"
    text: str = ""
    values: MappingProxyType = field(default_factory=lambda: MappingProxyType({}), compare=False)

    @property
    def tether_density(self) -> float:
        """Tether material density (kg/m³)."""
        return self.material.density_kg_m3

    @property
    def tensile_strength(self) -> float:
        """Room-temperature tensile strength of the tether (Pa)."""
        return self.material.tensile_strength_Pa

    @property
    def tether_mass(self) -> float:
        """Mass of the whole tether (kg); a tapered line's ρ (π/4) L (a² + a b + b²)/3, a and b its ends."""
        if self.tapered:
            a, b = self.capsule_end_diameter, self.tether_diameter
            return self.tether_density * math.pi / 4.0 * self.tether_length * (a * a + a * b + b * b) / 3.0
        return self.tether_density * math.pi * self.tether_diameter**2 / 4.0 * self.tether_length

    @property
    def tapered(self) -> bool:
        """True when the line's diameter changes from the station's end to the capsule's."""
        return self.capsule_end_diameter is not None and self.capsule_end_diameter != self.tether_diameter

    def _link_ends(self) -> np.ndarray:
        """(N+1,) the tapered line's diameter (m) at its nodes, the capsule's end first: linear in length."""
        n = self.links
        a, b = self.capsule_end_diameter, self.tether_diameter
        return a + (b - a) * np.arange(n + 1) / n

    @property
    def link_diameters(self) -> np.ndarray:
        """(N,) each link's mean diameter (m), the capsule's first: what its drag and heating see."""
        if not self.tapered:
            return np.full(self.links, self.tether_diameter)
        ends = self._link_ends()
        return 0.5 * (ends[:-1] + ends[1:])

    @property
    def link_sections(self) -> np.ndarray:
        """(N,) each link's mean section (m²): its mass and heat capacity per length."""
        if not self.tapered:
            return np.full(self.links, math.pi * self.tether_diameter**2 / 4.0)
        ends = self._link_ends()
        a, b = ends[:-1], ends[1:]
        return math.pi / 4.0 * (a * a + a * b + b * b) / 3.0

    @property
    def link_areas(self) -> np.ndarray:
        """(N,) each link's section at its thinnest end (m²): what carries its load."""
        if not self.tapered:
            return np.full(self.links, math.pi * self.tether_diameter**2 / 4.0)
        ends = self._link_ends()
        return math.pi * np.minimum(ends[:-1], ends[1:]) ** 2 / 4.0

    @property
    def link_masses(self) -> np.ndarray:
        """(N,) each link's mass (kg), lumped at its outer node."""
        if not self.tapered:
            return np.full(self.links, self.tether_mass / self.links if self.links else 0.0)
        return self.tether_density * (self.tether_length / self.links) * self.link_sections

    @property
    def link_stiffness(self) -> np.ndarray:
        """(N,) each link's axial stiffness EA (N); a tapered link's is E (π/4) a b, its ends' a and b (the
        springs of its sections in series)."""
        modulus = self.material.youngs_modulus_Pa
        if not self.tapered:
            return np.full(self.links, modulus * math.pi * self.tether_diameter**2 / 4.0)
        ends = self._link_ends()
        return modulus * math.pi / 4.0 * ends[:-1] * ends[1:]

    @property
    def three_d(self) -> bool:
        """True when the reentry runs the 3-D elastic model (elastic links, or an inclined or J2 bare capsule)."""
        return self.tether_model == "elastic" or self.links == 0 and (self.inclination != 0.0 or self.j2 != 0.0)

    @property
    def swing(self) -> bool:
        """True when the release state comes from the swing (not given directly)."""
        return self.swing_start is not None

    def __reduce__(self):
        # pickled (e.g. for worker processes) as its document, validated again when unpickled
        return from_dict, (self.document(), self.source, self.text)

    def document(self) -> dict:
        """The scenario's TOML document as given (a fresh, mutable copy; defaults not filled in)."""
        return {k: (dict(v) if isinstance(v, MappingProxyType) else v) for k, v in self.values.items()}

    def with_values(self, changes: dict[str, Any]) -> "Scenario":
        """Return a new scenario with dotted keys (``"tether.length_km"``) changed, validated again."""
        doc = self.document()
        for dotted, value in changes.items():
            table, _, key = dotted.rpartition(".")
            if table not in SCHEMA or key not in SCHEMA[table]:
                raise ScenarioError(self.source, dotted, f"unknown key; known keys: {', '.join(all_keys())}")
            (doc.setdefault(table, {}) if table else doc)[key] = value
        doc.setdefault("name", self.name)  # the copy keeps the name, not one made from the source below
        return from_dict(doc, source=f"{self.source} with {changes}", text=self.text)


SOLAR_ACTIVITY = {"low": (65.0, 65.0, 0.0), "moderate": (140.0, 140.0, 15.0), "high": (250.0, 250.0, 45.0)}
"""(F10.7, 81-day F10.7 (sfu), Ap) of the [atmosphere] solar_activity presets: ECSS-E-ST-10-04C (2008) Table 6-3,
long-term low, moderate and high activity, as implementations citing it give them (the standard's table itself was
not checked); the same as physics.msis.SOLAR_ACTIVITY, which is read only with pymsis."""


def _space_weather(atmosphere: dict) -> tuple[float, float, float]:
    """NRLMSIS's indices: the preset's, each overridden by its key when given."""
    preset = SOLAR_ACTIVITY[atmosphere["solar_activity"]]
    return tuple(
        preset[i] if atmosphere[k] is DERIVED else atmosphere[k] for i, k in enumerate(("f107_sfu", "f107a_sfu", "ap"))
    )


def _read_material(path: str, tether: dict) -> Material:
    """The tether's material with the file's overrides; "custom" needs every material key."""
    name = tether["material"]
    given = {k: tether[k] for k in MATERIAL_KEYS if tether[k] is not DERIVED}
    if name == "custom":
        missing = [k for k in MATERIAL_KEYS if k not in given]
        if missing:
            raise ScenarioError(
                path, f"tether.{missing[0]}", f'missing; material = "custom" needs {", ".join(MATERIAL_KEYS)}'
            )
    if "strength_retention" in given:
        given["strength_retention"] = _read_retention(path, given["strength_retention"])
    material = Material(name=name, **given) if name == "custom" else dataclasses.replace(MATERIALS[name], **given)
    start = tether["initial_temperature_K"]
    if start >= material.max_temperature_K:
        raise ScenarioError(
            path,
            "tether.initial_temperature_K",
            f"{start!r} K is at or above the fibre's limit, {material.max_temperature_K:g} K (max_temperature_K of "
            f"{name!r}): the line would start destroyed",
        )
    return material  # what the file does not set, the fibre's own


def _read_retention(path: str, value: list) -> tuple[tuple[float, float], ...]:
    key = "tether.strength_retention"
    pairs = []
    for i, item in enumerate(value):
        ok = (
            isinstance(item, list)
            and len(item) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in item)
        )
        if not ok or item[0] <= 0 or not 0 <= item[1] <= 1:
            raise ScenarioError(path, key, f"item {i} is {item!r}; each must be [temperature_K > 0, fraction in 0..1]")
        pairs.append((float(item[0]), float(item[1])))
    if not pairs:
        raise ScenarioError(path, key, "must list at least one [temperature_K, fraction] pair")
    if any(b[0] <= a[0] for a, b in zip(pairs, pairs[1:])):
        raise ScenarioError(path, key, "temperatures must increase from one pair to the next")
    return tuple(pairs)


def _read_layers(path: str, value: Any) -> tuple[Layer, ...]:
    if value is DERIVED:
        return TABLE1_LAYERS
    if not value:
        raise ScenarioError(path, "heat_shield.layers", "must list at least one layer")
    layers = []
    for i, item in enumerate(value):
        d = read_table(path, f"heat_shield.layers[{i}]", item, LAYER_KEYS)
        layers.append(Layer(d["material"], d["thickness_mm"] * 1e-3, d["conductivity_W_mK"], d["diffusivity_m2_s"]))
    return tuple(layers)


def _check_cut(path, teth: dict, run: dict, start: float) -> None:
    """[tether] cut_altitude_km, if given, lies between the end altitude and where the capsule starts (m), on a
    tethered capsule; a taper needs links too."""
    taper = teth["capsule_end_diameter_mm"]
    if taper is not DERIVED and teth["links"] == 0:
        raise ScenarioError(path, "tether.capsule_end_diameter_mm", f"{taper!r} needs a tether: [tether] links is 0")
    cut = teth["cut_altitude_km"]
    if cut is DERIVED:
        return
    if teth["links"] == 0:
        raise ScenarioError(path, "tether.cut_altitude_km", f"{cut!r} needs a tether: [tether] links is 0")
    if not run["end_altitude_km"] < cut < start / 1e3:
        raise ScenarioError(
            path,
            "tether.cut_altitude_km",
            f"{cut!r} must be above [run] end_altitude_km = {run['end_altitude_km']!r} and below the capsule's "
            f"altitude at the start of the reentry, {start / 1e3:.1f} km",
        )


def _parse_epoch(path: str, text: str) -> datetime:
    try:
        epoch = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise ScenarioError(
            path, "epoch", f"{text!r} is not an ISO 8601 date-time such as 2030-01-01T00:00:00Z"
        ) from None
    if epoch.tzinfo is None:
        epoch = epoch.replace(tzinfo=timezone.utc)
    if not 1971 <= epoch.year <= 2500:
        raise ScenarioError(path, "epoch", f"{text!r}: the year must be between 1971 and 2500")
    return epoch.astimezone(timezone.utc)


def from_dict(doc: Any, source: str = "<scenario>", text: str = "") -> Scenario:
    """Validate a parsed TOML document and return the ``Scenario``; raise ``ScenarioError`` if invalid."""
    path = source
    if not isinstance(doc, dict):
        raise ScenarioError(path, "", "a scenario must be a TOML document (a table of tables)")
    tables = [t for t in SCHEMA if t]
    top_keys = {k: v for k, v in doc.items() if not isinstance(v, dict) or k not in tables}
    for k, v in top_keys.items():
        if k in tables:
            raise ScenarioError(path, k, f"must be a table [{k}], got {type(v).__name__}")
        if k not in SCHEMA[""]:
            raise ScenarioError(path, k, f"unknown key or table; allowed: {', '.join(list(SCHEMA['']) + tables)}")
    top = read_table(path, "", top_keys, SCHEMA[""])
    t = {name: read_table(path, name, doc.get(name, {}), SCHEMA[name]) for name in tables}

    name = top["name"] if top["name"] is not DERIVED else Path(source).stem
    problem = text_problem(name) if top["name"] is DERIVED else ""
    if problem:
        raise ScenarioError(path, "name", f"missing, and the file's stem {name!r} {problem}; give a name")
    earth_radius = t["earth"]["radius_km"] * 1e3
    cap, teth, rel, run = t["capsule"], t["tether"], t["release"], t["run"]
    nose = cap["nose_radius_m"] if cap["nose_radius_m"] is not DERIVED else cap["diameter_m"] / 2.0

    given = [k for k in ("altitude_km", "speed_m_s", "flight_path_angle_deg") if k in doc.get("release", {})]
    if given:
        if {"swing_start_deg", "cut_angle_deg"} & set(doc.get("release", {})):
            raise ScenarioError(
                path,
                "release.swing_start_deg",
                "give either the swing (swing_start_deg, cut_angle_deg) or the release state "
                "(altitude_km, speed_m_s, flight_path_angle_deg), not both",
            )
        missing = [k for k in ("altitude_km", "speed_m_s", "flight_path_angle_deg") if k not in given]
        if missing:
            raise ScenarioError(
                path,
                f"release.{missing[0]}",
                "missing; a release state needs altitude_km, speed_m_s and flight_path_angle_deg together",
            )
        swing = None
    else:
        swing = math.radians(rel["swing_start_deg"])

    end_altitude = run["end_altitude_km"] * 1e3
    orbit_altitude = t["orbit"]["altitude_km"] * 1e3
    if orbit_altitude <= end_altitude:
        raise ScenarioError(
            path,
            "orbit.altitude_km",
            f"{t['orbit']['altitude_km']!r} must be above [run] end_altitude_km = {run['end_altitude_km']!r}",
        )
    if swing is not None:
        # The capsule starts below the centre of mass by its share of the tether.
        share = t["station"]["mass_kg"] / (t["station"]["mass_kg"] + cap["mass_kg"])
        capsule_start = orbit_altitude - share * teth["length_km"] * 1e3
        if capsule_start <= end_altitude:
            raise ScenarioError(
                path,
                "tether.length_km",
                f"{teth['length_km']!r} is too long for this orbit: the capsule "
                f"would release at {capsule_start / 1e3:.1f} km, not above [run] end_altitude_km = "
                f"{run['end_altitude_km']!r}; must be < "
                f"{(orbit_altitude - end_altitude) / share / 1e3:.1f} km",
            )
    elif rel["altitude_km"] * 1e3 <= end_altitude:
        raise ScenarioError(
            path,
            "release.altitude_km",
            f"{rel['altitude_km']!r} must be above [run] end_altitude_km = {run['end_altitude_km']!r}",
        )
    _check_cut(path, teth, run, capsule_start if swing is not None else rel["altitude_km"] * 1e3)
    if teth["model"] == "rigid" and teth["links"] > 0:
        for key, value in (("orbit.inclination_deg", t["orbit"]["inclination_deg"]), ("earth.j2", t["earth"]["j2"])):
            if value != 0.0:
                raise ScenarioError(
                    path,
                    key,
                    f"{value!r} needs the 3-D model: the rigid links move in the equatorial "
                    f'plane under a point mass; set [tether] model = "elastic" (or links = 0)',
                )
    drag = cap["drag"]
    hs = t["heat_shield"]
    layers = _read_layers(path, hs["layers"])
    check_budget(path, run, teth, layers)
    values = {k: MappingProxyType(dict(doc.get(k, {}))) for k in tables if k in doc}
    values.update({k: v for k, v in top_keys.items()})
    return Scenario(
        name=name,
        description=top["description"],
        epoch=_parse_epoch(path, top["epoch"]),
        mu=t["earth"]["mu_m3_s2"],
        earth_radius=earth_radius,
        earth_shape=t["earth"]["shape"],
        earth_rotation=t["earth"]["rotation_rad_s"],
        j2=t["earth"]["j2"],
        orbit_altitude=orbit_altitude,
        inclination=math.radians(t["orbit"]["inclination_deg"]),
        raan=math.radians(t["orbit"]["raan_deg"]),
        argument_of_latitude=math.radians(t["orbit"]["argument_of_latitude_deg"]),
        station_mass=t["station"]["mass_kg"],
        capsule_mass=cap["mass_kg"],
        capsule_diameter=cap["diameter_m"],
        nose_radius=nose,
        capsule_cd=None if drag == "bridging" else float(drag),
        capsule_cd_scale=cap["drag_scale"],
        deorbit_isp=cap["deorbit_isp_s"],
        tether_length=teth["length_km"] * 1e3,
        tether_diameter=teth["diameter_mm"] * 1e-3,
        capsule_end_diameter=None
        if teth["capsule_end_diameter_mm"] is DERIVED
        else teth["capsule_end_diameter_mm"] * 1e-3,
        material=_read_material(path, teth),
        tether_model=teth["model"],
        damping_ratio=teth["damping_ratio"],
        links=teth["links"],
        skin_friction=teth["skin_friction"],
        drag_points_per_link=teth["drag_points_per_link"],
        accommodation=teth["accommodation"],
        tether_initial_temperature=teth["initial_temperature_K"],
        failure=teth["failure"],
        cut_altitude=None if teth["cut_altitude_km"] is DERIVED else teth["cut_altitude_km"] * 1e3,
        swing_start=swing,
        cut_angle=math.radians(rel["cut_angle_deg"]),
        release_altitude=rel["altitude_km"] * 1e3 if swing is None else None,
        release_speed=rel["speed_m_s"] if swing is None else None,
        release_flight_path_angle=math.radians(rel["flight_path_angle_deg"]) if swing is None else None,
        atmosphere=t["atmosphere"]["model"],
        density_scale=t["atmosphere"]["density_scale"],
        space_weather=_space_weather(t["atmosphere"]),
        emissivity=hs["emissivity"],
        initial_temperature=hs["initial_temperature_K"],
        layers=layers,
        end_altitude=end_altitude,
        max_time=run["max_time_s"],
        output_step=run["output_step_s"],
        rtol=run["rtol"],
        method=run["method"],
        stepping=run["stepping"],
        ensemble=run["ensemble"],
        source=source,
        text=text,
        values=MappingProxyType(values),
    )


DEFAULT = {
    "name": "paper_20km_1mm",
    "description": "The paper's baseline: 20 km, 1 mm Zylon tether, 4 links, swing release from 45°",
    "tether": {"length_km": 20.0, "diameter_mm": 1.0},
}
"""The case run when no scenario file is given: the paper's baseline, every other key at its default
(scenarios/paper_20km_1mm.toml is the same case)."""


def default_scenario() -> Scenario:
    """The built-in default case (DEFAULT)."""
    return from_dict(DEFAULT, source="<built-in paper_20km_1mm>")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; raise ``ScenarioError`` naming the file and key if invalid."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "no such scenario file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(str(path), "", f"cannot be read ({err})") from None
    try:
        doc = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError) as err:  # ValueError: e.g. an integer too long to parse
        raise ScenarioError(str(path), toml_key(text, err), f"is not valid TOML ({err})") from None
    return from_dict(doc, source=str(path), text=text)


_TOML_AT = re.compile(r"\(at line (\d+), column (\d+)\)")
_TOML_KEY = re.compile(r"\s*([A-Za-z0-9_-]+(?:\s*\.\s*[A-Za-z0-9_-]+)*)\s*=")
_TOML_TABLE = re.compile(r"\s*\[\[?\s*([A-Za-z0-9_.-]+)\s*\]")


def toml_key(text: str, err: Exception) -> str:
    """The dotted key (its table's name first) of the line ``tomllib``'s error ``err`` points into, if the error
    is in the value of a ``key = value`` line (a character TOML does not allow there, such as NUL); else ""."""
    at = _TOML_AT.search(str(err))
    lines = text.split("\n")  # tomllib counts lines by "\n" only
    if not at or not 0 < int(at[1]) <= len(lines):
        return ""
    line = lines[int(at[1]) - 1]
    key = _TOML_KEY.match(line)
    if not key or key.end() >= int(at[2]):
        return ""
    tables = (_TOML_TABLE.match(above) for above in reversed(lines[: int(at[1]) - 1]))
    table = next((m[1] for m in tables if m), "")
    dotted = re.sub(r"\s+", "", key[1])
    return f"{table}.{dotted}" if table else dotted
