"""Reading recordings whose bytes may be damaged (cut, overwritten, a range repeated), trusting none of them.

MCAP: ``mcap_scan`` reads the file from a memory copy, so that no length field read from it allocates more
than the file's size (mcap's reader would read whatever a length claims, up to 4 GiB); each chunk's claimed
size is checked against its zstd frame before it is decompressed, its CRC after, and the data section's CRC
at the data end. Rerun: its decoder aborts the process it runs in on some damaged bytes (a Rust panic in
arrow-ipc, seen on one flipped bit of a 1.4 MB file), so ``rrd_crash`` first has ``rerun rrd print`` read
the file in a process of its own, and ``rrd_decodable`` cuts a file it crashes on before the message it
crashes on. rerun's format keeps no checksum of the values it holds, so the .rrd recorder stores its own beside
them (``values_crc32``, ``text_crc32``): each step's exact values, each event, the metadata and the summary.
"""

import io
import json
import os
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np

MCAP_MAX_CHUNK_BYTES = 1 << 28
"""The most uncompressed bytes a chunk may claim (256 MiB, a thousand times ``channels.MCAP_CHUNK_SIZE``, the
chunks the recorder writes); a larger claim is a damaged length field, refused before anything is allocated."""
DATA_ALTERED = (
    "the data section's CRC fails though each chunk's holds: a record between the chunks (the metadata with "
    "the stored scenario, a schema, a channel or a message index) is altered, so the scenario read back may "
    "be wrong"
)
"""Why a file whose chunks are intact fails the CRC mcap's data end holds."""


def values_crc32(rows) -> np.ndarray:
    """The CRC-32 of each row of ``rows`` (n, k), its values as float64 little-endian with every NaN as one bit
    pattern (a reader may give a NaN back as another, or as None); as floats, which hold them exactly."""
    a = np.array(rows, "<f8", ndmin=2)
    a[np.isnan(a)] = np.nan
    return np.array([zlib.crc32(r.tobytes()) for r in a], float)


def text_crc32(value) -> float:
    """The CRC-32 of ``value`` (strings, numbers, lists and dicts of them) as canonical JSON."""
    return float(zlib.crc32(json.dumps(value, sort_keys=True).encode("utf-8")))


def non_empty(meta: dict) -> dict:
    """The entries of ``meta`` that are not empty strings: what its checksum covers (rerun keeps an empty string
    of an AnyValues, or drops it)."""
    return {k: v for k, v in meta.items() if v not in ("", None)}


def chunk_records(chunk) -> list:
    """The records of an MCAP chunk: its claimed size is checked against its zstd frame and the bound above
    before it is decompressed (the frame's size is what zstd allocates), its CRC after."""
    from mcap.stream_reader import breakup_chunk

    if chunk.compression == "zstd":
        import zstandard

        frame = zstandard.get_frame_parameters(chunk.data).content_size
        if frame != chunk.uncompressed_size:
            raise ValueError(f"a chunk claims {chunk.uncompressed_size} bytes, its zstd frame {frame}")
    elif chunk.compression:
        raise ValueError(f"a chunk is compressed with {chunk.compression!r}; tether_viz reads zstd or none")
    if chunk.uncompressed_size > MCAP_MAX_CHUNK_BYTES:
        raise ValueError(f"a chunk claims {chunk.uncompressed_size} bytes, more than {MCAP_MAX_CHUNK_BYTES}")
    return breakup_chunk(chunk, validate_crc=True)


def mcap_scan(path: Path) -> tuple:
    """(records, size, stop) of an MCAP file: every record in file order (chunks opened) up to the first that
    is cut short or damaged; ``stop`` is None when the file was read to its closing magic, else (the byte
    offset where reading stopped, why)."""
    from mcap.records import Chunk, DataEnd
    from mcap.stream_reader import CRCValidationError, StreamReader

    data = path.read_bytes()
    f = io.BytesIO(data)  # a read past the end returns what is there: no length field allocates more than the file
    reader = StreamReader(f, emit_chunks=True, validate_crcs=True, record_size_limit=len(data))
    records = []
    try:
        for rec in reader.records:
            records.extend(chunk_records(rec) if isinstance(rec, Chunk) else [rec])
    except MemoryError:  # not damage: the reads above are bounded by the file's size
        raise
    except Exception as err:  # whatever the parser makes of damaged bytes ends the intact part
        if isinstance(err, CRCValidationError) and isinstance(err.record, DataEnd):
            why = DATA_ALTERED
        elif f.tell() == len(data):
            why = "the file ends inside a record"
        else:
            why = f"{type(err).__name__}: {err}"[:200]
        return records, len(data), (f.tell(), why)
    return records, len(data), None


# --- Rerun ------------------------------------------------------------------------------------------------
RRD_TIMEOUT_FLOOR_S = 30.0
"""The least time rerun's CLI is given on a recording (it starts in about 0.1 s)."""
RRD_TIMEOUT_RATE_B_S = 5e6
"""Bytes a second it is given beyond that: a tenth of what ``rerun rrd print`` reads on 2 cores (8 MB in 0.16 s)."""


class CliError(Exception):
    """rerun's CLI could not be run on a recording, or did not finish in its time."""


def rerun_cli(path: Path, *args: str) -> subprocess.CompletedProcess:
    """Run rerun's CLI on the recording ``path``, stdout discarded, killed at the time bound. It is the binary
    that rerun-sdk bundles, run directly, so that a crash shows in its exit status."""
    import rerun_cli as bundled

    exe = Path(bundled.__file__).with_name("rerun.exe" if sys.platform == "win32" else "rerun")
    cmd = [str(exe)] if exe.exists() else [shutil.which("rerun") or "rerun"]
    bound = RRD_TIMEOUT_FLOOR_S + path.stat().st_size / RRD_TIMEOUT_RATE_B_S
    try:
        return subprocess.run(
            cmd + list(args),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            errors="replace",
            timeout=bound,
            env={**os.environ, "NO_COLOR": "1", "RUST_BACKTRACE": "0"},
        )
    except subprocess.TimeoutExpired:
        raise CliError(f"rerun's CLI did not finish reading it in {bound:.0f} s") from None
    except OSError as err:
        raise CliError(f"cannot run rerun's CLI on it ({err})") from None


def rrd_crash(path: Path) -> str:
    """Why rerun's decoder crashes on the file, "" if it reads it to the end (errors and all)."""
    proc = rerun_cli(path, "rrd", "print", "--continue-on-error=true", str(path))
    if proc.returncode == 0:
        return ""
    said = [line.split("panicked at ")[-1] for line in proc.stderr.splitlines() if "panicked at " in line]
    return ("a panic: " + said[-1] if said else f"exit status {proc.returncode}")[:200]


def rrd_decodable(path: Path, tmp: Path) -> tuple:
    """(a file in ``tmp`` of the longest run of whole messages of ``path`` that rerun decodes without crashing,
    its messages, the messages of ``path``), found by bisection. An .rrd stream is a 12-byte header ("RRF2", the
    version, the options), then messages of a u64 kind and a u64 payload length (rerun's re_log_encoding)."""
    data = path.read_bytes()
    ends, pos = [12], 12  # the end of the header, then of each whole message
    while pos + 16 <= len(data):
        kind, length = struct.unpack_from("<QQ", data, pos)
        if pos + 16 + length > len(data):
            break
        pos += 16 + length
        ends.append(pos)
        if kind == 0:  # End: the footer follows
            break
    out = tmp / "decodable.rrd"
    lo, hi = 0, len(ends)  # ends[lo] decodes (the bare header); the whole file (past ends[-1]) does not
    while hi - lo > 1:
        mid = (lo + hi) // 2
        out.write_bytes(data[: ends[mid]])
        lo, hi = (mid, hi) if not rrd_crash(out) else (lo, mid)
    out.write_bytes(data[: ends[lo]])
    return out, lo, len(ends) - 1
