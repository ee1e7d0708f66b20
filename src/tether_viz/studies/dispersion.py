"""Dispersions: Monte Carlo over uncertain scenario keys. The dispersion file, its samples and running them.

A dispersion file (TOML) names a base scenario, the number of samples, a seed and a distribution for
any numeric scenario key::

    base = "../paper_20km_1mm.toml"      # relative to the dispersion file
    samples = 200
    seed = 20240611
    twins = true                         # also run each sample's untethered twin (tether.links = 0)
    [inputs]
    "atmosphere.density_scale" = { distribution = "truncated_normal", mean = 1.0, std = 0.15, low = 0.5, high = 1.5 }
    "release.cut_angle_deg"    = { distribution = "normal", mean = 0.0, std = 1.0 }
    "release.swing_start_deg"  = { distribution = "uniform", low = 40.0, high = 50.0 }

Sample k's inputs come from its own generator, ``SeedSequence(seed).spawn(samples)[k]`` (one further
child stream per input key), so they never depend on the executor, the order in which samples finish,
a resume, the order of the keys in the file or the number of samples.

Each sample runs as one or two jobs (``batch``): its case and, with twins, its untethered twin; its
outputs are the run's summary and its footprint (``footprint``: Earth-fixed points, ground track). Each
finished sample is appended (and flushed) to ``DIR/samples.csv`` as it arrives (``tables.RowLog``);
``--resume`` reads it back and runs only the missing sample ids. The final table ``DIR/table.csv`` is in
sample order; ``statistics.csv`` (mean, standard deviation, their confidence intervals, percentiles),
``sensitivity.csv`` (Spearman rank correlation of each input with each output; both from ``stats``) and
the figures (``plots``) follow.

Longitudes (every column whose name contains ``longitude_deg``) are angles: their statistics, ranks and
plots use the values unwrapped about their circular mean, so a footprint across ±180° stays one cluster.
"""

import json
import math
import tomllib
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tether_viz.studies.folder_lock import one_at_a_time
from tether_viz.studies import dispersion_plots
from tether_viz.studies import plots
from tether_viz.studies import tables
from tether_viz.record.whole_file import replacing
from tether_viz.studies.batch import Job, Outcome, dotted_keys, run_job, run_jobs, untethered_twin
from tether_viz.scenario.case import Scenario, ScenarioError, load_scenario, toml_key
from tether_viz.scenario.keys import SCHEMA, all_keys
from tether_viz.scenario.text import label_problem
from tether_viz.studies.stats import sensitivity, statistics_table

DISPERSION_KEYS = {"base", "name", "description", "samples", "seed", "twins", "inputs"}
DISTRIBUTIONS = {
    "normal": ("mean", "std"),
    "uniform": ("low", "high"),
    "truncated_normal": ("mean", "std", "low", "high"),
}
OUTPUTS = (
    "peak_heat_flux_W_m2",
    "peak_surface_temperature_K",
    "beta_equiv_kg_m2",
    "flight_time_s",
    "downrange_km",
    "end_latitude_deg",
    "end_longitude_deg",
    "release_latitude_deg",
    "release_longitude_deg",
    "release_altitude_km",
    "release_speed_m_s",
    "release_flight_path_angle_deg",
    "min_tether_safety_factor",
    "tether_would_break_altitude_km",
    "stop_reason",
)
TWIN_OUTPUTS = (
    "peak_heat_flux_W_m2",
    "peak_surface_temperature_K",
    "beta_equiv_kg_m2",
    "flight_time_s",
    "downrange_km",
    "end_latitude_deg",
    "end_longitude_deg",
    "stop_reason",
)
TEXT_COLUMNS = {"status", "stop_reason", "untethered_stop_reason"}
STAT_OUTPUTS = (
    "peak_heat_flux_W_m2",
    "peak_surface_temperature_K",
    "beta_equiv_kg_m2",
    "flight_time_s",
    "downrange_km",
    "end_longitude_deg",
)
"""The outputs summarised in statistics.csv, ranked in sensitivity.csv and plotted (with their twins')."""


class DispersionError(ValueError):
    """An invalid dispersion file or an output folder that does not fit it."""


# ----------------------------------------------------------------------------------------- the file


@dataclass(frozen=True)
class Input:
    """One uncertain scenario key and its distribution."""

    key: str
    distribution: str
    params: tuple  # ((name, value), ...) in DISTRIBUTIONS order
    integer: bool = False

    def draw(self, rng: np.random.Generator):
        d = dict(self.params)
        if self.distribution == "normal":
            x = d["mean"] + d["std"] * rng.standard_normal()
        elif self.distribution == "uniform":
            x = d["low"] + (d["high"] - d["low"]) * rng.random()
        else:
            u = rng.random()
            if d["std"] == 0:
                x = min(max(d["mean"], d["low"]), d["high"])
            else:
                from scipy.stats import truncnorm

                a, b = (d["low"] - d["mean"]) / d["std"], (d["high"] - d["mean"]) / d["std"]
                x = float(truncnorm.ppf(u, a, b, loc=d["mean"], scale=d["std"]))
                x = min(max(x, d["low"]), d["high"])
        return int(round(x)) if self.integer else float(x)


@dataclass(frozen=True)
class Dispersion:
    """A validated dispersion: the base scenario, the uncertain inputs, the sample count and seed."""

    name: str
    description: str
    base: Scenario
    samples: int
    seed: int
    twins: bool
    inputs: tuple  # (Input, ...)
    source: str

    @property
    def input_keys(self) -> list[str]:
        return [i.key for i in self.inputs]

    def columns(self) -> list[str]:
        cols = ["sample", "status", *self.input_keys, *OUTPUTS]
        if self.twins:
            cols += [f"untethered_{k}" for k in TWIN_OUTPUTS]
        return cols

    def values(self, k: int) -> dict:
        """The inputs of sample k (0-based)."""
        return sample_values(self.inputs, self.seed, self.samples, [k])[0]

    def all_values(self) -> list[dict]:
        return sample_values(self.inputs, self.seed, self.samples, range(self.samples))

    def fingerprint(self) -> dict:
        """What must match for a resume to continue the same dispersion (the sample count may grow)."""
        return {
            "seed": self.seed,
            "twins": self.twins,
            "base": self.base.document(),
            "inputs": [[i.key, i.distribution, [list(p) for p in i.params]] for i in self.inputs],
        }


def sample_values(inputs, seed: int, samples: int, ks) -> list[dict]:
    """The inputs of samples ks: sample k draws from ``SeedSequence(seed).spawn(samples)[k]``.

    Each input key gets its own child stream of that sequence (keyed by a CRC of its name), so adding,
    removing or reordering keys leaves the other keys' values unchanged.
    """
    children = np.random.SeedSequence(seed).spawn(samples)
    out = []
    for k in ks:
        child = children[k]
        values = {}
        for inp in inputs:
            ss = np.random.SeedSequence(child.entropy, spawn_key=(*child.spawn_key, zlib.crc32(inp.key.encode())))
            values[inp.key] = inp.draw(np.random.default_rng(ss))
        out.append(values)
    return out


def _input_specs(path: str, inputs: dict) -> dict:
    """The [inputs] table as {dotted key: its distribution table}."""
    specs = dotted_keys(inputs, leaf=lambda v: not isinstance(v, dict) or "distribution" in v)
    for key, v in specs.items():
        if not isinstance(v, dict):
            raise DispersionError(
                f'{path}: [inputs] {key}: must be a table like {{ distribution = "normal", '
                f"mean = 1.0, std = 0.1 }}, got {v!r}"
            )
    return specs


def _number(path, where, name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise DispersionError(f"{path}: {where}: {name} must be a finite number, got {v!r}")
    return float(v)


def parse_input(path: str, key: str, spec: dict) -> Input:
    where = f"[inputs] {key}"
    known = set(all_keys())
    if key not in known:
        raise DispersionError(f"{path}: {where}: is not a scenario key; known keys: {', '.join(sorted(known))}")
    table, _, name = key.rpartition(".")
    kind = SCHEMA[table][name].kind
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if not ({int, float} & set(kinds)):
        raise DispersionError(f"{path}: {where}: is not a numeric key, cannot be dispersed")
    dist = spec.get("distribution")
    if dist not in DISTRIBUTIONS:
        raise DispersionError(f"{path}: {where}: distribution must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    need = DISTRIBUTIONS[dist]
    extra = set(spec) - {"distribution", *need}
    if extra:
        raise DispersionError(
            f"{path}: {where}: unknown parameter {sorted(extra)[0]!r} for {dist}; give {', '.join(need)}"
        )
    missing = [n for n in need if n not in spec]
    if missing:
        raise DispersionError(f"{path}: {where}: {dist} needs {', '.join(need)}; missing {', '.join(missing)}")
    params = {n: _number(path, where, n, spec[n]) for n in need}
    if "std" in params and params["std"] < 0:
        raise DispersionError(f"{path}: {where}: std must be >= 0, got {params['std']}")
    if "low" in params and params["low"] > params["high"]:
        raise DispersionError(f"{path}: {where}: low ({params['low']}) must not exceed high ({params['high']})")
    if dist == "truncated_normal" and params["std"] > 0 and params["low"] == params["high"]:
        raise DispersionError(f"{path}: {where}: low and high are equal; the interval is empty")
    return Input(key, dist, tuple((n, params[n]) for n in need), integer=(int in kinds and float not in kinds))


def load_dispersion(path: str | Path) -> Dispersion:
    """Read and validate a dispersion file (the base scenario and every input's distribution)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        doc = tomllib.loads(text)
    except FileNotFoundError:
        raise DispersionError(f"{path}: no such dispersion file") from None
    except tomllib.TOMLDecodeError as err:
        where = toml_key(text, err)
        raise DispersionError(f"{path}: {where + ': ' if where else ''}is not valid TOML ({err})") from None
    unknown = set(doc) - DISPERSION_KEYS
    if unknown:
        raise DispersionError(
            f"{path}: {sorted(unknown)[0]}: unknown key; allowed: {', '.join(sorted(DISPERSION_KEYS))}"
        )
    name, description = doc.get("name", path.stem), doc.get("description", "")
    bad = label_problem(name, description)
    if bad:
        raise DispersionError(f"{path}: {bad[0]}: {bad[1]}")
    if not isinstance(doc.get("base"), str):
        raise DispersionError(f"{path}: base: missing; must name the base scenario file (relative to this file)")
    base = load_scenario(path.parent / doc["base"])
    samples, seed = doc.get("samples"), doc.get("seed")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise DispersionError(f"{path}: samples: must be a positive integer, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise DispersionError(
            f"{path}: seed: "
            + ("missing" if seed is None else f"must be a non-negative integer, got {seed!r}")
            + "; the seed makes the dispersion reproducible, e.g. seed = 1"
        )
    twins = doc.get("twins", False)
    if not isinstance(twins, bool):
        raise DispersionError(f"{path}: twins: must be true or false, got {twins!r}")
    specs = _input_specs(str(path), doc.get("inputs", {}))
    if not specs:
        raise DispersionError(
            f"{path}: inputs: is empty; give at least one key, e.g. "
            '"atmosphere.density_scale" = { distribution = "normal", mean = 1.0, std = 0.1 }'
        )
    inputs = tuple(parse_input(str(path), k, v) for k, v in specs.items())
    return Dispersion(name, description, base, samples, seed, twins, inputs, str(path))


# ------------------------------------------------------------------------------------------ samples


def sample_jobs(disp: Dispersion, index: int, values: dict) -> list[Job]:
    """Sample ``index``'s runs (the base with ``values``): its case and, with twins, its untethered twin.
    Raises ScenarioError if the values make no valid scenario."""
    scenario = disp.base.with_values(values)
    jobs = [Job(index, "tethered", scenario, footprint=True)]
    if disp.twins:
        jobs.append(Job(index, "untethered", untethered_twin(scenario), footprint=True))
    return jobs


def _outputs(outcome: Outcome) -> dict:
    """A run's OUTPUTS: its summary's, as JSON values (infinities as None), and its footprint."""
    summary = outcome.summary.to_json()
    return {**{k: summary[k] for k in OUTPUTS if k in summary}, **outcome.footprint}


def sample_row(index: int, values: dict, tethered: Outcome, twin: Outcome | None = None) -> dict:
    """A sample's row from the Outcomes of its runs: its inputs, its status and its outputs (and its
    twin's, ``untethered_``); a failed run leaves its outputs empty, a failed case its twin's too."""
    row = {"sample": index, "status": "ok", **values}
    if not tethered.ok:
        row["status"] = tethered.status
        return row
    row.update(_outputs(tethered))
    if twin is not None:
        if twin.ok:
            out = _outputs(twin)
            row.update({f"untethered_{k}": out.get(k) for k in TWIN_OUTPUTS})
        else:
            row["status"] = f"failed (untethered twin): {twin.error}"
    return row


# ----------------------------------------------------------------------------------------------- run


@dataclass
class DispersionRun:
    rows: list  # typed rows in sample order
    statistics: list
    sensitivity: list
    ran: int  # samples run now (the others were already in samples.csv)
    out_dir: Path


def _check_resume(out_dir: Path, resume: bool, meta: dict):
    """Refuse to overwrite finished samples without ``resume``, or to resume another dispersion's folder."""
    log_path, meta_path = out_dir / "samples.csv", out_dir / "dispersion.json"
    if log_path.exists() and not resume:
        n_done = len(tables.read_log(log_path))
        if n_done:
            raise DispersionError(
                f"{log_path} already holds {n_done} finished samples; pass --resume to complete "
                "the dispersion, or choose another --out (or delete the folder) to start afresh"
            )
    if resume and meta_path.exists():
        old = json.loads(meta_path.read_text(encoding="utf-8"))
        for k in ("seed", "twins", "base", "inputs", "columns"):
            if old.get(k) != json.loads(json.dumps(meta[k])):
                raise DispersionError(
                    f"{out_dir}: cannot resume: the dispersion's {k} differs from the one that wrote this folder"
                )


@one_at_a_time
def run_dispersion(
    disp: Dispersion,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler=None,
    progress: bool = True,
    resume: bool = False,
    parquet: bool = False,
    figures: bool = True,
    task=run_job,
) -> DispersionRun:
    """Run the samples not yet in ``out_dir/samples.csv`` (all of them unless resuming), appending each
    to it as it finishes, then write table.csv (and table.parquet), statistics.csv, sensitivity.csv and
    the figures. ``task`` runs one job (``batch.run_job``). Raises DispersionError for an output folder
    that does not fit, TableError for an unreadable log or no pyarrow, ExecutorError for an executor that
    cannot be set up."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path, meta_path = out_dir / "samples.csv", out_dir / "dispersion.json"
    columns = disp.columns()
    meta = {"name": disp.name, "samples": disp.samples, **disp.fingerprint(), "columns": columns}
    _check_resume(out_dir, resume, meta)
    if not resume or not log_path.exists():
        log_path.unlink(missing_ok=True)
    with replacing(meta_path) as f:  # whole or not at all: a resume reads it
        f.write(json.dumps(meta, indent=1, default=str).encode("utf-8"))
    done = tables.read_log(log_path, columns, heal=True)
    todo = [k for k in range(disp.samples) if k not in done]
    values = dict(zip(todo, sample_values(disp.inputs, disp.seed, disp.samples, todo)))
    roles = 2 if disp.twins else 1
    arrived = {}  # sample -> {role: Outcome} until all its runs are in
    with tables.RowLog(log_path, columns) as log:

        def on_outcome(outcome: Outcome):
            got = arrived.setdefault(outcome.index, {})
            got[outcome.role] = outcome
            if len(got) == roles:
                del arrived[outcome.index]
                log.append(sample_row(outcome.index, values[outcome.index], got["tethered"], got.get("untethered")))

        jobs = []
        for k in todo:
            try:
                jobs += sample_jobs(disp, k, values[k])
            except ScenarioError as err:  # e.g. a negative mass: the sample is in the table with its reason
                log.append(sample_row(k, values[k], Outcome.failure(k, "tethered", err)))
        run_jobs(
            jobs,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            on_outcome=on_outcome,
            desc=disp.name,
            task=task,
        )
    return _write_outputs(disp, out_dir, parquet=parquet, figures=figures, ran=len(todo))


def stat_outputs(disp: Dispersion) -> list[str]:
    """The columns summarised and ranked: STAT_OUTPUTS, and their twins' with twins."""
    outs = list(STAT_OUTPUTS)
    if disp.twins:
        outs += [f"untethered_{k}" for k in STAT_OUTPUTS]
    return outs


def _write_outputs(disp: Dispersion, out_dir: Path, parquet=False, figures=True, ran=0) -> DispersionRun:
    """Write the final table, statistics, sensitivity and figures from samples.csv."""
    columns = disp.columns()
    done = tables.read_log(out_dir / "samples.csv", columns)
    raw = [done[k] for k in sorted(done) if k < disp.samples]
    tables.write_csv(raw, columns, out_dir / "table.csv")
    rows = [tables.typed(r, text=TEXT_COLUMNS) for r in raw]
    if parquet:
        tables.write_parquet(rows, columns, out_dir / "table.parquet", text=TEXT_COLUMNS)
    outs = stat_outputs(disp)
    stats = statistics_table(rows, outs)
    tables.write_csv(stats, list(stats[0]), out_dir / "statistics.csv")
    ok = [r for r in rows if r.get("status") == "ok"]
    sens = sensitivity(ok, disp.input_keys, outs)
    if sens:
        tables.write_csv(sens, ["output", "rank", "input", "spearman_rho", "p_value"], out_dir / "sensitivity.csv")
    if figures and ok:
        plots.save(figures_of(disp, rows, sens), out_dir)
    return DispersionRun(rows, stats, sens, ran, out_dir)


def figures_of(disp: Dispersion, rows, sens) -> dict:
    """The figures {file name: Figure}: histograms.png, footprint.png and sensitivity.png (plots)."""
    return dispersion_plots.figure_set(disp.name, rows, sens, disp.input_keys, STAT_OUTPUTS, disp.twins)
