"""Dispersions: reproducible sampling, the footprint figure, local vs Dask, failures, kill and resume."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tether_viz.studies import batch
from tether_viz.studies import tables
from tether_viz.studies import dispersion as dp
from tether_viz.cli import main

ROOT = Path(__file__).resolve().parents[1]

BASE = """
name = "short"
[tether]
length_km = 20.0
diameter_mm = 1.0
links = {links}
[release]
altitude_km = 120.0
speed_m_s = 7600.0
flight_path_angle_deg = -1.5
[run]
end_altitude_km = 60.0
output_step_s = 5.0
"""

INPUTS = """
[inputs]
"atmosphere.density_scale" = { distribution = "truncated_normal", mean = 1.0, std = 0.15, low = 0.5, high = 1.5 }
"capsule.drag_scale" = { distribution = "normal", mean = 1.0, std = 0.05 }
"release.flight_path_angle_deg" = { distribution = "uniform", low = -2.0, high = -1.0 }
"""


def make(tmp_path, samples=4, seed=1, links=0, twins=False, inputs=INPUTS, name="d"):
    (tmp_path / f"base{links}.toml").write_text(BASE.format(links=links))
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'base = "base{links}.toml"\nsamples = {samples}\nseed = {seed}\n'
        f"twins = {'true' if twins else 'false'}\n{inputs}"
    )
    return dp.load_dispersion(path)


def run(disp, out, **kw):
    kw.setdefault("workers", 1)
    kw.setdefault("progress", False)
    kw.setdefault("figures", False)
    return dp.run_dispersion(disp, out, **kw)


# ------------------------------------------------------------------------------------------ sampling


def test_same_seed_same_table_and_a_different_seed_does_not(tmp_path):
    a = run(make(tmp_path, seed=7), tmp_path / "a")
    b = run(make(tmp_path, seed=7), tmp_path / "b", workers=2)
    c = run(make(tmp_path, seed=8), tmp_path / "c")
    ta, tb, tc = ((tmp_path / d / "table.csv").read_text() for d in "abc")
    assert ta == tb
    assert ta != tc
    assert [r["sample"] for r in a.rows] == [0, 1, 2, 3]
    assert all(r["status"] == "ok" for r in a.rows + b.rows + c.rows)
    assert all(r["stop_reason"] == "end altitude" and r["downrange_km"] > 500 for r in a.rows)


def test_a_samples_inputs_do_not_depend_on_the_sample_count_or_the_key_order(tmp_path):
    d4 = make(tmp_path, samples=4)
    d9 = make(tmp_path, samples=9)
    assert d4.values(2) == d9.values(2) == d9.all_values()[2]
    assert d4.values(2) != d4.values(3)
    lines = INPUTS.strip().splitlines()
    reordered = "\n".join([lines[0], *reversed(lines[1:])])
    assert make(tmp_path, inputs=reordered).values(2) == d4.values(2)


def test_distributions_draw_what_they_say():
    def draws(spec, n=2000):
        inp = dp.parse_input("<t>", "capsule.mass_kg", spec)
        return np.array([v["capsule.mass_kg"] for v in dp.sample_values([inp], 3, n, range(n))])

    x = draws({"distribution": "normal", "mean": 10.0, "std": 2.0})
    assert abs(x.mean() - 10.0) < 0.2 and abs(x.std() - 2.0) < 0.15
    x = draws({"distribution": "uniform", "low": 1.0, "high": 3.0})
    assert x.min() >= 1.0 and x.max() < 3.0 and abs(x.mean() - 2.0) < 0.05
    x = draws({"distribution": "truncated_normal", "mean": 1.0, "std": 0.5, "low": 0.8, "high": 1.5})
    assert x.min() >= 0.8 and x.max() <= 1.5 and x.min() < 0.83 and x.max() > 1.47
    x = draws({"distribution": "truncated_normal", "mean": 1.0, "std": 0.0, "low": 0.5, "high": 1.5}, n=5)
    assert (x == 1.0).all()
    links = dp.parse_input("<t>", "tether.links", {"distribution": "uniform", "low": 1.0, "high": 3.0})
    assert all(isinstance(v["tether.links"], int) for v in dp.sample_values([links], 0, 5, range(5)))


@pytest.mark.parametrize(
    "inputs, message",
    [
        ('[inputs]\n"capsule.mass" = { distribution = "normal", mean = 1.0, std = 1.0 }', "not a scenario key"),
        ('[inputs]\n"capsule.mass_kg" = { distribution = "lognormal", mean = 1.0, std = 1.0 }', "distribution must be"),
        ('[inputs]\n"capsule.mass_kg" = { distribution = "normal", mean = 1.0 }', "missing std"),
        ('[inputs]\n"capsule.mass_kg" = { distribution = "normal", mean = 1.0, std = -1.0 }', "std must be >= 0"),
        ('[inputs]\n"capsule.mass_kg" = { distribution = "uniform", low = 2.0, high = 1.0 }', "must not exceed"),
        ('[inputs]\n"atmosphere.model" = { distribution = "uniform", low = 2.0, high = 3.0 }', "not a numeric key"),
        ("", "inputs: is empty"),
    ],
)
def test_bad_dispersion_files_name_the_key(tmp_path, inputs, message):
    with pytest.raises(dp.DispersionError, match=message):
        make(tmp_path, inputs=inputs)


@pytest.mark.parametrize(
    "seed, message", [(None, "seed: missing; "), (-1, "seed: must be a non-negative integer, got -1")]
)
def test_a_dispersion_without_a_usable_seed_says_so(tmp_path, seed, message):
    (tmp_path / "base0.toml").write_text(BASE.format(links=0))
    path = tmp_path / "d.toml"
    path.write_text('base = "base0.toml"\nsamples = 2\n' + ("" if seed is None else f"seed = {seed}\n") + INPUTS)
    with pytest.raises(dp.DispersionError, match=message):
        dp.load_dispersion(path)


def test_the_shipped_example_loads():
    d = dp.load_dispersion(ROOT / "scenarios" / "dispersions" / "paper_20km_1mm.toml")
    assert d.samples == 200 and d.twins and d.base.links == 4
    assert {
        "atmosphere.density_scale",
        "release.cut_angle_deg",
        "release.swing_start_deg",
        "capsule.drag_scale",
        "capsule.mass_kg",
    } == set(d.input_keys)
    assert all(0.5 <= d.values(k)["atmosphere.density_scale"] <= 1.5 for k in range(20))


# ---------------------------------------------------------------------------------------- statistics


def test_zero_spread_in_zero_spread_out(tmp_path):
    inputs = '[inputs]\n"capsule.drag_scale" = { distribution = "normal", mean = 1.0, std = 0.0 }'
    r = run(make(tmp_path, samples=3, inputs=inputs), tmp_path / "out")
    for s in r.statistics:
        assert s["n"] == 3 and s["std"] == 0.0 and s["mean_ci_low"] == s["mean"] == s["mean_ci_high"], s
    assert all(math.isnan(d["spearman_rho"]) for d in r.sensitivity)


# ------------------------------------------------------------------------ longitudes across ±180°

ACROSS = [178.0, 179.0, -179.9, -178.0]  # a landing cluster across the antimeridian
ACROSS_UNWRAPPED = [178.0, 179.0, 180.1, 182.0]  # by hand: -179.9 + 360, -178 + 360


def test_the_footprint_figure_keeps_a_cluster_across_the_antimeridian_together(tmp_path):
    import matplotlib.pyplot as plt

    disp = make(tmp_path, twins=True)
    twin_lon = [177.5, -179.5, -179.0]
    rows = [
        {
            "sample": k,
            "status": "ok",
            "end_longitude_deg": lon,
            "end_latitude_deg": 0.1 * k,
            "untethered_end_latitude_deg": -0.1 * k,
            "downrange_km": 900.0 + k,
            "peak_heat_flux_W_m2": 1.2e6,
            "untethered_end_longitude_deg": twin_lon[k % 3],
            "untethered_downrange_km": 800.0,
            "untethered_peak_heat_flux_W_m2": 1.7e6,
        }
        for k, lon in enumerate(ACROSS)
    ]
    figs = dp.figures_of(disp, rows, [])
    ax = figs["footprint.png"].axes[0]
    tethered, twins = (
        [c for c in ax.collections if c.get_label() == what][0].get_offsets()[:, 0]
        for what in ("tethered", "untethered twin")
    )
    np.testing.assert_allclose(tethered, ACROSS_UNWRAPPED)
    np.testing.assert_allclose(twins, [177.5, 180.5, 181.0, 177.5])  # -179.5 + 360, -179 + 360
    assert np.ptp(np.r_[tethered, twins]) < 5.0  # one cloud, not two at the edges of the map
    marks = [line.get_xdata()[0] for line in ax.lines if len(line.get_xdata()) == 2]  # the percentiles
    assert len(marks) == 6 and all(177.5 <= x <= 182.0 for x in marks)
    lo, hi = ax.get_xlim()
    assert lo < 177.5 and hi > 182.0 and hi - lo < 30.0  # cropped to the cloud
    figs["footprint.png"].canvas.draw()
    ticks = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert any(t.endswith("°E") for t in ticks) and any(t.endswith("°W") for t in ticks)
    assert all(t.endswith(("°E", "°W", "°")) for t in ticks)
    hist = figs["histograms.png"].axes[dp.STAT_OUTPUTS.index("end_longitude_deg")]
    left = [p.get_x() for p in hist.patches]
    right = [p.get_x() + p.get_width() for p in hist.patches]
    assert min(left) == pytest.approx(177.5) and max(right) == pytest.approx(182.0)
    for fig in figs.values():
        plt.close(fig)


# -------------------------------------------------------------------------------- executors, failures


def test_dask_local_cluster_gives_the_same_table_as_local_processes(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    disp = make(tmp_path, links=2, twins=True)
    run(disp, tmp_path / "local", workers=2, figures=True)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster:
        run(disp, tmp_path / "dask", scheduler=cluster.scheduler_address)
    local = (tmp_path / "local" / "table.csv").read_text()
    assert local == (tmp_path / "dask" / "table.csv").read_text()
    rows = dp.run_dispersion(disp, tmp_path / "local", resume=True, progress=False, figures=False).rows
    assert all(r["status"] == "ok" for r in rows)
    # the twin (no tether) heats more than the tethered capsule
    assert all(r["untethered_peak_heat_flux_W_m2"] > r["peak_heat_flux_W_m2"] for r in rows)
    for f in ("histograms.png", "footprint.png", "sensitivity.png", "statistics.csv", "sensitivity.csv"):
        assert (tmp_path / "local" / f).stat().st_size > 0


def test_a_failing_sample_is_recorded_and_the_others_run(tmp_path, capsys):
    inputs = '[inputs]\n"capsule.mass_kg" = { distribution = "normal", mean = 100.0, std = 300.0 }'
    make(tmp_path, samples=6, seed=3, inputs=inputs)
    assert main(["disperse", str(tmp_path / "d.toml"), "--out", str(tmp_path / "out"), "--workers", "2", "-q"]) == 1
    rows = [tables.typed(r, text=dp.TEXT_COLUMNS) for r in tables.read_log(tmp_path / "out" / "samples.csv").values()]
    assert len(rows) == 6
    failed = [r for r in rows if r["status"] != "ok"]
    ok = [r for r in rows if r["status"] == "ok"]
    assert failed and ok
    for r in failed:
        assert r["capsule.mass_kg"] <= 0 and "ScenarioError" in r["status"] and "mass_kg" in r["status"]
        assert r["peak_heat_flux_W_m2"] is None
    assert all(r["capsule.mass_kg"] > 0 and r["peak_heat_flux_W_m2"] > 0 for r in ok)
    assert f"{len(ok)} of 6 samples ok" in capsys.readouterr().out


def test_parquet_table(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    r = run(make(tmp_path, samples=2), tmp_path / "out", parquet=True)
    t = pq.read_table(tmp_path / "out" / "table.parquet").to_pylist()
    assert [row["sample"] for row in t] == [0, 1]
    assert t[1]["peak_heat_flux_W_m2"] == r.rows[1]["peak_heat_flux_W_m2"]


# ------------------------------------------------------------------------------------ kill and resume


def test_an_interrupted_run_keeps_its_samples_and_resume_completes_it(tmp_path):
    disp = make(tmp_path, samples=6)
    calls = []

    def interrupted_after_3(job):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(job.index)
        return batch.run_job(job)

    with pytest.raises(KeyboardInterrupt):
        run(disp, tmp_path / "out", task=interrupted_after_3)
    assert sorted(tables.read_log(tmp_path / "out" / "samples.csv")) == [0, 1, 2]
    with pytest.raises(dp.DispersionError, match="--resume"):  # never silently thrown away
        run(disp, tmp_path / "out")
    with pytest.raises(dp.DispersionError, match="seed differs"):
        run(make(tmp_path, samples=6, seed=2, name="other"), tmp_path / "out", resume=True)
    ran = []

    def counting(job):
        ran.append(job.index)
        return batch.run_job(job)

    r = run(disp, tmp_path / "out", resume=True, task=counting)
    assert sorted(ran) == [3, 4, 5] and r.ran == 3
    run(disp, tmp_path / "fresh")
    assert (tmp_path / "out" / "table.csv").read_text() == (tmp_path / "fresh" / "table.csv").read_text()
    # more samples later: the first six are kept, only the new ones run
    ran.clear()
    r = run(make(tmp_path, samples=8), tmp_path / "out", resume=True, task=counting)
    assert sorted(ran) == [6, 7] and len(r.rows) == 8


def test_a_killed_cli_run_resumes_without_repeating_samples(tmp_path):
    make(tmp_path, samples=30, links=2)  # more than it can finish before the kill
    out = tmp_path / "out"
    log = out / "samples.csv"
    cmd = [
        sys.executable,
        "-m",
        "tether_viz",
        "disperse",
        str(tmp_path / "d.toml"),
        "--out",
        str(out),
        "--workers",
        "1",
        "-q",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if log.exists() and len(log.read_text().splitlines()) >= 3:  # header + 2 samples
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    before = tables.read_log(log)
    assert 2 <= len(before) < 30, "the run finished before it could be killed"
    assert not (out / "table.csv").exists()
    r = dp.run_dispersion(
        dp.load_dispersion(tmp_path / "d.toml"), out, workers=1, progress=False, resume=True, figures=False
    )
    assert r.ran == 30 - len(before)
    after = tables.read_log(log)
    assert sorted(after) == list(range(30)) and len(log.read_text().splitlines()) == 31  # each sample once
    assert all(after[k] == before[k] for k in before)
    assert all(row["status"] == "ok" for row in r.rows)
