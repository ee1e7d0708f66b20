"""Parameter studies: sweep scenario keys, run each case and its untethered twin in parallel, tabulate.

A study file (TOML) names a base scenario and the values to sweep::

    base = "../paper_20km_1mm.toml"          # relative to the study file
    equivalents = true                       # untethered mass and diameter of equal peak temperature
    [sweep]
    "tether.length_km" = [20, 30, 40, 50]
    "tether.diameter_mm" = [1.0, 1.5, 2.0]

Every combination is a case. Its untethered twin is the same scenario with ``tether.links = 0``: the
same swing, so the same release state (the paper's "equivalent untethered system"). A case that fails
is reported in the table with its reason; the others still run.
"""

import csv
import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from tether_viz.scenario import Scenario, ScenarioError, all_keys, from_dict, load_scenario
from tether_viz.simulate import simulate

STUDY_KEYS = {"base", "name", "description", "equivalents", "sweep"}
CURVES = ("t", "altitude", "speed", "relative_speed", "heat_flux", "surface_temperature")


@dataclass(frozen=True)
class Study:
    """A validated study: the base scenario, the swept keys and their values, the cases."""

    name: str
    description: str
    base: Scenario
    sweep: dict
    equivalents: bool
    cases: tuple  # ((values dict, Scenario), ...)
    source: str


def _flatten(prefix: str, doc: dict) -> dict:
    out = {}
    for k, v in doc.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(key, v))
        else:
            out[key] = v
    return out


def load_study(path) -> Study:
    """Read and validate a study file; every case's scenario is validated before anything runs."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "no such study file") from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(str(path), "", f"is not valid TOML ({err})") from None
    unknown = set(doc) - STUDY_KEYS
    if unknown:
        raise ScenarioError(str(path), sorted(unknown)[0], f"unknown key; allowed: {', '.join(sorted(STUDY_KEYS))}")
    if not isinstance(doc.get("base"), str):
        raise ScenarioError(str(path), "base", "missing; must name the base scenario file (relative to the study)")
    base = load_scenario(path.parent / doc["base"])
    sweep = _flatten("", doc.get("sweep", {}))
    if not sweep:
        raise ScenarioError(str(path), "sweep", "is empty; give at least one key with a list of values, e.g. "
                            '"tether.length_km" = [20, 30]')
    known = set(all_keys())
    for key, values in sweep.items():
        if key not in known:
            raise ScenarioError(str(path), f"sweep.{key}", f"is not a scenario key; known keys: {', '.join(sorted(known))}")
        if not isinstance(values, list) or not values:
            raise ScenarioError(str(path), f"sweep.{key}", f"must be a non-empty list of values, got {values!r}")
    cases = []
    for combo in itertools.product(*sweep.values()):
        values = dict(zip(sweep, combo))
        scenario = base.with_values(values)
        cases.append((values, scenario))
    return Study(doc.get("name", path.stem), doc.get("description", ""), base, sweep,
                 bool(doc.get("equivalents", True)), tuple(cases), str(path))


def twin(scenario: Scenario) -> Scenario:
    """The untethered twin: the same scenario with no tether links (same swing, same release state)."""
    return scenario.with_values({"tether.links": 0})


def _release_twin(scenario: Scenario, summary, changes: dict) -> Scenario:
    """An untethered capsule released in the tethered case's release state, with some keys changed."""
    values = {
        "tether.links": 0,
        "release.altitude_km": summary["release_altitude_km"],
        "release.speed_m_s": summary["release_speed_m_s"],
        "release.flight_path_angle_deg": summary["release_flight_path_angle_deg"],
    }
    doc = scenario.document()
    doc.get("release", {}).pop("swing_start_deg", None)
    for dotted, value in {**values, **changes}.items():
        table, _, key = dotted.rpartition(".")
        doc.setdefault(table, {})[key] = value
    return from_dict(doc, source=f"{scenario.source} (untethered, release state held)")


def peak_temperature(scenario: Scenario) -> float:
    return simulate(scenario).summary["peak_surface_temperature_K"]


def equivalent_untethered(scenario: Scenario, summary, quantity: str, xtol_rel=2e-3):
    """The untethered capsule mass or diameter, released in the same state, of equal peak surface temperature.

    Returns the ratio to the capsule's own value (mass: < 1; diameter: > 1), or None if it lies
    outside the bracket (mass 1 %–100 %, diameter 100 %–500 %). Root finding (brentq) over runs.
    """
    target = summary["peak_surface_temperature_K"]
    if quantity == "mass":
        key, own, bracket = "capsule.mass_kg", scenario.capsule_mass, (0.01, 1.0)
    else:
        key, own, bracket = "capsule.diameter_m", scenario.capsule_diameter, (1.0, 5.0)
    def gap(ratio):  # a wider capsule keeps nose radius = diameter / 2 unless the scenario sets it
        return peak_temperature(_release_twin(scenario, summary, {key: own * ratio})) - target

    lo, hi = gap(bracket[0]), gap(bracket[1])
    if np.sign(lo) == np.sign(hi):
        return None
    return brentq(gap, *bracket, xtol=xtol_rel, rtol=xtol_rel)


def _curves(result) -> dict:
    m = result.phase == "reentry"
    out = {k: np.asarray(getattr(result, k))[m] for k in CURVES}
    out["t"] = out["t"] - result.summary["release_time_s"] if result.summary["release_time_s"] is not None else out["t"]
    return out


def run_case(index: int, role: str, scenario: Scenario, equivalents: bool = False) -> dict:
    """Run one case (role "tethered" or "untethered") in a worker; never raises."""
    try:
        result = simulate(scenario)
        out = {"index": index, "role": role, "status": "ok", "summary": dict(result.summary),
               "curves": _curves(result)}
        if equivalents and scenario.links:
            out["equivalent_mass_ratio"] = equivalent_untethered(scenario, result.summary, "mass")
            out["equivalent_diameter_ratio"] = equivalent_untethered(scenario, result.summary, "diameter")
        return out
    except Exception as err:  # a failing case is reported, the others go on
        return {"index": index, "role": role, "status": f"failed: {type(err).__name__}: {err}", "summary": {},
                "curves": None}


def _pct_decrease(new, old):
    if new is None or old is None or not old:
        return None
    return 100.0 * (1.0 - new / old)


def run_study(study: Study, out_dir, workers: int | None = None, progress: bool = True,
              scheduler=None) -> list[dict]:
    """Run every case and its twin in parallel (local processes, or the Dask cluster at ``scheduler``);
    write table.csv and the figures to out_dir; return the rows."""
    from tether_viz.executor import run_tasks

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = []
    for i, (values, scenario) in enumerate(study.cases):
        jobs.append((i, "tethered", scenario, study.equivalents))
        jobs.append((i, "untethered", twin(scenario), False))
    done = {}
    for res in run_tasks(run_case, jobs, workers=workers, scheduler=scheduler, progress=progress,
                         desc=study.name, unit="run"):
        done[(res["index"], res["role"])] = res
    rows = []
    for i, (values, scenario) in enumerate(study.cases):
        a, b = done[(i, "tethered")], done[(i, "untethered")]
        sa, sb = a["summary"], b["summary"]
        row = {**values, "links": scenario.links, "status": a["status"] if a["status"] != "ok" else b["status"]}
        for key in ("release_altitude_km", "release_speed_m_s", "peak_heat_flux_W_m2", "peak_surface_temperature_K",
                    "beta_equiv_kg_m2", "min_tether_safety_factor", "tether_mass_kg", "flight_time_s", "stop_reason"):
            row[key] = sa.get(key)
        for key in ("peak_heat_flux_W_m2", "peak_surface_temperature_K", "beta_equiv_kg_m2"):
            row[f"untethered_{key}"] = sb.get(key)
        row["heat_flux_decrease_pct"] = _pct_decrease(sa.get("peak_heat_flux_W_m2"), sb.get("peak_heat_flux_W_m2"))
        row["surface_temperature_decrease_pct"] = _pct_decrease(sa.get("peak_surface_temperature_K"),
                                                                sb.get("peak_surface_temperature_K"))
        mass, diam = a.get("equivalent_mass_ratio"), a.get("equivalent_diameter_ratio")
        row["equivalent_mass_decrease_pct"] = 100.0 * (1.0 - mass) if mass is not None else None
        row["equivalent_diameter_increase_pct"] = 100.0 * (diam - 1.0) if diam is not None else None
        row["_curves"] = (a["curves"], b["curves"])
        rows.append(row)
    write_table(rows, out_dir / "table.csv")
    from tether_viz import plots

    plots.study_figures(study, rows, out_dir)
    return rows


def write_table(rows: list[dict], path: Path):
    """Write the rows (without their curves) as CSV; missing values are empty cells."""
    fields = [k for k in rows[0] if not k.startswith("_")]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if row[k] is None or (isinstance(row[k], float) and math.isnan(row[k])) else row[k])
                        for k in fields})
