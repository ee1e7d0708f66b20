"""What a run comes to: its Summary, derived from the samples, the release, the peak and the tether state."""

from dataclasses import dataclass

import numpy as np

from tether_viz.physics import ballistic as analysis
from tether_viz.physics import orbits
from tether_viz.run.result import Stop, Summary


def summarise(
    scenario, samples: list, release: dict, peak, stop: Stop, detail: str, tether, breaks: list, cut: dict
) -> Summary:
    """The Summary of a run: its scenario, its samples, the release (``sample``, ``station_apsides``,
    ``capsule_apsides``, ``swing_duration``), the peak heat flux (t, W/m², the capsule's altitude m) or None, why it
    stopped, the TetherState, the breaks in their order (dicts of time, altitude, link, cause, point_altitude; empty
    if none) and the cut (time, altitude; empty if the tether stayed on)."""
    rel = release.get("sample")
    reentry = [s for s in samples if s.phase == "reentry"]
    apsis = release.get("station_apsides")
    series = {
        k: np.array([getattr(s, k) for s in reentry])
        for k in ("altitude", "density", "relative_speed", "drag", "tether_drag", "t")
    }
    beta = (
        analysis.beta_equiv(
            scenario.capsule_mass,
            series["altitude"],
            series["density"],
            series["relative_speed"],
            series["drag"],
            series["tether_drag"],
            low=max(scenario.end_altitude, analysis.HYPERSONIC_BOTTOM_M),
        )
        if reentry
        else None
    )
    tether = _tether_summary(scenario, samples, tether, breaks, cut) if scenario.links else dict.fromkeys(TETHER_KEYS)
    return Summary(
        **{
            "scenario": scenario.name,
            "links": scenario.links,
            "tether_length_km": scenario.tether_length / 1e3,
            "tether_diameter_mm": scenario.tether_diameter * 1e3,
            "tether_mass_kg": scenario.tether_mass,
            "swing_duration_s": release.get("swing_duration"),
            "release_time_s": rel.t if rel else None,
            "release_altitude_km": rel.altitude / 1e3 if rel else None,
            "release_speed_m_s": rel.speed if rel else None,
            "release_relative_speed_m_s": rel.relative_speed if rel else None,
            "release_flight_path_angle_deg": float(np.degrees(rel.flight_path_angle)) if rel else None,
            "station_perigee_km": (apsis[0] - scenario.earth_radius) / 1e3 if apsis else None,
            "station_apogee_km": (apsis[1] - scenario.earth_radius) / 1e3 if apsis else None,
            **_deorbit(scenario, release.get("capsule_apsides")),
            "peak_heat_flux_W_m2": peak[1] if peak else None,
            "peak_heat_flux_time_s": peak[0] if peak else None,
            "peak_heat_flux_altitude_km": peak[2] / 1e3 if peak else None,
            "flight_time_s": samples[-1].t - rel.t if rel and samples else None,
            "end_altitude_km": samples[-1].altitude / 1e3 if samples else None,
            "end_speed_m_s": samples[-1].speed if samples else None,
            "peak_surface_temperature_K": max(s.surface_temperature for s in samples) if samples else None,
            "peak_back_face_temperature_K": max(s.back_face_temperature for s in samples) if samples else None,
            "absorbed_heat_J_m2": samples[-1].absorbed_heat if samples else None,
            "beta_equiv_kg_m2": beta,
            **tether,
            "stop_reason": stop.value,
            "stop_message": stop.message + (f": {detail}" if detail else ""),
            "max_energy_change_rel": _max_change([s.energy for s in reentry]),
            "max_angular_momentum_change_rel": _max_change([s.angular_momentum for s in reentry]),
        }
    )


def _deorbit(scenario, apsis) -> dict:
    """The de-orbit the swing replaces: the capsule's perigee after the cut, the tangential retro burn from the
    centre of mass's circular orbit down to that perigee, its propellant for the capsule's mass at the scenario's
    specific impulse, and that propellant less the tether's mass. None without a swing."""
    if apsis is None:
        return dict.fromkeys(
            ("capsule_perigee_km", "deorbit_delta_v_m_s", "deorbit_propellant_kg", "deorbit_saving_kg")
        )
    dv = orbits.retro_burn_delta_v(scenario.mu, scenario.earth_radius + scenario.orbit_altitude, apsis[0])
    propellant = orbits.propellant_mass(scenario.capsule_mass, dv, scenario.deorbit_isp)
    return {
        "capsule_perigee_km": (apsis[0] - scenario.earth_radius) / 1e3,
        "deorbit_delta_v_m_s": dv,
        "deorbit_propellant_kg": propellant,
        "deorbit_saving_kg": propellant - (scenario.tether_mass if scenario.links else 0.0),
    }


TETHER_KEYS = (
    "tether_material",
    "tether_failure",
    "min_tether_safety_factor",
    "min_tether_hot_safety_factor",
    "peak_tether_tension_N",
    "peak_attachment_load_N",
    "peak_tether_load_N",
    "peak_tether_stress_Pa",
    "peak_tether_temperature_K",
    "peak_tether_temperature_time_s",
    "peak_tether_temperature_altitude_km",
    "peak_tether_recession_mm",
    "tether_first_break_time_s",
    "tether_first_break_altitude_km",
    "tether_first_break_point_altitude_km",
    "tether_first_break_link",
    "tether_first_break_cause",
    "tether_break_time_s",
    "tether_break_altitude_km",
    "tether_break_point_altitude_km",
    "tether_break_link",
    "tether_break_cause",
    "tether_would_break_time_s",
    "tether_would_break_altitude_km",
    "tether_would_break_link",
    "tether_would_break_cause",
    "tether_length_at_end_km",
    "tether_cut_time_s",
    "tether_cut_altitude_km",
    "tether_slack_fraction",
    "max_tether_strain",
)
"""Summary keys of the tether (absent for the bare capsule)."""


def _tether_summary(scenario, samples: list, ts, breaks: list, cut: dict) -> dict:
    """The tether's loads, temperatures and breaks, resolved on the integrator's steps (TetherState)."""
    area = float(np.min(scenario.link_areas))  # the thinnest section: a tapered line's stress is quoted there
    would = ts.would_break
    first, last = (breaks[0], breaks[-1]) if breaks else ({}, {})
    rel = next((s for s in samples if s.phase == "reentry"), None)
    km = lambda m: None if m is None else m / 1e3  # noqa: E731
    return {
        "tether_material": scenario.material.name,
        "tether_failure": scenario.failure,
        "min_tether_safety_factor": (scenario.tensile_strength * area / ts.peak_load if ts.peak_load > 0 else np.inf)
        if rel
        else None,
        "min_tether_hot_safety_factor": (1.0 / ts.peak_use if ts.peak_use > 0 else np.inf) if rel else None,
        "peak_tether_tension_N": ts.peak_tension if rel else None,
        "peak_attachment_load_N": ts.peak_attachment_load if rel else None,
        "peak_tether_load_N": ts.peak_load if rel else None,
        "peak_tether_stress_Pa": ts.peak_load / area if rel else None,
        "peak_tether_temperature_K": ts.peak_temperature if rel else None,
        "peak_tether_temperature_time_s": ts.peak_temperature_time,
        "peak_tether_temperature_altitude_km": km(ts.peak_temperature_altitude),
        "peak_tether_recession_mm": ts.peak_recession * 1e3 if rel else None,
        **{
            f"tether_{which}_{key}": value
            for which, brk in (("first_break", first), ("break", last))
            for key, value in (
                ("time_s", brk.get("time")),
                ("altitude_km", km(brk.get("altitude"))),
                ("point_altitude_km", km(brk.get("point_altitude"))),
                ("link", brk.get("link")),
                ("cause", brk.get("cause", "")),
            )
        },
        "tether_would_break_time_s": would.t if would else None,
        "tether_would_break_altitude_km": would.altitude / 1e3 if would else None,
        "tether_would_break_link": would.link if would else None,
        "tether_would_break_cause": would.cause if would else "",
        "tether_length_at_end_km": ts.intact * scenario.tether_length / scenario.links / 1e3,
        "tether_cut_time_s": cut.get("time"),
        "tether_cut_altitude_km": km(cut.get("altitude")),
        **_slack(scenario, samples),
    }


SLACK_BELOW_M = 120e3
"""Altitude (m) below which the tether's slack share is counted: the entry interface."""


def _slack(scenario, samples: list) -> dict:
    """The share of attached link-samples below SLACK_BELOW_M that are slack (a rigid link pushing, an elastic
    one shorter than its natural length) and the elastic line's largest strain."""
    low = [s for s in samples if s.phase == "reentry" and s.altitude < SLACK_BELOW_M]
    if not low:
        return {"tether_slack_fraction": None, "max_tether_strain": None}
    attached = np.array([~s.link_broken for s in low])
    if scenario.tether_model == "elastic":
        slack = np.array([s.tether_strain < 0 for s in low])
        strain = np.concatenate([s.tether_strain[~s.link_broken] for s in samples if s.phase == "reentry"])
        top = float(np.max(strain)) if strain.size else None
    else:
        slack, top = np.array([s.tension < 0 for s in low]), None
    n = attached.sum()
    return {"tether_slack_fraction": float((slack & attached).sum() / n) if n else None, "max_tether_strain": top}


def _max_change(values) -> float | None:
    """Largest relative change of a conserved quantity over the series, relative to its first value."""
    if len(values) < 2:
        return None
    v = np.asarray(values)
    return float(np.max(np.abs(v - v[0])) / abs(v[0]))


@dataclass(frozen=True)
class KeyDoc:
    """What one summary key means: its group in the printed summary, the name and unit it is printed with
    (``factor`` turns the stored value, in the key's own unit, into that one) and its meaning."""

    key: str
    group: str
    name: str
    unit: str
    factor: float
    meaning: str


GROUPS = ("case", "release", "flight", "capsule heating", "tether", "numerics")
"""The printed summary's groups, in their order."""

_BREAK = {
    "time_s": ("time", "s", "time since the start of the run"),
    "altitude_km": ("capsule altitude", "km", "the capsule's altitude then"),
    "point_altitude_km": ("altitude of the break point", "km", "the altitude of the broken link's inner end"),
    "link": ("link", "", "the link that broke (1: at the capsule)"),
    "cause": (
        "cause",
        "",
        '"tension" (load over the strength left at its temperature) or "temperature" (past the material\'s limit)',
    ),
}


def _key_docs() -> tuple[KeyDoc, ...]:
    rows = [
        ("scenario", "case", "scenario", "", 1.0, "the scenario's name"),
        ("links", "case", "tether links N", "", 1.0, "number of tether links (0: the bare capsule)"),
        ("tether_length_km", "case", "tether length", "km", 1.0, "the tether's length"),
        ("tether_diameter_mm", "case", "tether diameter", "mm", 1.0, "the tether's diameter"),
        ("tether_mass_kg", "case", "tether mass", "kg", 1.0, "the tether's mass, ρ A L"),
        ("tether_material", "case", "tether material", "", 1.0, "the fibre ([tether] material)"),
        (
            "tether_failure",
            "case",
            "tether failure model",
            "",
            1.0,
            '"break": links break where the criterion is met; "none": the line holds, the tether_would_break keys '
            "say where it would not",
        ),
        ("swing_duration_s", "release", "swing duration", "s", 1.0, "from the swing's start to the cut"),
        ("release_time_s", "release", "release time", "s", 1.0, "the cut, since the start of the run"),
        ("release_altitude_km", "release", "release altitude", "km", 1.0, "the capsule's altitude at the cut"),
        ("release_speed_m_s", "release", "release speed, inertial", "m/s", 1.0, "the capsule's inertial speed"),
        (
            "release_relative_speed_m_s",
            "release",
            "release speed, relative to the air",
            "m/s",
            1.0,
            "the capsule's speed relative to the rotating atmosphere",
        ),
        (
            "release_flight_path_angle_deg",
            "release",
            "release flight path angle",
            "deg",
            1.0,
            "inertial flight path angle (negative: descending)",
        ),
        ("station_perigee_km", "release", "station perigee", "km", 1.0, "the station's perigee altitude after the cut"),
        ("station_apogee_km", "release", "station apogee", "km", 1.0, "the station's apogee altitude after the cut"),
        (
            "capsule_perigee_km",
            "release",
            "capsule perigee (entry)",
            "km",
            1.0,
            "the perigee altitude of the capsule's Kepler orbit after the cut",
        ),
        (
            "deorbit_delta_v_m_s",
            "release",
            "de-orbit Δv replaced",
            "m/s",
            1.0,
            "the tangential retro burn from the circular orbit ([orbit] altitude_km) to the capsule's perigee, "
            "by vis-viva: what the swing does without propellant",
        ),
        (
            "deorbit_propellant_kg",
            "release",
            "de-orbit propellant saved",
            "kg",
            1.0,
            "that burn's propellant for the capsule's mass at [capsule] deorbit_isp_s (rocket equation)",
        ),
        (
            "deorbit_saving_kg",
            "release",
            "propellant less tether mass",
            "kg",
            1.0,
            "the de-orbit propellant less the tether's mass (negative: the tether weighs more than the burn)",
        ),
        ("flight_time_s", "flight", "flight time from release", "s", 1.0, "from the release to the end of the run"),
        ("end_altitude_km", "flight", "end altitude", "km", 1.0, "the capsule's altitude at the end"),
        ("end_speed_m_s", "flight", "end speed, inertial", "m/s", 1.0, "the capsule's inertial speed at the end"),
        (
            "beta_equiv_kg_m2",
            "flight",
            "equivalent ballistic coefficient",
            "kg/m²",
            1.0,
            "m_c / (C_D S)|equiv, the paper's eqs. (B5)-(B7), averaged over capsule altitudes from 25 km (or the "
            "end altitude) to 120 km",
        ),
        ("stop_reason", "flight", "stop reason", "", 1.0, "why the run ended (end altitude, ground, time limit, ...)"),
        ("stop_message", "flight", "stop message", "", 1.0, "the same as a sentence, with any detail"),
        (
            "peak_heat_flux_W_m2",
            "capsule heating",
            "peak heat flux",
            "MW/m²",
            1e-6,
            "the largest Sutton-Graves stagnation-point heat flux (W/m²)",
        ),
        ("peak_heat_flux_time_s", "capsule heating", "peak heat flux time", "s", 1.0, "its time"),
        (
            "peak_heat_flux_altitude_km",
            "capsule heating",
            "peak heat flux altitude",
            "km",
            1.0,
            "the capsule's altitude then",
        ),
        (
            "peak_surface_temperature_K",
            "capsule heating",
            "peak surface temperature",
            "K",
            1.0,
            "the heat shield's hottest surface temperature",
        ),
        (
            "peak_back_face_temperature_K",
            "capsule heating",
            "peak back-face temperature",
            "K",
            1.0,
            "the hottest temperature of its adiabatic back face",
        ),
        (
            "absorbed_heat_J_m2",
            "capsule heating",
            "heat absorbed at the stagnation point",
            "MJ/m²",
            1e-6,
            "convective heat into the stagnation point since release (J/m²)",
        ),
        (
            "min_tether_safety_factor",
            "tether",
            "lowest safety factor, cold strength",
            "",
            1.0,
            "room-temperature strength × area over the peak load: the line's margin if it never heated",
        ),
        (
            "min_tether_hot_safety_factor",
            "tether",
            "lowest safety factor, strength at temperature",
            "",
            1.0,
            "the least of the strength left at a link's temperature over its load (below 1: it breaks)",
        ),
        ("peak_tether_tension_N", "tether", "peak link tension", "N", 1.0, "the largest tension in any link"),
        (
            "peak_attachment_load_N",
            "tether",
            "peak load on the capsule",
            "N",
            1.0,
            "the largest force the tether exerts on the capsule",
        ),
        (
            "peak_tether_load_N",
            "tether",
            "peak link load",
            "N",
            1.0,
            "the largest load at any link's inner end (tension and the drag it hands on)",
        ),
        (
            "peak_tether_stress_Pa",
            "tether",
            "peak tether stress",
            "MPa",
            1e-6,
            "peak link load over the line's area (Pa)",
        ),
        ("peak_tether_temperature_K", "tether", "peak tether temperature", "K", 1.0, "the hottest drag point"),
        ("peak_tether_temperature_time_s", "tether", "peak tether temperature time", "s", 1.0, "its time"),
        (
            "peak_tether_temperature_altitude_km",
            "tether",
            "peak tether temperature altitude",
            "km",
            1.0,
            "the hottest point's altitude",
        ),
        (
            "peak_tether_recession_mm",
            "tether",
            "peak tether recession",
            "mm",
            1.0,
            "the most diameter any drag point has burnt away (0 unless the fibre oxidises: carbon)",
        ),
        *(
            (f"tether_{which}_{k}", "tether", f"{label} break: {name}", unit, 1.0, f"{meaning}, {what}")
            for which, label, what in (
                ("first_break", "first", 'at the first break (failure = "break")'),
                ("break", "last", 'at the last break (failure = "break")'),
            )
            for k, (name, unit, meaning) in _BREAK.items()
        ),
        *(
            (
                f"tether_would_break_{k}",
                "tether",
                f"would break: {_BREAK[k][0]}",
                _BREAK[k][1],
                1.0,
                f'{_BREAK[k][2]}, where the break criterion is first met (also with failure = "none")',
            )
            for k in ("time_s", "altitude_km", "link", "cause")
        ),
        (
            "tether_length_at_end_km",
            "tether",
            "tether length left at the end",
            "km",
            1.0,
            "the links still attached at the end",
        ),
        ("tether_cut_time_s", "tether", "tether let go at", "s", 1.0, "when the capsule let the tether go"),
        (
            "tether_cut_altitude_km",
            "tether",
            "tether let go at altitude",
            "km",
            1.0,
            "the capsule's altitude then ([tether] cut_altitude_km, located on the integrator's dense output)",
        ),
        (
            "tether_slack_fraction",
            "tether",
            "slack link-samples below 120 km",
            "%",
            100.0,
            "share of attached link-samples below 120 km that are slack (a rigid link pushing, an elastic one "
            "shorter than its natural length; fraction 0-1)",
        ),
        (
            "max_tether_strain",
            "tether",
            "largest link strain",
            "%",
            100.0,
            "elastic model: the largest (|Δr| − ℓ)/ℓ of an attached link in the samples (fraction)",
        ),
        (
            "max_energy_change_rel",
            "numerics",
            "mechanical energy change since release, max |ΔE/E₀|",
            "%",
            100.0,
            "largest |E − E₀|/|E₀| of the capsule and tether's orbital energy since release (fraction): the "
            "energy drag removed, close to 1 at the end altitude; an integration error only with the atmosphere "
            "off (scenarios/vacuum_check.toml)",
        ),
        (
            "max_angular_momentum_change_rel",
            "numerics",
            "angular momentum change since release, max |ΔH/H₀|",
            "%",
            100.0,
            "the same for the angular momentum (about Earth's axis in 3-D; fraction)",
        ),
    ]
    return tuple(KeyDoc(*row) for row in rows)


KEYS = _key_docs()
"""Every summary key's documentation, in the printed order (``tether-viz keys --summary``)."""


def keys_table() -> str:
    """The summary keys as a Markdown table: key (its unit in its name), group, printed as, meaning."""
    lines = ["| key | group | printed as | meaning |", "|---|---|---|---|"]
    lines += [f"| `{d.key}` | {d.group} | {d.name}{f' ({d.unit})' if d.unit else ''} | {d.meaning} |" for d in KEYS]
    return "\n".join(lines)
