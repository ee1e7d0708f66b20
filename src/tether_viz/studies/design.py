"""Design search: the tether designs that trade mass against benefit, found by a multi-objective optimiser.

A design file (TOML) names a base scenario, the design variables, the objectives, the constraints and a budget::

    base = "../paper_20km_1mm.toml"            # relative to this file
    trials = 40                                # the budget: tethered runs
    seed = 7
    sampler = "nsga2"                          # or "tpe" (Optuna's NSGA-II or multi-objective TPE)
    [fixed]
    "tether.failure" = "break"
    [variables]
    "tether.material" = ["zylon", "nextel720", "sic", "carbon"]        # a choice
    "tether.diameter_mm" = { low = 1.0, high = 20.0, log = true }     # a range
    "tether.length_km" = { low = 10.0, high = 40.0, step = 10.0 }     # a range on a grid
    [objectives]
    tether_mass_kg = "minimize"
    peak_heat_flux_decrease_pct = "maximize"
    [constraints]
    attached_at_peak_heating = true
    tether_first_break_altitude_km = { max = 60.0 }

Objectives and constraints name a numeric summary key or one of ``METRICS``, which compare the design with its
untethered twin (the same swing, ``tether.links = 0``; run once per distinct twin). The trials live in an Optuna
journal in the output folder, so a killed search resumes where it stopped (``--resume``): finished trials are kept,
a trial cut off in flight is run again. Each trial is a row of ``trials.csv``; the feasible non-dominated ones are
``pareto.csv`` and ``front/NAME.toml`` (scenarios ``tether-viz run`` reproduces); ``front.png`` draws them.
"""

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from tether_viz.run.result import Summary
from tether_viz.scenario.case import Scenario, ScenarioError, load_scenario, toml_key
from tether_viz.scenario.keys import all_keys
from tether_viz.scenario.text import MAX_NAME_CHARS, file_stem, label_problem
from tether_viz.studies.folder_lock import one_at_a_time
from tether_viz.studies.batch import (
    Job,
    Outcome,
    attached_at_peak_heating,
    dotted_keys,
    run_job,
    run_jobs,
    untethered_twin,
)
from tether_viz.record.whole_file import replacing
from tether_viz.studies.design_journal import damaged_journal, trial_status, whole_line_journal
from tether_viz.studies.tables import LineLog, json_item, json_line, warn_dropped, whole_lines, write_csv

DESIGN_KEYS = {"name", "description", "base", "trials", "seed", "sampler", "population", "fixed", "variables"}
DESIGN_KEYS |= {"objectives", "constraints"}
SAMPLERS = ("nsga2", "tpe")
DIRECTIONS = ("minimize", "maximize")
METRICS = {
    "peak_heat_flux_decrease_pct": "100 (1 − q̇ / q̇_twin): the peak heat flux saved against the untethered twin (%)",
    "peak_surface_temperature_decrease_K": "T_twin − T: the peak surface temperature saved against the twin (K)",
    "attached_at_peak_heating": "1 if some tether is still on the capsule at its peak heat flux, else 0",
}
"""The metrics a design gets from comparing it with its untethered twin, beside the summary's numeric keys."""
OUTPUTS = (
    "tether_mass_kg",
    "peak_heat_flux_W_m2",
    "untethered_peak_heat_flux_W_m2",
    "peak_heat_flux_decrease_pct",
    "peak_surface_temperature_K",
    "peak_surface_temperature_decrease_K",
    "attached_at_peak_heating",
    "tether_first_break_altitude_km",
    "tether_break_altitude_km",
    "tether_break_cause",
    "tether_cut_altitude_km",
    "deorbit_propellant_kg",
    "deorbit_saving_kg",
)
"""The columns of every trial's row after its variables, objectives and constraints."""
JOURNAL, META = "study.journal", "design.json"
FRONT_SUFFIX_CHARS = 24
"""Characters a design's name leaves for ``_trialN``, which names the front's scenarios (trial numbers to 18
digits): with it they are names a scenario allows."""
REENTERED = ("end altitude", "ground")
"""The stop reasons of a run that came down: a design and its twin are compared only then."""


class DesignError(ValueError):
    """An invalid design file, or an output folder that does not fit it."""


@dataclass(frozen=True)
class Variable:
    """A design variable: a scenario key and its choices, or its range (``step``: a grid; ``log``: log-uniform)."""

    key: str
    choices: tuple = ()
    low: float | None = None
    high: float | None = None
    step: float | None = None
    log: bool = False

    def distribution(self):
        from optuna.distributions import CategoricalDistribution, FloatDistribution

        if self.choices:
            return CategoricalDistribution(list(self.choices))
        return FloatDistribution(self.low, self.high, step=self.step, log=self.log)


@dataclass(frozen=True)
class Constraint:
    """A bound on a metric: feasible when low <= value <= high (None: no bound on that side)."""

    metric: str
    low: float | None = None
    high: float | None = None

    def violation(self, value) -> float:
        """How far (in the metric's unit) a value lies outside the bounds: <= 0 feasible; inf if missing."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return math.inf
        return max(
            (self.low - value) if self.low is not None else -math.inf,
            (value - self.high) if self.high is not None else -math.inf,
            -0.0,
        )


@dataclass(frozen=True)
class Design:
    """A validated design search."""

    name: str
    description: str
    base: Scenario
    trials: int
    seed: int
    sampler: str
    population: int
    fixed: dict
    variables: tuple  # (Variable, ...)
    objectives: tuple  # ((metric, "minimize" | "maximize"), ...)
    constraints: tuple  # (Constraint, ...)
    source: str = ""
    twin_keys: tuple = field(default=())  # the variables that also change the untethered twin

    def scenario(self, values: dict) -> Scenario:
        """The design's scenario at these variable values."""
        return self.base.with_values({**self.fixed, **values})

    def twin(self, values: dict) -> Scenario:
        """The untethered twin of the design at these values: only the variables a bare capsule sees matter."""
        return untethered_twin(self.base.with_values({**self.fixed, **{k: values[k] for k in self.twin_keys}}))

    def fingerprint(self) -> dict:
        """What a resumed search must share with the one that wrote the folder."""
        return {
            "base": self.base.document(),
            "fixed": self.fixed,
            "variables": [vars(v) | {"choices": list(v.choices)} for v in self.variables],
            "objectives": [list(o) for o in self.objectives],
            "constraints": [vars(c) for c in self.constraints],
            "sampler": self.sampler,
            "seed": self.seed,
        }


TETHER_ONLY = ("tether.",)
"""Key prefixes a bare capsule (``links = 0``) does not see, except the tether's length (which sets the swing)."""


def _fail(path, key, message):
    raise DesignError(f"{path}: {key}: {message}")


def load_design(path: str | Path) -> Design:
    """Read and validate a design file; the base scenario at the variables' ends is validated before anything runs."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        doc = tomllib.loads(text)
    except FileNotFoundError:
        raise DesignError(f"{path}: no such design file") from None
    except tomllib.TOMLDecodeError as err:
        where = toml_key(text, err)
        raise DesignError(f"{path}: {where + ': ' if where else ''}is not valid TOML ({err})") from None
    unknown = sorted(set(doc) - DESIGN_KEYS)
    if unknown:
        _fail(path, unknown[0], f"unknown key; allowed: {', '.join(sorted(DESIGN_KEYS))}")
    name, description = doc.get("name", path.stem), doc.get("description", "")
    bad = label_problem(name, description, MAX_NAME_CHARS - FRONT_SUFFIX_CHARS)
    if bad:
        _fail(path, *bad)
    if not isinstance(doc.get("base"), str):
        _fail(path, "base", "missing; must name the base scenario file (relative to this file)")
    try:
        base = load_scenario(path.parent / doc["base"])
    except ScenarioError as err:
        raise DesignError(f"{path}: base: {err}") from None
    trials, seed, population = doc.get("trials"), doc.get("seed", 0), doc.get("population", 8)
    for key, value, least in (("trials", trials, 1), ("seed", seed, 0), ("population", population, 2)):
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            _fail(path, key, f"must be a whole number >= {least}, got {value!r}")
    sampler = doc.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        _fail(path, "sampler", f"{sampler!r} is not allowed; one of {', '.join(map(repr, SAMPLERS))}")
    known = set(all_keys())
    fixed = dotted_keys(doc.get("fixed", {}))
    variables = tuple(_variable(path, k, v) for k, v in dotted_keys(doc.get("variables", {}), _is_spec).items())
    if not variables:
        _fail(path, "variables", 'is empty; give at least one, e.g. "tether.diameter_mm" = { low = 1.0, high = 20.0 }')
    for key in [*fixed, *(v.key for v in variables)]:
        if key not in known:
            _fail(path, key, "not a scenario key (tether-viz keys lists them)")
    for v in variables:
        if v.key in fixed:
            _fail(path, f"fixed.{v.key}", "is also a variable; a key is either fixed or searched over, not both")
    numeric = {f.name for f in Summary.__dataclass_fields__.values() if "float" in str(f.type) or "int" in str(f.type)}
    metrics = numeric | set(METRICS)
    objectives = tuple(dotted_keys(doc.get("objectives", {})).items())
    if not objectives:
        _fail(path, "objectives", 'is empty; e.g. tether_mass_kg = "minimize"')
    for metric, direction in objectives:
        if metric not in metrics:
            _fail(
                path, f"objectives.{metric}", f"not a metric; one of the summary's numeric keys or {', '.join(METRICS)}"
            )
        if direction not in DIRECTIONS:
            _fail(
                path, f"objectives.{metric}", f"{direction!r} is not allowed; one of {', '.join(map(repr, DIRECTIONS))}"
            )
    constraints = tuple(_constraint(path, k, v, metrics) for k, v in doc.get("constraints", {}).items())
    twin_keys = tuple(v.key for v in variables if not v.key.startswith(TETHER_ONLY) or v.key == "tether.length_km")
    design = Design(
        name,
        description,
        base,
        trials,
        seed,
        sampler,
        population,
        fixed,
        variables,
        objectives,
        constraints,
        str(path),
        twin_keys,
    )
    # every variable at each of its choices or ends, the others at their first choice or low end
    first = {v.key: v.choices[0] if v.choices else v.low for v in variables}
    for v in variables:
        for value in v.choices or (v.low, v.high):
            try:
                design.scenario({**first, v.key: value})
            except ScenarioError as err:
                raise DesignError(f"{path}: variables.{v.key}: {value!r} gives no valid scenario: {err}") from None
    return design


def _is_spec(value) -> bool:
    return not isinstance(value, dict) or "low" in value or "high" in value


def _variable(path, key: str, spec) -> Variable:
    if isinstance(spec, list):
        if not spec or len(set(map(repr, spec))) != len(spec):
            _fail(path, f"variables.{key}", 'a choice needs distinct values, e.g. ["zylon", "nextel720"]')
        return Variable(key, choices=tuple(spec))
    if not isinstance(spec, dict) or set(spec) - {"low", "high", "step", "log"}:
        _fail(
            path,
            f"variables.{key}",
            "must be a list of choices or { low = ..., high = ... [, step = ...] [, log = true] }",
        )
    low, high, step, log = spec.get("low"), spec.get("high"), spec.get("step"), spec.get("log", False)
    for name, v in (("low", low), ("high", high)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            _fail(path, f"variables.{key}.{name}", f"must be a finite number, got {v!r}")
    if not low < high:
        _fail(path, f"variables.{key}", f"low = {low!r} must be below high = {high!r}")
    if step is not None and (isinstance(step, bool) or not isinstance(step, int | float) or not 0 < step <= high - low):
        _fail(path, f"variables.{key}.step", f"must be a number in (0, high - low], got {step!r}")
    if not isinstance(log, bool) or (log and (low <= 0 or step is not None)):
        _fail(path, f"variables.{key}.log", "must be true or false; log needs low > 0 and no step")
    return Variable(key, low=float(low), high=float(high), step=None if step is None else float(step), log=log)


def _constraint(path, metric: str, spec, metrics: set) -> Constraint:
    if metric not in metrics:
        _fail(path, f"constraints.{metric}", f"not a metric; one of the summary's numeric keys or {', '.join(METRICS)}")
    if isinstance(spec, bool):
        return Constraint(metric, low=1.0) if spec else Constraint(metric, high=0.0)
    if not isinstance(spec, dict) or not spec or set(spec) - {"min", "max"}:
        _fail(path, f"constraints.{metric}", "must be true, false or { min = ..., max = ... }")
    for name, v in spec.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            _fail(path, f"constraints.{metric}.{name}", f"must be a finite number, got {v!r}")
    return Constraint(metric, spec.get("min"), spec.get("max"))


# ------------------------------------------------------------------------------------------ metrics


def metrics(summary, twin) -> dict:
    """A design's metrics: its summary's values and those against its untethered twin (``METRICS``)."""
    out = dict(summary.to_json())
    q, q_twin = summary["peak_heat_flux_W_m2"], twin["peak_heat_flux_W_m2"]
    out["untethered_peak_heat_flux_W_m2"] = q_twin
    out["peak_heat_flux_decrease_pct"] = 100.0 * (1.0 - q / q_twin) if q and q_twin else None
    t, t_twin = summary["peak_surface_temperature_K"], twin["peak_surface_temperature_K"]
    out["peak_surface_temperature_decrease_K"] = t_twin - t if t and t_twin else None
    out["attached_at_peak_heating"] = attached_at_peak_heating(summary) or 0.0
    return out


def pareto(rows: list, objectives) -> list:
    """The feasible rows no other feasible row dominates (at least as good in every objective, better in one)."""
    sign = {"minimize": 1.0, "maximize": -1.0}
    ok = [r for r in rows if r.get("status") == "ok" and r.get("feasible") and r.get("repeat_of") is None]
    points = [[sign[d] * r[m] for m, d in objectives] for r in ok]

    def dominates(a, b):
        return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))

    return [r for r, p in zip(ok, points) if not any(dominates(q, p) for q in points if q is not p)]


# ----------------------------------------------------------------------------------------------- run


@dataclass
class DesignRun:
    rows: list  # every trial's row, by trial number
    front: list  # the feasible non-dominated rows
    ran: int  # trials run now
    out_dir: Path


def columns(design: Design) -> list:
    """The columns of trials.csv and pareto.csv."""
    named = (
        [v.key for v in design.variables] + [m for m, _ in design.objectives] + [c.metric for c in design.constraints]
    )
    outputs = dict.fromkeys(named + [k for k in OUTPUTS if k not in named])
    return ["trial", "status", "feasible", *outputs, "repeat_of", "error"]


def _study(design: Design, out_dir: Path, resume: bool):
    """The Optuna study in out_dir (new, or the one being resumed, checked to be this design's)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    from optuna.storages import JournalStorage

    journal, meta_path = out_dir / JOURNAL, out_dir / META
    meta = json.loads(json.dumps({"name": design.name, **design.fingerprint()}, default=str))
    if journal.exists() and not resume:
        raise DesignError(
            f"{journal} already holds a search; pass --resume to complete it, or choose another --out (or delete "
            "the folder) to start afresh"
        )
    if resume and meta_path.exists():
        old = json.loads(meta_path.read_text(encoding="utf-8"))
        for k in ("base", "fixed", "variables", "objectives", "constraints", "sampler", "seed"):
            if old.get(k) != meta[k]:
                raise DesignError(
                    f"{out_dir}: cannot resume: the design's {k} differs from the one that wrote this folder"
                )
    with replacing(meta_path) as f:  # whole or not at all: a resume reads it
        f.write(json.dumps(meta, indent=1).encode("utf-8"))
    if design.sampler == "nsga2":
        sampler = optuna.samplers.NSGAIISampler(population_size=design.population, seed=design.seed)
    else:
        sampler = optuna.samplers.TPESampler(seed=design.seed, multivariate=True, n_startup_trials=design.population)
    backend = whole_line_journal(journal)
    try:  # Optuna replays the journal's records here
        study = optuna.create_study(
            study_name=design.name,
            storage=JournalStorage(backend),
            directions=[d for _, d in design.objectives],
            sampler=sampler,
            load_if_exists=True,
        )
    except (ValueError, KeyError, TypeError, IndexError, AttributeError) as err:
        raise DesignError(damaged_journal(journal, err)) from None
    keys = {v.key for v in design.variables}
    for t in study.get_trials(deepcopy=False):  # records that replay but do not fit this design
        if (
            not set(t.params) <= keys
            or trial_status(t) == "ok"
            and (set(t.params) != keys or "metrics" not in t.user_attrs)
        ):
            raise DesignError(
                f"{journal}: the search's journal is damaged: its trial {t.number} does not fit the design "
                f"(variables {sorted(t.params)}); start afresh with another --out (or delete the folder)"
            )
    return study


def _row(design: Design, trial) -> dict:
    row = {"trial": trial.number, **trial.params, **trial.user_attrs.get("metrics", {})}
    row["repeat_of"] = trial.user_attrs.get("repeat_of")
    row["status"] = trial_status(trial)
    row["feasible"] = trial.user_attrs.get("feasible")
    return row


@one_at_a_time
def run_design(
    design: Design,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler=None,
    progress: bool = True,
    resume: bool = False,
    figures: bool = True,
    task=run_job,
) -> DesignRun:
    """Run the trials the budget still holds, ``workers`` at a time (local processes or the Dask cluster at
    ``scheduler``), and write trials.csv, pareto.csv, front/*.toml and front.png after each batch. Raises
    DesignError for an output folder that does not fit, ExecutorError for an executor that cannot be set up."""
    from optuna.trial import TrialState

    from tether_viz.studies.executor import cluster_threads, default_workers

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    study = _study(design, out_dir, resume)
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):  # cut off in flight: run them again
        study.enqueue_trial(t.params, user_attrs={"rerun_of": t.number})
        study.tell(t.number, state=TrialState.FAIL)
    twins = _TwinCache(out_dir)
    distributions = {v.key: v.distribution() for v in design.variables}
    batch = workers or (cluster_threads(scheduler) if scheduler is not None else default_workers())
    ran = 0

    def finished():
        return sum(trial_status(t) in ("ok", "failed") for t in study.get_trials(deepcopy=False))

    while (left := design.trials - finished()) > 0:
        trials = [study.ask(distributions) for _ in range(min(batch, left))]
        jobs, pending = [], {}
        seen = {_params_key(t.params): t for t in study.get_trials(deepcopy=False) if trial_status(t) == "ok"}
        for trial in trials:
            old = seen.get(_params_key(trial.params))
            if old is not None:  # the sampler proposed a design already run: its numbers, not a new run
                trial.set_user_attr("repeat_of", old.user_attrs.get("repeat_of", old.number))
                _record(study, design, trial, old.user_attrs["metrics"])
                continue
            try:
                jobs.append(Job(trial.number, "tethered", design.scenario(trial.params)))
                twin = design.twin(trial.params)
            except ScenarioError as err:  # the variables give no valid scenario: a failed trial
                jobs = [j for j in jobs if j.index != trial.number]
                _tell_failed(study, trial, f"ScenarioError: {err}")
                continue
            key = hashlib.sha256(json.dumps(twin.document(), sort_keys=True, default=str).encode()).hexdigest()[:20]
            if key not in twins and key not in pending:
                pending[key] = Job(-1 - len(pending), "untethered", twin)
            trial.set_user_attr("twin", key)
        outcomes = run_jobs(
            [*jobs, *pending.values()],
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            desc=f"{design.name}: {finished()}/{design.trials}",
            task=task,
        )
        by_index = {o.index: o for o in outcomes}
        for key, job in pending.items():
            twins.add(key, by_index[job.index])
        for trial in trials:
            if trial.number in by_index:
                _tell(study, design, trial, by_index[trial.number], twins)
                ran += 1
        write_outputs(design, study, out_dir, figures=figures)
    rows, front = write_outputs(design, study, out_dir, figures=figures)
    return DesignRun(rows, front, ran, out_dir)


def _params_key(params: dict) -> str:
    return json.dumps(params, sort_keys=True)


def _tell_failed(study, trial, error: str):
    from optuna.trial import TrialState

    trial.set_user_attr("status", "failed")
    trial.set_user_attr("metrics", {"error": error})
    study.tell(trial, state=TrialState.FAIL)


def _tell(study, design: Design, trial, outcome: Outcome, twins):
    """Tell the study a trial's outcome: its objectives and constraint violations, or that it failed."""
    twin = twins.get(trial.user_attrs["twin"])
    if not outcome.ok or twin is None:
        _tell_failed(study, trial, outcome.error or "the untethered twin failed")
        return
    for who, summary in (("the design", outcome.summary), ("its untethered twin", twin)):
        if summary["stop_reason"] not in REENTERED:  # e.g. a swing too short to bring the bare capsule down
            _tell_failed(study, trial, f"{who} did not re-enter: {summary['stop_message']}")
            return
    _record(study, design, trial, metrics(outcome.summary, twin))


def _record(study, design: Design, trial, values: dict):
    """Tell the study a trial's metrics: its objectives and constraint violations (or that an objective is missing)."""
    objective = [values.get(m) for m, _ in design.objectives]
    if any(v is None or not math.isfinite(v) for v in objective):
        _tell_failed(
            study, trial, f"no value for an objective: {dict(zip([m for m, _ in design.objectives], objective))}"
        )
        return
    violations = [c.violation(values.get(c.metric)) for c in design.constraints]
    for c, v in zip(design.constraints, violations):
        trial.set_constraint(c.metric, min(v, 1e300))  # <= 0: feasible
    trial.set_user_attr("status", "ok")
    trial.set_user_attr("feasible", all(v <= 0 for v in violations))
    trial.set_user_attr(
        "metrics",
        {
            k: values.get(k)
            for k in dict.fromkeys(
                [*OUTPUTS, *(m for m, _ in design.objectives), *(c.metric for c in design.constraints)]
            )
        },
    )
    study.tell(trial, objective)


class _TwinCache:
    """The untethered twins' summaries, by their scenario document, kept in twins.jsonl (a resumed search reuses
    them)."""

    def __init__(self, out_dir: Path):
        self.path = out_dir / "twins.jsonl"
        self.summaries = {}
        bad = []
        for n, line in enumerate(whole_lines(self.path), start=1):
            item = json_item(line)
            try:
                self.summaries[item["key"]] = Summary.from_mapping(item["summary"])
            except (TypeError, KeyError, AttributeError, ValueError):  # failing its checksum: the twin runs again
                bad.append(n)
        warn_dropped(self.path, "lines", bad)

    def __contains__(self, key):
        return key in self.summaries

    def get(self, key):
        return self.summaries.get(key)

    def add(self, key: str, outcome: Outcome):
        if outcome.ok:
            self.summaries[key] = outcome.summary
            with LineLog(self.path) as log:
                log.write(json_line({"key": key, "summary": outcome.summary.to_json()}))


def write_outputs(design: Design, study, out_dir: Path, figures: bool = True) -> tuple[list, list]:
    """trials.csv (every trial), pareto.csv and front/*.toml (the feasible non-dominated designs), front.png."""
    import tomli_w

    rows = [_row(design, t) for t in study.get_trials(deepcopy=False)]
    cols = columns(design)
    write_csv(rows, cols, out_dir / "trials.csv")
    front = sorted(pareto(rows, design.objectives), key=lambda r: r[design.objectives[0][0]])
    write_csv(front, cols, out_dir / "pareto.csv")
    front_dir = out_dir / "front"
    front_dir.mkdir(exist_ok=True)
    for old in front_dir.glob("*.toml"):
        old.unlink()
    for r in front:
        values = {v.key: r[v.key] for v in design.variables}
        doc = design.scenario(values).document()
        doc["name"] = f"{design.name}_trial{r['trial']}"
        doc["description"] = f"design search {design.name}, trial {r['trial']}: " + ", ".join(
            f"{m} = {r[m]:.4g}" for m, _ in design.objectives
        )
        with replacing(front_dir / f"{file_stem(doc['name'])}.toml") as f:
            f.write(tomli_w.dumps(doc).encode("utf-8"))
    if figures:
        from tether_viz.studies import design_plots, plots

        plots.save({"front.png": design_plots.front_figure(design, rows, front)}, out_dir)
    return rows, front
