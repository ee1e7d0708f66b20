"""Samples, events and the immutable Result of a run (SI units, inertial frame I, node 0 = capsule)."""

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from enum import Enum
from types import MappingProxyType

import numpy as np


@dataclass(frozen=True)
class Sample:
    """The state of the run at one time.

    t (s from the start of the run), phase ("swing" or "reentry"); q, q_dot: (N+2,) generalised
    coordinates [R, θ, α_1..α_N] and rates (during the swing every α is the rigid tether's angle; for the
    elastic model R, θ about Earth's axis and the links' angles in the capsule's orbital plane, rates of
    the angles NaN); nodes_r, nodes_v: (N+1, 3) positions (m) and velocities (m/s) of the capsule and the
    tether masses in the inertial frame (z along Earth's axis; z = 0 for the rigid model; during the
    swing, points along the rigid tether); station_r, station_v: (3,) the station (after release, on its
    Kepler orbit; NaN when the release state was given directly); altitude (m); latitude and longitude
    (rad, geocentric, Earth-fixed: the Earth rotation angle at the scenario's epoch plus Ω t); speed
    (inertial, m/s), relative_speed (to the atmosphere, m/s), flight_path_angle (inertial, rad); drag
    on the capsule (N), tether_force on the capsule (N) and tether_drag, its component along the
    capsule's drag (N, paper eq. B3); density at the capsule (kg/m³); tension (N,) in each link (N); knudsen and cd
    of the capsule; heat_flux (Sutton–Graves, W/m²); energy (J) and angular_momentum (kg m²/s) of the
    phase's system (capsule + station in the swing, capsule + tether after release; for the elastic model
    the component along Earth's axis); earth_angle: the angle (rad) from the inertial x axis to the
    prime meridian, the Earth rotation angle at the epoch (IERS 2010) plus Ω t; temperature: (n_depth,) heat-shield
    profile at the depths ``Result.depth`` (K; node 0 the surface); absorbed_heat and radiated_heat: convective heat
    absorbed by and radiated from the stagnation point since release (J/m²). Per link (N,): tether_temperature, its
    hottest drag point (K; NaN once broken); tether_load, the force at its inner end (N; at link 1 the
    force the tether exerts on the capsule); tether_strength_use, that load over the strength left at
    that temperature (inf once none is left); link_broken; tether_strain, (|Δr| − ℓ)/ℓ (negative: slack;
    0 for rigid links). After a break the links gone keep their
    place in the arrays, with NaN positions and angles and zero tension.
    """

    t: float
    phase: str
    q: np.ndarray
    q_dot: np.ndarray
    nodes_r: np.ndarray
    nodes_v: np.ndarray
    station_r: np.ndarray
    station_v: np.ndarray
    altitude: float
    latitude: float
    longitude: float
    speed: float
    relative_speed: float
    flight_path_angle: float
    drag: float
    tether_force: float
    tether_drag: float
    density: float
    tension: np.ndarray
    knudsen: float
    cd: float
    heat_flux: float
    energy: float
    angular_momentum: float
    earth_angle: float
    temperature: np.ndarray
    absorbed_heat: float
    radiated_heat: float
    tether_temperature: np.ndarray
    tether_load: np.ndarray
    tether_strength_use: np.ndarray
    link_broken: np.ndarray
    tether_strain: np.ndarray

    @classmethod
    def of(cls, values: dict) -> "Sample":
        """The Sample with these values of all its fields (the simulator's fast path: a frozen dataclass's
        ``__init__`` sets each of its 33 fields through ``object.__setattr__``, 7 µs a sample)."""
        if values.keys() != _SAMPLE_FIELDS:
            raise TypeError(f"Sample.of needs exactly the fields {sorted(_SAMPLE_FIELDS)}")
        sample = object.__new__(cls)
        sample.__dict__.update(values)
        return sample

    @property
    def surface_temperature(self) -> float:
        """Heat-shield surface temperature (K)."""
        return float(self.temperature[0])

    @property
    def back_face_temperature(self) -> float:
        """Temperature of the heat shield's adiabatic back face (K)."""
        return float(self.temperature[-1])


SERIES = tuple(f.name for f in fields(Sample))


class Stop(str, Enum):
    """Why an integration ended: the run's stop reasons, and the two that end a phase only."""

    END_ALTITUDE = "end altitude"
    GROUND = "ground"
    TIME_LIMIT = "time limit"
    INTEGRATOR_FAILURE = "integrator failure"
    INTERRUPTED = "interrupted"
    RELEASE = "release"  # the swing's end: the reentry follows
    REFRESH = "refresh"  # a segment's end: the atmosphere's table is made anew where the capsule is
    TETHER_BREAK = "tether break"  # a link broke: the reentry goes on with the links left
    TETHER_CUT = "tether cut"  # the capsule let the tether go at [tether] cut_altitude_km: it goes on alone

    @property
    def message(self) -> str:
        """The sentence a user reads for this reason."""
        return _STOP_MESSAGES[self]


_STOP_MESSAGES = {
    Stop.END_ALTITUDE: "the capsule reached the end altitude",
    Stop.GROUND: "the capsule or the tether reached the ground",
    Stop.TIME_LIMIT: "the simulated time reached [run] max_time_s",
    Stop.INTEGRATOR_FAILURE: "the integrator failed",
    Stop.INTERRUPTED: "the run was interrupted",
    Stop.RELEASE: "the tether was cut at the station",
    Stop.REFRESH: "the atmosphere's table was refreshed",
    Stop.TETHER_BREAK: "a tether link broke",
    Stop.TETHER_CUT: "the capsule let the tether go",
}


_SAMPLE_FIELDS = frozenset(f.name for f in fields(Sample))


@dataclass(frozen=True)
class Summary(Mapping):
    """What a run comes to, in named and typed fields; read like a mapping (``summary["flight_time_s"]``).

    Units are in the names (SI where they are not). None: not defined for this run (no swing, no tether, no
    peak, an interrupted run). ``to_json`` gives strict JSON (infinities as null).
    """

    scenario: str
    links: int
    tether_length_km: float
    tether_diameter_mm: float
    tether_mass_kg: float
    swing_duration_s: float | None
    release_time_s: float | None
    release_altitude_km: float | None
    release_speed_m_s: float | None
    release_relative_speed_m_s: float | None
    release_flight_path_angle_deg: float | None
    station_perigee_km: float | None
    station_apogee_km: float | None
    capsule_perigee_km: float | None  # of the capsule's orbit after the cut: the entry perigee
    deorbit_delta_v_m_s: float | None  # the retro burn from the orbit to that perigee, which the swing replaces
    deorbit_propellant_kg: float | None  # that burn's propellant at [capsule] deorbit_isp_s
    deorbit_saving_kg: float | None  # the propellant less the tether's mass
    peak_heat_flux_W_m2: float | None
    peak_heat_flux_time_s: float | None
    peak_heat_flux_altitude_km: float | None
    flight_time_s: float | None
    end_altitude_km: float | None
    end_speed_m_s: float | None
    peak_surface_temperature_K: float | None
    peak_back_face_temperature_K: float | None
    absorbed_heat_J_m2: float | None
    beta_equiv_kg_m2: float | None
    tether_material: str | None
    tether_failure: str | None
    min_tether_safety_factor: float | None  # room-temperature strength × area / peak load
    min_tether_hot_safety_factor: float | None  # with the strength left at the link's temperature
    peak_tether_tension_N: float | None
    peak_attachment_load_N: float | None  # the force the tether exerts on the capsule
    peak_tether_load_N: float | None  # at any link's inner end
    peak_tether_stress_Pa: float | None
    peak_tether_temperature_K: float | None
    peak_tether_temperature_time_s: float | None
    peak_tether_temperature_altitude_km: float | None  # of the hottest point
    peak_tether_recession_mm: float | None  # the most diameter any point has burnt away
    tether_first_break_time_s: float | None  # of the first link to break
    tether_first_break_altitude_km: float | None
    tether_first_break_point_altitude_km: float | None
    tether_first_break_link: int | None
    tether_first_break_cause: str | None
    tether_break_time_s: float | None  # of the last link to break
    tether_break_altitude_km: float | None  # of the capsule then
    tether_break_point_altitude_km: float | None
    tether_break_link: int | None
    tether_break_cause: str | None  # "tension", "temperature" or "" (intact)
    tether_would_break_time_s: float | None  # the first break crossing, also for an unbreakable tether
    tether_would_break_altitude_km: float | None
    tether_would_break_link: int | None
    tether_would_break_cause: str | None
    tether_length_at_end_km: float | None
    tether_cut_time_s: float | None  # when the capsule let the tether go ([tether] cut_altitude_km)
    tether_cut_altitude_km: float | None
    tether_slack_fraction: float | None  # share of attached link-samples below 120 km that are slack
    max_tether_strain: float | None  # elastic model: largest (|Δr| − ℓ)/ℓ in the samples
    stop_reason: str  # a Stop value
    stop_message: str
    max_energy_change_rel: float | None
    max_angular_momentum_change_rel: float | None

    def __getitem__(self, key):
        if key not in _SUMMARY_KEYS:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(_SUMMARY_KEYS)

    def __len__(self):
        return len(_SUMMARY_KEYS)

    def to_json(self) -> dict:
        """The fields as plain JSON values: numpy scalars as numbers, infinities and NaN as null."""
        out = {}
        for k in _SUMMARY_KEYS:
            v = getattr(self, k)
            if hasattr(v, "item"):
                v = v.item()
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            out[k] = v
        return out

    @classmethod
    def from_mapping(cls, values) -> "Summary":
        """A Summary from a mapping (a recording's JSON): keys it lacks are None, keys it does not know dropped."""
        return cls(**{k: values.get(k) for k in _SUMMARY_KEYS})


_SUMMARY_KEYS = tuple(f.name for f in fields(Summary))


@dataclass(frozen=True)
class Event:
    """A moment of the run: kind is "swing_start", "release", "tether_break", "tether_cut", "peak_heat_flux" or
    "end"."""

    t: float
    kind: str
    detail: str = ""


@dataclass(frozen=True, eq=False)
class Result:
    """A finished run: one read-only array per Sample field (first axis time), events, summary.

    ``series[name]`` holds each Sample field stacked over time, e.g. ``series["nodes_r"]`` is
    (n_t, N+1, 2) and ``series["temperature"]`` (n_t, n_depth); ``phase`` is an array of str. Attribute
    access works too: ``result.altitude``, and ``surface_temperature``/``back_face_temperature``.
    ``ensemble``: for the unperturbed member of an ensemble ([run] ensemble > 1), the statistics over all its
    members (``stats.ensemble_statistics``: members, mean, std, min, max, count); None for a single run.
    """

    scenario: object
    series: MappingProxyType
    events: tuple
    summary: MappingProxyType
    depth: np.ndarray  # (n_depth,) depths of the heat-shield profile (m)
    ensemble: dict | None = None

    def __getattr__(self, name):
        try:
            return self.__dict__["series"][name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def surface_temperature(self) -> np.ndarray:
        return self.series["temperature"][:, 0]

    @property
    def back_face_temperature(self) -> np.ndarray:
        return self.series["temperature"][:, -1]

    def __reduce__(self):  # mapping proxies do not pickle: rebuild from plain dicts
        return _rebuild, (self.scenario, dict(self.series), self.events, self.summary, self.depth, self.ensemble)

    @property
    def stop_reason(self) -> str:
        return self.summary["stop_reason"]

    def event_time(self, kind: str) -> float | None:
        """Time (s) of the first event of this kind, or None."""
        return next((e.t for e in self.events if e.kind == kind), None)


def _readonly(a) -> np.ndarray:
    a = np.asarray(a)
    a.flags.writeable = False
    return a


def _summary(summary) -> Summary:
    return summary if isinstance(summary, Summary) else Summary.from_mapping(summary)


def _rebuild(scenario, series, events, summary, depth, ensemble=None) -> Result:
    return Result(
        scenario,
        MappingProxyType({k: _readonly(v) for k, v in series.items()}),
        tuple(events),
        _summary(summary),
        _readonly(depth),
        ensemble,
    )


def build_result(scenario, samples: list[Sample], events: list[Event], summary, depth, ensemble=None) -> Result:
    """Stack the samples into read-only arrays and return the Result (``ensemble``: its members' statistics)."""
    series = {}
    for name in SERIES:
        values = [getattr(s, name) for s in samples]
        series[name] = _readonly(np.array(values) if values else np.empty(0))
    return Result(
        scenario,
        MappingProxyType(series),
        tuple(events),
        _summary(summary),
        _readonly(np.array(depth, float)),
        ensemble,
    )
