"""Tables of rows (dicts) as files: CSV, a CSV log written row by row that a resumed run reads back, Parquet.

A missing value (None, or NaN) is an empty cell. The log (``RowLog``, over ``LineLog``) appends each row whole as
it arrives, so a killed run keeps every finished row, and a write that fails (a full disk) is cut off again, so it
leaves no part of a row; ``read_log`` reads the rows back keyed by their id column, dropping a last line cut short
(a kill mid-write). Each row of a log carries the CRC-32 of its cells (``LOG_CRC``, the last column; ``json_line``
for a log of JSON lines), so a row damaged on disk is found and dropped with a ``DamagedLogWarning``: it runs
again, and the resumed table is the uninterrupted one. A whole file (a table, a folder's description) is written
``replacing`` the old one only once it is complete. A failed write raises an OSError that names the file.
"""

import contextlib
import csv
import io
import json
import math
import os
import warnings
import zlib
from pathlib import Path

from tether_viz.record.integrity import text_crc32
from tether_viz.record.whole_file import replacing


class TableError(ValueError):
    """A table that cannot be written, or a log that does not belong to the table being resumed."""


class DamagedLogWarning(UserWarning):
    """Rows of a log that fail their checksum or cannot be read: dropped, so that they run again."""


LOG_CRC = "crc32"
"""A log's last column: the CRC-32 of the row's other cells (``cells_crc32``)."""


def cells_crc32(cells) -> str:
    """The CRC-32 of a row's cells as CSV writes them (``str`` of each, an empty cell for None)."""
    return str(zlib.crc32("\x1f".join("" if c is None else str(c) for c in cells).encode("utf-8")))


def json_line(item: dict, default=None) -> str:
    """``item`` as a line of JSON with its CRC-32 as its last key, ``LOG_CRC`` (``json_item`` reads it)."""
    item = json.loads(json.dumps(item, default=default))  # as it reads back: the checksum is of that
    return json.dumps({**item, LOG_CRC: text_crc32(item)}) + "\n"


def json_item(line: str) -> dict | None:
    """The item of a ``json_line``, or None if the line is not one or fails its checksum."""
    try:
        item = json.loads(line)
        crc = item.pop(LOG_CRC)
    except (ValueError, TypeError, KeyError, AttributeError):
        return None
    return item if crc == text_crc32(item) else None


def warn_dropped(path, what: str, bad: list):
    """Warn that ``bad`` (their numbers) of a log's ``what`` are damaged and dropped."""
    if bad:
        shown = ", ".join(map(str, bad[:10])) + (", ..." if len(bad) > 10 else "")
        warnings.warn(
            f"{path}: {len(bad)} damaged {what} dropped ({what} {shown}: not whole, or failing their checksum); "
            "they run again",
            DamagedLogWarning,
            stacklevel=3,
        )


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
            self.write(csv_text([], [*self.columns, LOG_CRC]))

    def append(self, row: dict):
        crc = cells_crc32(cell(row.get(k)) for k in self.columns)
        self.write(csv_text([{**row, LOG_CRC: crc}], [*self.columns, LOG_CRC], header=False))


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
    return raw.decode("utf-8", errors="replace").splitlines()  # a damaged byte fails its row's checksum


def read_log(path, columns=None, key: str = "sample", heal: bool = False) -> dict:
    """The rows of a log: {int(row[key]): row of strings}. A last line cut short (a run killed while writing it) is
    dropped from the file (``whole_lines``); a row that fails its checksum is dropped with a DamagedLogWarning (and,
    with ``heal``, the log rewritten without it, so that the rows appended next follow whole ones); a header unlike
    ``columns`` is damage, and without ``columns`` one that is not a log's is a TableError."""
    path = Path(path)
    rows = list(csv.reader(whole_lines(path)))
    if not rows:
        return {}
    header, bad = rows[0], []
    if columns is not None and header != [*columns, LOG_CRC]:  # the folder's description vouches for the columns
        header, bad = [*columns, LOG_CRC], [0]
    elif header[-1:] != [LOG_CRC]:
        raise TableError(f"{path}: its columns do not match the ones expected here (the output of another run?)")
    out, kept = {}, []
    for n, line in enumerate(rows[1:], start=1):
        row = dict(zip(header[:-1], line[:-1]))
        try:
            if len(line) != len(header) or line[-1] != cells_crc32(line[:-1]):
                raise ValueError
            out[int(row[key])] = row
            kept.append(dict(zip(header, line)))
        except (KeyError, ValueError):
            bad.append(n)
    warn_dropped(path, "rows", bad)
    if bad and heal:
        with replacing(path) as f:
            f.write(csv_text(kept, header).encode("utf-8"))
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
