"""The logs a resumed study or dispersion reads back (cases.jsonl, samples.csv), damaged on disk: bytes flipped, a
cut, a range repeated, a line of garbage. Each row carries the CRC-32 of its cells, so a damaged row is found,
dropped with a warning and run again: the resumed table is the uninterrupted one, byte for byte.
``TETHER_VIZ_FUZZ_LONG=1`` tries each kind of damage ten times instead of twice. A folder another run is writing
is refused, so that two runs never append to one log."""

import csv
import io
import os
import random
import shutil
import warnings

import pytest
from fault_support import DAMAGES, SHORT_BASE, damage

from tether_viz.cli import main
from tether_viz.studies import dispersion as dp
from tether_viz.studies import folder_lock, sweep, tables

DISPERSION = """
base = "base.toml"
samples = 4
seed = 1
twins = false
[inputs]
"atmosphere.density_scale" = { distribution = "truncated_normal", mean = 1.0, std = 0.15, low = 0.5, high = 1.5 }
"""
STUDY = 'base = "base.toml"\nequivalents = false\n[sweep]\n"tether.diameter_mm" = [1.0, 1.5]\n'
SEED = 2026_12_22
ROUNDS = 10 if os.environ.get("TETHER_VIZ_FUZZ_LONG") == "1" else 2  # each kind of damage, per log


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A finished dispersion and study (uninterrupted), in one folder with their files."""
    d = tmp_path_factory.mktemp("logs")
    for name, text in (("base.toml", SHORT_BASE), ("d.toml", DISPERSION), ("s.toml", STUDY)):
        (d / name).write_text(text)
    dp.run_dispersion(dp.load_dispersion(d / "d.toml"), d / "disperse", workers=1, progress=False, figures=False)
    sweep.run_study(sweep.load_study(d / "s.toml"), d / "study", workers=1, progress=False)
    return d


def test_a_row_s_checksum_is_its_cells_as_csv_writes_them():
    row = {"sample": 3, "status": "ok", "x": 0.1 + 0.2, "y": None, "z": float("nan"), "n": 10**20}
    cols = list(row)
    text = tables.csv_text([row], cols, header=False)
    (cells,) = csv.reader(io.StringIO(text))
    assert tables.cells_crc32(cells) == tables.cells_crc32(tables.cell(row[k]) for k in cols)
    assert tables.cells_crc32(cells) != tables.cells_crc32([*cells[:2], "0.30000000000000003 ", *cells[3:]])


def test_a_json_line_finds_a_changed_digit():
    line = tables.json_line({"case": 1, "row": {"q": 0.1 + 0.2, "status": "ok"}, "curves": [None, {"t": [1.5]}]})
    assert tables.json_item(line) == {
        "case": 1,
        "row": {"q": 0.30000000000000004, "status": "ok"},
        "curves": [None, {"t": [1.5]}],
    }
    assert tables.json_item(line.replace("1.5", "1.6")) is None
    assert tables.json_item("{not json") is None and tables.json_item('{"case": 1}') is None


@pytest.mark.parametrize("what", ["disperse", "study"])
def test_a_damaged_log_resumes_to_the_uninterrupted_table(clean, tmp_path, what):
    """Each kind of damage ROUNDS times: --resume gives the clean table; the damage that drops rows is said."""
    log = {"disperse": "samples.csv", "study": sweep.CASE_LOG}[what]
    good = (clean / what / log).read_bytes()
    rng = random.Random(f"{SEED}-{what}")
    said = 0
    for i, kind in enumerate(DAMAGES * ROUNDS):
        out = tmp_path / f"{kind}{i}"
        shutil.copytree(clean / what, out)
        (out / log).write_bytes(damage(good, kind, rng))
        (out / "table.csv").unlink()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if what == "disperse":
                disp = dp.load_dispersion(clean / "d.toml")
                dp.run_dispersion(disp, out, workers=1, progress=False, figures=False, resume=True)
            else:
                sweep.run_study(sweep.load_study(clean / "s.toml"), out, workers=1, progress=False, resume=True)
        assert (out / "table.csv").read_bytes() == (clean / what / "table.csv").read_bytes(), kind
        notes = [w for w in caught if issubclass(w.category, tables.DamagedLogWarning)]
        said += bool(notes)
        assert all(str(w.message).startswith(f"{out / log}: ") and "run again" in str(w.message) for w in notes)
        if kind == "garbage":
            assert notes
        assert (out / log).read_bytes().count(b"\n") == good.count(b"\n")  # healed: every row once, whole
    assert said >= 2 * ROUNDS


def test_the_command_line_says_what_it_dropped(clean, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(clean / "disperse", out)
    lines = (out / "samples.csv").read_bytes().splitlines(keepends=True)
    lines[2] = lines[2].replace(b"ok", b"OK", 1)  # a changed cell, still a valid row of CSV
    (out / "samples.csv").write_bytes(b"".join(lines))
    assert main(["disperse", str(clean / "d.toml"), "--out", str(out), "--workers", "1", "-q", "--resume"]) == 0
    err = capsys.readouterr().err
    assert f"tether-viz: warning: {out / 'samples.csv'}: 1 damaged rows dropped (rows 2: " in err
    assert "ran 1 samples; 3 were already done" in err
    assert (out / "table.csv").read_bytes() == (clean / "disperse" / "table.csv").read_bytes()


@pytest.mark.parametrize("command", ["disperse", "study"])
def test_a_folder_in_use_is_refused_and_freed_when_its_process_dies(clean, tmp_path, capsys, command):
    """A second run into a folder another process is writing is refused (exit 2), not mixed into its logs; the lock
    goes with the process that held it, however it ended (here SIGKILL)."""
    import fcntl
    import signal
    import subprocess
    import sys

    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out / folder_lock.LOCK_NAME)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        spec = clean / {"disperse": "d.toml", "study": "s.toml"}[command]
        assert main([command, str(spec), "--out", str(out), "--workers", "1", "-q"]) == 2
        assert (
            f"{out}: another tether-viz study, dispersion or design search is writing here" in capsys.readouterr().err
        )
        assert not (out / "table.csv").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    fd = os.open(out / folder_lock.LOCK_NAME, os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # free again: raises if not
    os.close(fd)


HOLD = """
import fcntl, os, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX)
print("held", flush=True)
time.sleep(600)
"""
