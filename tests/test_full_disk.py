"""A run, a study, a dispersion and a design search whose file system fills: exit 1 naming the file, the recordings
readable up to the failure, and --resume completing the table of an uninterrupted run once there is room again (a
design search: its budget, no finished trial run again).

The fault is a file-size limit (RLIMIT_FSIZE, set in the child: a write past it fails with EFBIG) and, as root, a
small tmpfs (ENOSPC). Each limit is taken from the files of an uninterrupted run, so that it falls inside the
recording's last chunk or inside a row of the table; that run, made here first, also fills numba's cache, so the
limited process writes only its outputs.
"""

import csv
import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fault_support import SHORT_BASE
from mcap.reader import make_reader

from tether_viz.cli import main
from tether_viz.record.mcap_log import McapRecorder
from tether_viz.record.readback import load_recording
from tether_viz.run.simulation import simulate
from tether_viz.scenario.case import load_scenario
from tether_viz.studies import design as ds
from tether_viz.studies import design_journal
from tether_viz.studies import dispersion as dp
from tether_viz.studies import sweep, tables

DISPERSION = """
base = "base.toml"
samples = 6
seed = 1
[inputs]
"atmosphere.density_scale" = { distribution = "truncated_normal", mean = 1.0, std = 0.15, low = 0.5, high = 1.5 }
"capsule.drag_scale" = { distribution = "normal", mean = 1.0, std = 0.05 }
"""
DESIGN = """
name = "small"
base = "base.toml"
trials = 4
seed = 3
population = 2
[variables]
"tether.diameter_mm" = { low = 0.5, high = 2.0 }
[objectives]
tether_mass_kg = "minimize"
peak_heat_flux_decrease_pct = "maximize"
"""
STUDY = 'base = "base.toml"\nequivalents = false\n[sweep]\n"tether.diameter_mm" = [1.0, 1.5]\n'
CLI_TIMEOUT_S = 120  # a run here takes about 5 s; before the fix a full .rrd hung forever


def files(tmp_path) -> Path:
    for name, text in (("base.toml", SHORT_BASE), ("d.toml", DISPERSION), ("s.toml", STUDY), ("g.toml", DESIGN)):
        (tmp_path / name).write_text(text)
    return tmp_path


def cli(args, cwd, limit=None) -> subprocess.CompletedProcess:
    """``tether-viz ARGS`` in a process whose files cannot grow past ``limit`` bytes (SIGXFSZ ignored, as CPython
    does: the write fails with EFBIG)."""

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run(
        [sys.executable, "-m", "tether_viz", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=CLI_TIMEOUT_S,
        preexec_fn=limited if limit is not None else None,
    )


def assert_clean_failure(proc, path, reason):
    assert proc.returncode == 1, proc.stderr
    assert f"tether-viz: could not write {path}: {reason}" in proc.stderr
    assert "Traceback" not in proc.stderr


# ------------------------------------------------------------------------------------------ a run


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    """The uninterrupted run's Result and MCAP file, and a size inside that file's last chunk."""
    d = files(tmp_path_factory.mktemp("clean"))
    result = simulate(load_scenario(d / "base.toml"), [McapRecorder(d / "clean.mcap")])
    with open(d / "clean.mcap", "rb") as f:
        last = make_reader(f).get_summary().chunk_indexes[-1]
    return result, last.chunk_start_offset + last.chunk_length // 2


def mounted_tmpfs(path: Path, size: int):
    """A tmpfs of ``size`` bytes at ``path`` (root only); skip without."""
    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a tmpfs needs root")
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    if proc.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")


@pytest.mark.parametrize("fault", ["file-size limit", "full tmpfs"])
def test_a_run_whose_recording_fills_the_disk_says_so_and_keeps_what_it_wrote(tmp_path, clean_run, fault):
    result, limit = clean_run
    d = files(tmp_path)
    if fault == "full tmpfs":
        mounted_tmpfs(d / "disk", limit)
        path, reason, limit = d / "disk" / "x.mcap", "No space left on device", None
    else:
        path, reason = d / "x.mcap", "File too large"
    try:
        proc = cli(["run", "base.toml", "--no-rrd", "--mcap", str(path), "-q"], d, limit)
        assert_clean_failure(proc, path, reason)
        rec = load_recording(path, salvage=True)  # whole records up to the failure, no summary
        n = len(rec.result.t)
        assert 0 < n < len(result.t) and not rec.complete
        for key, values in rec.result.series.items():  # every sample field, exact
            np.testing.assert_array_equal(values, result.series[key][:n], err_msg=key)
    finally:
        if fault == "full tmpfs":
            subprocess.run(["umount", str(d / "disk")], check=True)


def test_a_run_whose_rrd_fills_at_once_exits_and_does_not_hang(tmp_path, clean_run):
    """The .rrd's first flush (the globe) is past the limit: rerun-sdk's file sink stops there, and its next flush
    used to wait forever."""
    _, limit = clean_run
    d = files(tmp_path)
    proc = cli(["run", "base.toml", "--rrd", "x.rrd", "--mcap", "x.mcap", "-q"], d, limit)
    assert_clean_failure(proc, "x.rrd", "File too large")
    assert (d / "x.rrd").stat().st_size == limit


# --------------------------------------------------------------------------------- a dispersion, a study


def test_a_dispersion_stopped_by_a_full_disk_resumes_to_the_uninterrupted_table(tmp_path):
    d = files(tmp_path)
    disp = dp.load_dispersion(d / "d.toml")
    dp.run_dispersion(disp, d / "clean", workers=1, progress=False, figures=False)
    lines = (d / "clean" / "samples.csv").read_bytes().splitlines(keepends=True)  # the header, then samples 0-5
    limit = sum(map(len, lines[:5])) + len(lines[5]) // 2  # inside sample 4's row
    assert limit > (d / "clean" / "dispersion.json").stat().st_size
    proc = cli(["disperse", "d.toml", "--out", "out", "--workers", "1", "-q"], d, limit)
    assert_clean_failure(proc, "out/samples.csv", "File too large")
    assert "4 of 6 samples are in out/samples.csv" in proc.stderr and "--resume" in proc.stderr
    assert (d / "out" / "samples.csv").read_bytes() == b"".join(lines[:5])  # whole rows only
    assert main(["disperse", str(d / "d.toml"), "--out", str(d / "out"), "--workers", "1", "-q", "--resume"]) == 0
    assert (d / "out" / "table.csv").read_bytes() == (d / "clean" / "table.csv").read_bytes()
    assert len(tables.read_log(d / "out" / "samples.csv")) == 6


def test_a_study_stopped_by_a_full_disk_resumes_to_the_uninterrupted_table(tmp_path):
    d = files(tmp_path)
    sweep.run_study(sweep.load_study(d / "s.toml"), d / "clean", workers=1, progress=False)
    first, second = (d / "clean" / sweep.CASE_LOG).read_bytes().splitlines(keepends=True)
    proc = cli(["study", "s.toml", "--out", "out", "--workers", "1", "-q"], d, len(first) + len(second) // 2)
    assert_clean_failure(proc, "out/cases.jsonl", "File too large")
    assert "1 of 2 cases are in out/cases.jsonl" in proc.stderr
    assert (d / "out" / sweep.CASE_LOG).read_bytes() == first and not (d / "out" / "table.csv").exists()
    assert main(["study", str(d / "s.toml"), "--out", str(d / "out"), "--workers", "1", "-q", "--resume"]) == 0
    assert (d / "out" / "table.csv").read_bytes() == (d / "clean" / "table.csv").read_bytes()
    logged = (d / "out" / sweep.CASE_LOG).read_bytes().splitlines(keepends=True)
    assert len(logged) == 2 and logged[0] == first  # case 0 kept, not run again
    assert sorted(p.name for p in (d / "out").glob("*.png")) == sorted(p.name for p in (d / "clean").glob("*.png"))


# --------------------------------------------------------------------------------------------- a design search


def trial_rows(out: Path) -> list:
    with open(out / "trials.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_a_design_search_stopped_by_a_full_disk_resumes_its_budget_without_repeating_a_trial(tmp_path):
    """The limit falls inside the front figure (its largest file; one trial a batch): exit 1 naming it, then
    --resume completes the budget, the trials finished before keep their numbers and no design runs twice."""
    d = files(tmp_path)
    ds.run_design(ds.load_design(d / "g.toml"), d / "clean", workers=1, progress=False)
    proc = cli(
        ["design", "g.toml", "--out", "out", "--workers", "1", "-q"], d, (d / "clean" / "front.png").stat().st_size // 2
    )
    assert_clean_failure(proc, "out/front.png", "File too large")
    assert "out/study.journal" in proc.stderr and "--resume" in proc.stderr
    before = {r["trial"]: r for r in trial_rows(d / "out") if r["status"] == "ok"}
    assert 1 <= len(before) < 4
    assert main(["design", str(d / "g.toml"), "--out", str(d / "out"), "--workers", "1", "-q", "--resume"]) == 0
    done = [r for r in trial_rows(d / "out") if r["status"] == "ok"]
    assert len(done) == 4 and all(r == before[r["trial"]] for r in done if r["trial"] in before)
    designs = [r["tether.diameter_mm"] for r in done if not r["repeat_of"]]
    assert len(designs) == len(set(designs))


JOURNAL_SCRIPT = """
import resource, signal, sys
from pathlib import Path
from tether_viz.studies import design_journal
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), int(sys.argv[2])))
journal = design_journal.whole_line_journal(Path(sys.argv[1]))
for i in range(1000):
    try:
        journal.append_logs([{"op_code": 0, "worker_id": "w", "study_name": "s", "record": i, "pad": "x" * 90}])
    except OSError as err:
        print(i, err.filename, err.strerror)
        break
"""


def test_a_journal_record_that_does_not_fit_is_cut_off_whole(tmp_path):
    """Optuna's journal backend leaves the part of a record that fitted, and the next record appended after it makes
    the journal unreadable; the search's journal keeps whole records only, on a full disk and after a kill."""
    path = tmp_path / "study.journal"
    proc = subprocess.run([sys.executable, "-c", JOURNAL_SCRIPT, str(path), "1000"], capture_output=True, text=True)
    written, name, reason = proc.stdout.split(maxsplit=2)
    assert proc.returncode == 0 and name == str(path) and reason.strip() == "File too large", proc.stderr
    data = path.read_bytes()
    assert 0 < len(data) <= 1000 and data.endswith(b"\n")
    journal = design_journal.whole_line_journal(path)  # room again: the journal reads, and takes more records
    journal.append_logs([{"op_code": 0, "record": "after"}])
    records = [log["record"] for log in journal.read_logs(0)]
    assert records == [*range(int(written)), "after"]
    with open(path, "ab") as f:  # a kill mid-record leaves part of one: cut off when the journal is opened
        f.write(b'{"op_code":0,"rec')
    journal = design_journal.whole_line_journal(path)
    journal.append_logs([{"op_code": 0, "record": "resumed"}])
    assert [log["record"] for log in journal.read_logs(0)] == [*records, "resumed"]


# ------------------------------------------------------------------------------------------ an export


@pytest.mark.parametrize("out", ["x.html", "x.czml"])
def test_an_export_that_fills_the_disk_says_so_and_keeps_the_old_file(tmp_path, out):
    """exit 1 naming the file (as a run); the file is the one it replaces, whole, never a part of the new one."""
    d = files(tmp_path)
    simulate(load_scenario(d / "base.toml"), [McapRecorder(d / "r.mcap")])
    (d / out).write_text("the export before")
    flag = "--html" if out.endswith(".html") else "--czml"
    proc = cli(["export", "r.mcap", flag, out, "-q"], d, 1000)
    assert_clean_failure(proc, out, "File too large")
    assert (d / out).read_text() == "the export before"
    assert sorted(p.name for p in d.iterdir()) == ["base.toml", "d.toml", "g.toml", "r.mcap", "s.toml", out]
    proc = cli(["export", "r.mcap", flag, out, "-q"], d)  # room again
    assert proc.returncode == 0, proc.stderr
    assert (d / out).stat().st_size > 1000
