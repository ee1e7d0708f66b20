"""The design search: its file's errors, dominance and the metrics against the twin by hand, a small real search
whose front designs `tether-viz run` reproduces, and a search resumed without repeating a trial."""

import csv
import json
import subprocess
import sys
import tomllib

import pytest

from tether_viz.run.result import Summary
from tether_viz.studies import design as ds

BASE = """name = "short"
[tether]
length_km = 20.0
diameter_mm = 1.0
failure = "break"
[run]
end_altitude_km = 120.0
output_step_s = 10.0
"""

DESIGN = """name = "small"
base = "base.toml"
trials = {trials}
seed = 3
population = 2
[variables]
"tether.material" = ["zylon", "nextel720"]
"tether.diameter_mm" = {{ low = 0.5, high = 4.0, log = true }}
[objectives]
tether_mass_kg = "minimize"
peak_heat_flux_decrease_pct = "maximize"
[constraints]
tether_mass_kg = {{ max = 1000.0 }}
"""


def _write(tmp_path, trials=3, text=None):
    (tmp_path / "base.toml").write_text(BASE, encoding="utf-8")
    path = tmp_path / "small.toml"
    path.write_text(text or DESIGN.format(trials=trials), encoding="utf-8")
    return path


BAD = {
    "unknown key": ("budget = 3\n", "budget: unknown key"),
    "unknown variable": ('[variables]\n"tether.colour" = ["red"]\n', "tether.colour: not a scenario key"),
    "empty range": ('[variables]\n"tether.diameter_mm" = { low = 2.0, high = 1.0 }\n', "variables.tether.diameter_mm"),
    "bad direction": ('[objectives]\ntether_mass_kg = "smallest"\n', "objectives.tether_mass_kg: 'smallest'"),
    "unknown metric": ('[objectives]\nhappiness = "maximize"\n', "objectives.happiness: not a metric"),
    "bad constraint": ("[constraints]\ntether_mass_kg = { below = 3 }\n", "constraints.tether_mass_kg"),
    "out of the scenario's range": (
        '[variables]\n"tether.diameter_mm" = { low = 1.0, high = 500.0 }\n',
        "variables.tether.diameter_mm: 500.0 gives no valid scenario",
    ),
    "fixed and searched": ('fixed = { "tether.diameter_mm" = 1.0 }\n', "fixed.tether.diameter_mm: is also a variable"),
    "a choice that is no material": (
        '[variables]\n"tether.material" = ["zylon", "unobtainium", "sic"]\n',
        "variables.tether.material: 'unobtainium' gives no valid scenario",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_design_file_names_the_key(tmp_path, case):
    extra, phrase = BAD[case]
    design = DESIGN.format(trials=3)
    path = _write(tmp_path, text=_merge(design, extra) if extra.startswith("[") else extra + design)
    with pytest.raises(ds.DesignError) as info:
        ds.load_design(path)
    assert str(info.value).startswith(f"{path}: ") and phrase in str(info.value), str(info.value)


def _merge(text: str, table: str) -> str:
    """The design text with one table's lines replaced by ``table``."""
    name = table.splitlines()[0]
    lines, out, skip = text.splitlines(), [], False
    for line in lines:
        if line.startswith("["):
            skip = line == name
            if skip:
                out += table.strip().splitlines()
                continue
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def test_the_command_exits_2_naming_the_key(tmp_path):
    path = _write(tmp_path, text=_merge(DESIGN.format(trials=3), BAD["bad direction"][0]))
    proc = subprocess.run(
        [sys.executable, "-m", "tether_viz", "design", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "objectives.tether_mass_kg" in proc.stderr and "Traceback" not in proc.stderr


def test_dominance_by_hand():
    objectives = (("mass", "minimize"), ("gain", "maximize"))
    rows = [
        {"trial": 0, "status": "ok", "feasible": True, "mass": 1.0, "gain": 1.0},
        {"trial": 1, "status": "ok", "feasible": True, "mass": 2.0, "gain": 3.0},
        {"trial": 2, "status": "ok", "feasible": True, "mass": 2.0, "gain": 2.0},  # dominated by 1
        {"trial": 3, "status": "ok", "feasible": True, "mass": 3.0, "gain": 3.0},  # dominated by 1
        {"trial": 4, "status": "ok", "feasible": False, "mass": 0.5, "gain": 9.0},  # infeasible
        {"trial": 5, "status": "failed", "feasible": None, "mass": 0.1, "gain": 9.0},
        {"trial": 6, "status": "ok", "feasible": True, "mass": 4.0, "gain": 5.0},
    ]
    assert [r["trial"] for r in ds.pareto(rows, objectives)] == [0, 1, 6]


def test_constraint_violation():
    c = ds.Constraint("x", low=1.0, high=3.0)
    assert c.violation(2.0) <= 0 and c.violation(0.5) == 0.5 and c.violation(4.0) == 1.0
    assert c.violation(None) == float("inf")


def _summary(**values):
    base = {"links": 4, "peak_heat_flux_W_m2": 1.0e6, "peak_surface_temperature_K": 2000.0}
    return Summary.from_mapping({**base, "peak_heat_flux_time_s": 2500.0, "tether_length_at_end_km": 20.0, **values})


@pytest.mark.parametrize(
    "values, attached",
    [
        ({}, 1.0),  # intact
        ({"tether_break_time_s": 2400.0, "tether_length_at_end_km": 5.0}, 1.0),  # a link lost, three left
        ({"tether_break_time_s": 2400.0, "tether_length_at_end_km": 0.0}, 0.0),  # the last link went before
        ({"tether_break_time_s": 2600.0, "tether_length_at_end_km": 0.0}, 1.0),  # ... and after the peak
        ({"tether_cut_time_s": 2000.0, "tether_length_at_end_km": 0.0}, 0.0),  # let go before the peak
    ],
)
def test_attached_at_peak_heating(values, attached):
    twin = _summary(links=0, peak_heat_flux_W_m2=1.25e6, peak_surface_temperature_K=2100.0)
    m = ds.metrics(_summary(**values), twin)
    assert m["attached_at_peak_heating"] == attached
    assert m["peak_heat_flux_decrease_pct"] == pytest.approx(20.0)  # 1 - 1.0/1.25
    assert m["peak_surface_temperature_decrease_K"] == pytest.approx(100.0)


def _rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def small_search(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("design")
    design = ds.load_design(_write(tmp, trials=3))
    run = ds.run_design(design, tmp / "out", workers=2, progress=False)
    return design, run, tmp


def test_a_small_search_writes_every_trial_and_its_front(small_search):
    design, run, tmp = small_search
    rows = _rows(tmp / "out" / "trials.csv")
    assert [r["trial"] for r in rows] == ["0", "1", "2"] and all(r["status"] == "ok" for r in rows)
    for r in rows:  # the mass is the line's: density x area x length, by hand
        density = {"zylon": 1560.0, "nextel720": 3400.0}[r["tether.material"]]
        d = float(r["tether.diameter_mm"]) * 1e-3
        assert float(r["tether_mass_kg"]) == pytest.approx(density * 3.141592653589793 * d * d / 4 * 20e3, rel=1e-12)
    front = _rows(tmp / "out" / "pareto.csv")
    assert front and len(front) == len(run.front) and (tmp / "out" / "front.png").stat().st_size > 10_000
    assert {f.name for f in (tmp / "out" / "front").glob("*.toml")} == {f"small_trial{r['trial']}.toml" for r in front}


def test_a_front_design_reruns_to_its_numbers(small_search):
    _, run, tmp = small_search
    r = run.front[0]
    path = tmp / "out" / "front" / f"small_trial{r['trial']}.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert doc["tether"]["material"] == r["tether.material"]
    proc = subprocess.run(
        [sys.executable, "-m", "tether_viz", "run", str(path), "--json", "-q", "--no-rrd", "--no-mcap"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["tether_mass_kg"] == r["tether_mass_kg"]
    assert summary["peak_heat_flux_W_m2"] == r["peak_heat_flux_W_m2"]


def test_a_folder_is_not_overwritten_without_resume(small_search):
    design, _, tmp = small_search
    with pytest.raises(ds.DesignError, match="--resume"):
        ds.run_design(design, tmp / "out", workers=1, progress=False)


def test_resume_completes_the_budget_without_repeating_a_trial(tmp_path):
    design = ds.load_design(_write(tmp_path, trials=2))
    first = ds.run_design(design, tmp_path / "out", workers=2, progress=False)
    # a search killed while a trial ran: the journal holds a trial that never finished
    study = ds._study(design, tmp_path / "out", resume=True)
    lost = study.ask({v.key: v.distribution() for v in design.variables})
    more = ds.load_design(_write(tmp_path, trials=4))
    second = ds.run_design(more, tmp_path / "out", workers=2, progress=False, resume=True)
    done = [r for r in second.rows if r["status"] == "ok"]
    repeats = [r for r in done if r["repeat_of"] is not None]  # designs the sampler proposed again: not re-run
    assert second.ran + len(repeats) == 2  # the budget's two more trials, one of them the lost trial run again
    assert len(done) == 4 and [r for r in second.rows if r["trial"] == lost.number][0]["status"] == "interrupted"
    for old in first.rows:  # the first search's trials are kept as they were, not run again
        assert [r for r in second.rows if r["trial"] == old["trial"]][0] == old
    rerun = [r for r in done if r["trial"] > lost.number and r["tether.material"] == lost.params["tether.material"]]
    assert any(r["tether.diameter_mm"] == lost.params["tether.diameter_mm"] for r in rerun)


def test_a_killed_search_resumes_without_repeating_a_trial(tmp_path):
    """SIGKILL the command mid-search (workers 1: one trial a batch), then --resume: every trial finished before
    the kill keeps its numbers, the budget completes, and no finished design is run twice."""
    import os
    import signal
    import time

    path = _write(tmp_path, trials=8)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "tether_viz", "design", str(path), "--out", str(out), "--workers", "1", "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "trials.csv").exists() and len(_rows(out / "trials.csv")) >= 2:
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    before = {r["trial"]: r for r in _rows(out / "trials.csv") if r["status"] == "ok"}
    assert 2 <= len(before) < 8, "the search finished before it could be killed"
    proc = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    after = _rows(out / "trials.csv")
    done = [r for r in after if r["status"] == "ok"]
    assert len(done) == 8
    assert all(
        {k: r[k] for k in r if k != "repeat_of"} == {k: before[r["trial"]][k] for k in r if k != "repeat_of"}
        for r in done
        if r["trial"] in before
    )
    designs = [(r["tether.material"], r["tether.diameter_mm"]) for r in done if not r["repeat_of"]]
    assert len(designs) == len(set(designs))  # each finished design ran once


def test_on_a_dask_cluster_the_search_is_the_same(tmp_path, small_search):
    """The same design on a Dask LocalCluster (2 workers: batches of 2, as the local search) gives the same trials."""
    distributed = pytest.importorskip("dask.distributed")
    design, local, _ = small_search
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster:
        run = ds.run_design(design, tmp_path / "out", scheduler=cluster.scheduler_address, progress=False)
    assert run.rows == local.rows


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path, monkeypatch, capsys):
    pytest.importorskip("dask.distributed")
    from tether_viz.cli import main
    from tether_viz.studies import executor

    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", "1s")
    path = _write(tmp_path, trials=2)
    assert main(["design", str(path), "--out", str(tmp_path / "out"), "-q", "--dask", "tcp://127.0.0.1:9"]) == 2
    assert "tether-viz design: error: cannot reach the Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err


def test_a_failed_trial_says_why(tmp_path):
    """A design whose twin does not come down (a 1 km swing leaves the bare capsule in orbit) is a failed trial with
    its reason in trials.csv."""
    text = DESIGN.format(trials=2).replace(
        '"tether.material" = ["zylon", "nextel720"]', '"tether.length_km" = { low = 1.0, high = 1.5 }'
    )
    design = ds.load_design(_write(tmp_path, text=text))
    run = ds.run_design(design, tmp_path / "out", workers=2, progress=False)
    rows = _rows(tmp_path / "out" / "trials.csv")
    assert [r["status"] for r in rows] == ["failed", "failed"] and not run.front
    assert all("did not re-enter" in r["error"] for r in rows), [r["error"] for r in rows]


def test_a_damaged_journal_resumes_or_is_refused_naming_it(small_search, tmp_path):
    """Seeded damage to a finished search's journal (bytes flipped, a cut, a range repeated, a line of garbage):
    resuming reads it back (a cut loses the trials after it, a trial cut before it was told is "interrupted") or
    refuses it naming the journal; never another exception (500 such damages tried by hand: 348 refused, 152 read
    back)."""
    import random
    import shutil

    from fault_support import DAMAGES, damage

    design, run, tmp = small_search
    good = (tmp / "out" / ds.JOURNAL).read_bytes()
    rng = random.Random(2026_12_22)
    outcomes = {"read": 0, "refused": 0}
    for i in range(60):
        b = damage(good, DAMAGES[i % 4], rng)
        out = tmp_path / f"d{i}"
        shutil.copytree(tmp / "out", out)
        (out / ds.JOURNAL).write_bytes(bytes(b))
        try:
            study = ds._study(design, out, resume=True)
        except ds.DesignError as err:
            assert str(err).startswith(f"{out / ds.JOURNAL}: the search's journal is damaged: "), str(err)
            outcomes["refused"] += 1
            continue
        rows, _ = ds.write_outputs(design, study, out, figures=False)  # what a resumed search writes first
        assert len(rows) <= len(run.rows) and all(r["status"] in ("ok", "failed", "interrupted") for r in rows)
        outcomes["read"] += 1
    assert outcomes["read"] and outcomes["refused"]  # both ways out are taken
