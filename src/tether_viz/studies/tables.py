"""Tables of rows (dicts) as files: CSV, a CSV log written row by row that a resumed run reads back, Parquet.

A missing value (None, or NaN) is an empty cell. The log (``RowLog``, over ``LineLog``) appends each row whole as
it arrives, so a killed run keeps every finished row, and a write that fails (a full disk) is cut off again, so it
leaves no part of a row; ``read_log`` reads the rows back keyed by their id column, dropping a last line cut short
(a kill mid-write). A whole file (a table, a folder's description) is written ``replacing`` the old one only once
it is complete. A failed write raises an OSError that names the file.
"""

import contextlib
import csv
import io
import math
import os
from pathlib import Path

from tether_viz.record.whole_file import replacing


class TableError(ValueError):
    """A table that cannot be written, or a log that does not belong to the table being resumed."""


def cell(value):
    """A value as a CSV cell: None and NaN as an empty cell, anything else as it is."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return value


def csv_text(rows: list[dict], columns, header: bool = True) -> str:
    """Rows as CSV text with these columns (a row's missing keys are empty cells), after the header line unless
    ``header`` is False."""
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=list(columns), extrasaction="ignore")
    if header:
        w.writeheader()
    for row in rows:
        w.writerow({k: cell(row.get(k)) for k in columns})
    return text.getvalue()


def write_csv(rows: list[dict], columns, path):
    """Write rows as CSV with these columns (a row's missing keys are empty cells), replacing ``path`` whole."""
    with replacing(path) as f:
        f.write(csv_text(rows, columns).encode("utf-8"))


class LineLog:
    """A file of lines, each appended whole or not at all: a write that fails (a full disk, a file-size limit) is
    cut off again and raised as an OSError naming the file."""

    def __init__(self, path):
        self.path = Path(path)
        self.f = open(self.path, "ab", buffering=0)  # each line reaches the OS as it is written

    def write(self, line: str):
        data, end = memoryview(line.encode("utf-8")), os.fstat(self.f.fileno()).st_size
        try:
            while data:  # an unbuffered write may write less than it is given (the last bytes that fit)
                data = data[self.f.write(data) :]
        except OSError as err:
            with contextlib.suppress(OSError):  # if even this fails, read_log drops the cut line
                self.f.truncate(end)
            raise OSError(err.errno, err.strerror, str(self.path)) from None

    def close(self):
        self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class RowLog(LineLog):
    """A CSV file of finished rows, each appended whole as it arrives (the header once, when new)."""

    def __init__(self, path, columns):
        new = not Path(path).exists() or Path(path).stat().st_size == 0
        super().__init__(path)
        self.columns = list(columns)
        if new:
            self.write(csv_text([], self.columns))

    def append(self, row: dict):
        self.write(csv_text([row], self.columns, header=False))


def whole_lines(path) -> list[str]:
    """The lines of a log (none if there is no file). A last line cut short (a run killed while writing it) is cut
    off the file, so that the next line written starts a line of its own; the finished lines stay as they are."""
    path = Path(path)
    if not path.exists():
        return []
    raw = path.read_bytes()
    if raw and not raw.endswith(b"\n"):
        raw = raw[: raw.rfind(b"\n") + 1]
        os.truncate(path, len(raw))
    return raw.decode("utf-8").splitlines()


def read_log(path, columns=None, key: str = "sample") -> dict:
    """The rows of a log: {int(row[key]): row of strings}. A last line cut short (a run killed while
    writing it) is dropped from the file (``whole_lines``); a header unlike ``columns`` is a TableError."""
    path = Path(path)
    rows = list(csv.reader(whole_lines(path)))
    if not rows:
        return {}
    header = rows[0]
    if columns is not None and header != list(columns):
        raise TableError(f"{path}: its columns do not match the ones expected here (the output of another run?)")
    out = {}
    for line in rows[1:]:
        if len(line) != len(header):
            continue
        row = dict(zip(header, line))
        out[int(row[key])] = row
    return out


def typed(row: dict, text=(), integer=("sample",)) -> dict:
    """A row of strings (from CSV): ``integer`` columns as int, ``text`` columns as they are, the others
    as float where they read as a number, an empty cell as None."""
    out = {}
    for k, v in row.items():
        if k in integer:
            out[k] = int(v)
        elif k in text:
            out[k] = v
        elif v == "":
            out[k] = None
        else:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def write_parquet(rows: list[dict], columns, path, text=(), integer=("sample",)):
    """Write typed rows as Parquet (needs pyarrow): ``integer`` columns int64, ``text`` columns string,
    all-numeric columns float64, any other column as strings."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise TableError("writing Parquet needs pyarrow: pip install pyarrow") from None
    data = {}
    for k in columns:
        vals = [row.get(k) for row in rows]
        if k in integer:
            data[k] = pa.array(vals, pa.int64())
        elif k in text:
            data[k] = pa.array(vals, pa.string())
        elif all(v is None or isinstance(v, (int, float)) for v in vals):
            data[k] = pa.array(vals, pa.float64())
        else:
            data[k] = pa.array([None if v is None else str(v) for v in vals], pa.string())
    with replacing(path) as f:
        pq.write_table(pa.table(data), f)
