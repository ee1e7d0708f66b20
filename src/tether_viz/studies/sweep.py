"""Parameter studies: sweep scenario keys, run each case and its untethered twin in parallel, tabulate.

A study file (TOML) names a base scenario and the values to sweep::

    base = "../paper_20km_1mm.toml"          # relative to the study file
    equivalents = true                       # untethered mass and diameter of equal peak temperature
    unbreakable = false                      # also run each breakable case with tether.failure = "none"
    [sweep]
    "tether.length_km" = [20, 30, 40, 50]
    "tether.diameter_mm" = [1.0, 1.5, 2.0]

Every combination is a case. Its untethered twin is the same scenario with ``tether.links = 0``: the
same swing, so the same release state (the paper's "equivalent untethered system"). With
``unbreakable = true`` a case whose tether can break (``tether.failure = "break"``) also has an
unbreakable twin, the same scenario with ``tether.failure = "none"`` (the paper's tether): its heat-flux
decrease is what the tether would give if it held, its peak stress and peak temperature are the strength
and the temperature limit a fibre needs to hold (``required_*`` columns). A case that fails is reported
in the table with its reason; the others still run.

A case whose scenario has ``[run] ensemble = K > 1`` (in the base scenario or swept as ``"run.ensemble"``) runs
K members of itself and of each twin (``simulation.simulate``'s ``member``; member j of the tethered run is
paired with member j of its twins); its row gives each result column's mean over the members and its sample
standard deviation in ``<column>_std``, with ``ensemble_members`` (``ensemble_row``). The equivalents and the
figures' curves are member 0's.

Each case is appended to ``DIR/cases.jsonl`` (its row and its figures' curves, one JSON line) as its last run
arrives; ``--resume`` reads it back and runs only the cases not yet there (a study stopped by a full disk, a lost
Dask scheduler or Ctrl+C), and a run without it starts afresh. ``DIR/study.json`` holds what a resumed study must
share with the one that wrote the folder.
"""

import itertools
import json
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tether_viz.studies.folder_lock import one_at_a_time
from tether_viz.studies import plots
from tether_viz.studies.batch import (
    Job,
    Outcome,
    attached_at_peak_heating,
    dotted_keys,
    run_jobs,
    unbreakable_twin,
    untethered_twin,
)
from tether_viz.scenario.case import Scenario, ScenarioError, load_scenario, toml_key
from tether_viz.scenario.keys import all_keys
from tether_viz.scenario.text import label_problem
from tether_viz.studies.stats import ensemble_row
from tether_viz.record.whole_file import replacing
from tether_viz.studies.tables import LineLog, json_item, json_line, warn_dropped, whole_lines, write_csv

STUDY_KEYS = {"base", "name", "description", "equivalents", "unbreakable", "sweep"}
CASE_LOG, META = "cases.jsonl", "study.json"


class StudyError(ValueError):
    """An output folder that another study wrote, resumed."""


@dataclass(frozen=True)
class Study:
    """A validated study: the base scenario, the swept keys and their values, the cases."""

    name: str
    description: str
    base: Scenario
    sweep: dict
    equivalents: bool
    unbreakable: bool
    cases: tuple  # ((values dict, Scenario), ...)
    source: str


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; every case's scenario is validated before anything runs."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        doc = tomllib.loads(text)
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "no such study file") from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(str(path), toml_key(text, err), f"is not valid TOML ({err})") from None
    unknown = set(doc) - STUDY_KEYS
    if unknown:
        raise ScenarioError(str(path), sorted(unknown)[0], f"unknown key; allowed: {', '.join(sorted(STUDY_KEYS))}")
    name, description = doc.get("name", path.stem), doc.get("description", "")
    bad = label_problem(name, description)
    if bad:
        raise ScenarioError(str(path), *bad)
    if not isinstance(doc.get("base"), str):
        raise ScenarioError(str(path), "base", "missing; must name the base scenario file (relative to the study)")
    base = load_scenario(path.parent / doc["base"])
    sweep = dotted_keys(doc.get("sweep", {}))
    if not sweep:
        raise ScenarioError(
            str(path),
            "sweep",
            'is empty; give at least one key with a list of values, e.g. "tether.length_km" = [20, 30]',
        )
    for key, default in (("equivalents", True), ("unbreakable", False)):
        if not isinstance(doc.get(key, default), bool):
            raise ScenarioError(str(path), key, f"must be true or false, got {doc[key]!r}")
    known = set(all_keys())
    for key, values in sweep.items():
        if key not in known:
            raise ScenarioError(
                str(path), f"sweep.{key}", f"is not a scenario key; known keys: {', '.join(sorted(known))}"
            )
        if not isinstance(values, list) or not values:
            raise ScenarioError(str(path), f"sweep.{key}", f"must be a non-empty list of values, got {values!r}")
    cases = []
    for combo in itertools.product(*sweep.values()):
        values = dict(zip(sweep, combo))
        scenario = base.with_values(values)
        cases.append((values, scenario))
    return Study(
        name,
        description,
        base,
        sweep,
        doc.get("equivalents", True),
        doc.get("unbreakable", False),
        tuple(cases),
        str(path),
    )


def required_heated_strength(summary, material) -> float | None:
    """Room-temperature tensile strength (Pa) at which a fibre losing strength with temperature as
    ``material`` does just holds through an unbreakable run (``summary``): its hot safety factor becomes 1.

    The run's temperatures and loads do not depend on the strength, so the strength needed is the
    material's over the run's minimum hot safety factor. None if the tether gets as hot as the material's
    limit (or where its strength is gone): then no strength at room temperature is enough.
    """
    hot, peak = summary.get("min_tether_hot_safety_factor"), summary.get("peak_tether_temperature_K")
    if hot is None or peak is None or peak >= material.max_temperature_K or material.strength_fraction(peak) <= 0:
        return None
    return material.tensile_strength_Pa / hot


def _pct_decrease(new, old):
    if new is None or old is None or not old:
        return None
    return 100.0 * (1.0 - new / old)


def jobs_of(study: Study) -> list[Job]:
    """Each case's runs: tethered (with its equivalents if the study asks), its untethered twin and, with
    ``unbreakable``, the unbreakable twin of a tether that can break; each of them once per ensemble member."""
    jobs = []
    for i, (_, scenario) in enumerate(study.cases):
        for j in range(scenario.ensemble):
            first = j == 0
            jobs.append(Job(i, "tethered", scenario, curves=first, equivalents=study.equivalents and first, member=j))
            jobs.append(Job(i, "untethered", untethered_twin(scenario), curves=first, member=j))
            if study.unbreakable and scenario.links and scenario.failure != "none":
                jobs.append(Job(i, "unbreakable", unbreakable_twin(scenario), member=j))
    return jobs


@one_at_a_time
def run_study(
    study: Study,
    out_dir: str | Path,
    workers: int | None = None,
    progress: bool = True,
    scheduler=None,
    resume: bool = False,
) -> list[dict]:
    """Run every case and its twins in parallel (local processes, or the Dask cluster at ``scheduler``), appending
    each finished case to out_dir/cases.jsonl (``resume``: only the cases not yet there run); write table.csv and
    the figures to out_dir; return the rows. Raises StudyError for a folder another study wrote, ExecutorError if
    the executor cannot be set up."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / CASE_LOG
    finished = _finished_cases(study, out_dir) if resume else {}  # case -> (row, curves)
    if not resume:
        log_path.unlink(missing_ok=True)
    with replacing(out_dir / META) as f:
        f.write(json.dumps(_fingerprint(study), indent=1, default=str).encode("utf-8"))
    jobs = [job for job in jobs_of(study) if job.index not in finished]
    runs = Counter(job.index for job in jobs)
    arrived = {}  # case -> {(role, member): Outcome} until all its runs are in
    with LineLog(log_path) as log:

        def on_outcome(o: Outcome):
            arrived.setdefault(o.index, {})[(o.role, o.member)] = o
            if len(arrived[o.index]) == runs[o.index]:
                row, curves = finished[o.index] = _case(study, o.index, arrived.pop(o.index))
                line = {"case": o.index, "row": row, "curves": curves}
                log.write(json_line(line, default=lambda v: v.tolist()))  # numpy values as numbers

        run_jobs(jobs, workers=workers, scheduler=scheduler, progress=progress, on_outcome=on_outcome, desc=study.name)
    rows = [finished[i][0] for i in range(len(study.cases))]
    write_csv(rows, list(dict.fromkeys(k for row in rows for k in row)), out_dir / "table.csv")
    plots.save(figures_of(study, rows, [finished[i][1] for i in range(len(study.cases))]), out_dir)
    return rows


def _case(study: Study, i: int, got: dict) -> tuple:
    """Case i's row and its figures' curves (tethered, untethered) from its runs' Outcomes {(role, member): ...}."""
    values, scenario = study.cases[i]
    members = []
    for j in range(scenario.ensemble):
        a, b = got[("tethered", j)], got[("untethered", j)]
        # an unbreakable case is its own unbreakable twin; the bare capsule has none
        u = got.get(("unbreakable", j), a if scenario.links else None) if study.unbreakable else None
        members.append(case_row(values, scenario, a, b, u, study.unbreakable))
    row = members[0] if len(members) == 1 else ensemble_row(members, fixed=CASE_COLUMNS + tuple(values))
    return row, (got[("tethered", 0)].curves, got[("untethered", 0)].curves)


def _fingerprint(study: Study) -> dict:
    """What a resumed study must share with the one that wrote the folder."""
    return {
        "base": study.base.document(),
        "sweep": study.sweep,
        "equivalents": study.equivalents,
        "unbreakable": study.unbreakable,
    }


def _finished_cases(study: Study, out_dir: Path) -> dict:
    """The cases in out_dir/cases.jsonl, {case: (row, curves)}, once study.json shows that this study wrote it."""
    if (out_dir / META).exists():
        old = json.loads((out_dir / META).read_text(encoding="utf-8"))
        for key, value in json.loads(json.dumps(_fingerprint(study), default=str)).items():
            if old.get(key) != value:
                raise StudyError(f"{out_dir}: cannot resume: the study's {key} differs from the one that wrote it")
    finished, bad, kept = {}, [], []
    for n, line in enumerate(whole_lines(out_dir / CASE_LOG), start=1):
        item = json_item(line)
        try:
            curves = tuple(None if c is None else {k: np.asarray(v) for k, v in c.items()} for c in item["curves"])
            finished[item["case"]] = (item["row"], curves)
            kept.append(line + "\n")
        except (TypeError, KeyError, AttributeError):  # not a line of this log, or failing its checksum
            bad.append(n)
    warn_dropped(out_dir / CASE_LOG, "lines", bad)
    if bad:  # the log without them, so that the cases appended next follow whole lines
        with replacing(out_dir / CASE_LOG) as f:
            f.write("".join(kept).encode("utf-8"))
    return finished


def figures_of(study: Study, rows: list[dict], curves: list) -> dict:
    """The study's figures {file name: Figure}: the paper's Figs. 5–10 analogues (when length and diameter
    are swept) and generic ones, and the survival figures when the study has unbreakable twins. ``curves``:
    per row, the reentry curves of its tethered run and its untethered twin."""
    figures = plots.study_figure_set(list(study.sweep), rows, curves)
    if study.unbreakable:
        figures.update(plots.survival_figure_set(list(study.sweep), rows))
    return figures


SUMMARY_COLUMNS = (
    "release_altitude_km",
    "release_speed_m_s",
    "peak_heat_flux_W_m2",
    "peak_heat_flux_altitude_km",
    "peak_surface_temperature_K",
    "beta_equiv_kg_m2",
    "min_tether_safety_factor",
    "peak_tether_tension_N",
    "peak_attachment_load_N",
    "tether_mass_kg",
    "flight_time_s",
    "stop_reason",
    "tether_material",
    "tether_failure",
    "min_tether_hot_safety_factor",
    "peak_tether_stress_Pa",
    "peak_tether_temperature_K",
    "tether_slack_fraction",
    "max_tether_strain",
    "peak_heat_flux_time_s",
    "capsule_perigee_km",
    "deorbit_delta_v_m_s",
    "deorbit_propellant_kg",
    "deorbit_saving_kg",
    "tether_cut_altitude_km",
)
"""Columns of a case's row copied from its tethered run's summary."""
BREAK_COLUMNS = {
    # the first moment a link meets the break criterion: where the tether breaks (failure = "break") or
    # would break (failure = "none", the run goes on with the unbreakable tether)
    "first_break_time_s": "tether_would_break_time_s",
    "first_break_altitude_km": "tether_would_break_altitude_km",
    "first_break_link": "tether_would_break_link",
    "first_break_cause": "tether_would_break_cause",
    # the last link to break (failure = "break" only), and the tether still on the capsule at the end
    "last_break_time_s": "tether_break_time_s",
    "last_break_altitude_km": "tether_break_altitude_km",
    "last_break_link": "tether_break_link",
    "last_break_cause": "tether_break_cause",
    "tether_length_at_end_km": "tether_length_at_end_km",
}
"""Break columns of a case's row and the summary key of its tethered run each is copied from."""
CASE_COLUMNS = ("links", "status", "tether_tensile_strength_Pa", "tether_max_temperature_K")
"""A row's columns that describe the case, not its result: an ensemble's row gives them as they are."""
TWIN_COLUMNS = ("peak_heat_flux_W_m2", "peak_heat_flux_altitude_km", "peak_surface_temperature_K", "beta_equiv_kg_m2")
"""Columns of the untethered twin's summary, prefixed ``untethered_``."""


def case_row(values: dict, scenario: Scenario, a: Outcome, b: Outcome, u: Outcome | None, unbreakable: bool) -> dict:
    """The table row of one case from the Outcomes of its runs: tethered ``a``, untethered twin ``b`` and,
    when the study asks for it (``unbreakable``), the unbreakable twin ``u`` (None: no tether)."""
    sa, sb = _summary(a), _summary(b)
    statuses = [a.status, b.status, *([u.status] if u else [])]
    row = {**values, "links": scenario.links, "status": next((st for st in statuses if st != "ok"), "ok")}
    for key in SUMMARY_COLUMNS:
        row[key] = sa.get(key)
    row["tether_tensile_strength_Pa"] = scenario.tensile_strength
    row["tether_max_temperature_K"] = scenario.material.max_temperature_K
    for column, key in BREAK_COLUMNS.items():
        row[column] = sa.get(key)
    for key in TWIN_COLUMNS:
        row[f"untethered_{key}"] = sb.get(key)
    row["attached_at_peak_heating"] = attached_at_peak_heating(sa) if sa else None
    row["heat_flux_decrease_pct"] = _pct_decrease(sa.get("peak_heat_flux_W_m2"), sb.get("peak_heat_flux_W_m2"))
    row["surface_temperature_decrease_pct"] = _pct_decrease(
        sa.get("peak_surface_temperature_K"), sb.get("peak_surface_temperature_K")
    )
    mass, diam = a.equivalent_mass_ratio, a.equivalent_diameter_ratio
    row["equivalent_mass_decrease_pct"] = 100.0 * (1.0 - mass) if mass is not None else None
    row["equivalent_diameter_increase_pct"] = 100.0 * (diam - 1.0) if diam is not None else None
    if unbreakable:
        su = _summary(u) if u else {}
        for key in ("peak_heat_flux_W_m2", "peak_surface_temperature_K", "min_tether_safety_factor"):
            row[f"unbreakable_{key}"] = su.get(key)
        row["unbreakable_heat_flux_decrease_pct"] = _pct_decrease(
            su.get("peak_heat_flux_W_m2"), sb.get("peak_heat_flux_W_m2")
        )
        row["unbreakable_surface_temperature_decrease_pct"] = _pct_decrease(
            su.get("peak_surface_temperature_K"), sb.get("peak_surface_temperature_K")
        )
        # a fibre keeping this strength up to this temperature holds: safety factor 1 at the peak load
        row["required_strength_Pa"] = su.get("peak_tether_stress_Pa")
        row["required_temperature_limit_K"] = su.get("peak_tether_temperature_K")
        row["required_heated_strength_Pa"] = required_heated_strength(su, scenario.material) if su else None
    return row


def _summary(outcome: Outcome):
    """The run's Summary, or {} (every value missing) for a run that failed."""
    return outcome.summary if outcome.summary is not None else {}
