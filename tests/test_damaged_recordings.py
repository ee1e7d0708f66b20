"""Damaged recordings: every MCAP chunk boundary, .rrd message boundaries and seeded random flips, cuts,
repeated ranges and overwritten length fields, read by ``load_recording`` (strict and ``salvage=True``) and by
the command line (check, export HTML and CZML, view). Each gives a clean RecordingError naming the file, or
what could be read with what was dropped said; within a time bound, and in bounded memory.

``TETHER_VIZ_FUZZ_LONG=1`` runs the long profile: every .rrd message boundary and ten times the random cases.
"""

import dataclasses
import io
import os
import random
import struct
import subprocess
import sys
import time
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from tether_viz import simulate
from tether_viz.record import integrity
from tether_viz.record import readback as recording
from tether_viz.record.mcap_log import McapRecorder
from tether_viz.record.rrd import RerunRecorder
from tether_viz.scenario.case import from_dict

LONG = os.environ.get("TETHER_VIZ_FUZZ_LONG") == "1"
RANDOM_CASES = {"mcap": 2000, "rrd": 400} if LONG else {"mcap": 200, "rrd": 30}
RRD_BOUNDARIES = None if LONG else 24  # cuts at .rrd message boundaries: all of them, or this many spread evenly
SEED = 2026_12_22  # fixed: CI sees the same damaged files every time
CALL_BOUND_S = 15.0  # one read: ~0.02 s (MCAP), ~0.1 s (.rrd, read by rerun's CLI first), ~1 s when an .rrd is
# bisected for the message rerun crashes on; a wide margin for a busy 2-core machine, far below a hang
SMALL = {  # 62 samples: the swing and the first minutes of the reentry, a 2-link line
    "tether": {"length_km": 20, "diameter_mm": 1.0, "links": 2},
    "run": {"end_altitude_km": 180, "output_step_s": 20.0},
}
MCAP_MAGIC = b"\x89MCAP0\r\n"
BOMBS = (2**31 + 7, 3 << 30, 2**63 - 1)  # lengths a flipped field may claim: past 2 GiB, 3 GiB, the u64 range


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """(folder, the run's Result, {format: bytes}) of a small run recorded in small pieces: MCAP chunks of 8 KiB
    (about 50), .rrd batches of 10 samples."""
    d = tmp_path_factory.mktemp("damaged")
    ref = simulate(
        from_dict(SMALL), [RerunRecorder(d / "r.rrd", flush_every=10), McapRecorder(d / "r.mcap", chunk_size=8192)]
    )
    return d, ref, {fmt: (d / f"r.{fmt}").read_bytes() for fmt in ("mcap", "rrd")}


def mcap_records(data: bytes) -> list:
    """(offset, opcode, end) of each top-level record of an MCAP file (MCAP spec: u8 opcode, u64 length)."""
    out, pos = [], len(MCAP_MAGIC)
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        out.append((pos, opcode, pos + 9 + length))
        pos += 9 + length
    return out


def rrd_messages(data: bytes) -> list:
    """(offset, kind, end) of each message of an .rrd stream (a 12-byte header, then u64 kind, u64 length)."""
    out, pos = [], 12
    while pos + 16 <= len(data):
        kind, length = struct.unpack_from("<QQ", data, pos)
        out.append((pos, kind, pos + 16 + length))
        pos += 16 + length
        if kind == 0:
            break
    return out


def overwrite(data: bytes, at: int, new: bytes) -> bytes:
    """``data`` with the bytes from ``at`` on replaced by ``new``."""
    return data[:at] + new + data[at + len(new) :]


def random_damage(data: bytes, rng: random.Random, fmt: str) -> tuple:
    """(kind, damaged bytes): bits flipped, a cut, a range repeated elsewhere, or a length field overwritten."""
    kind = rng.choice(["flip", "cut", "repeat", "length"])
    if kind == "flip":
        b = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        return kind, bytes(b)
    if kind == "cut":
        return kind, data[: rng.randrange(len(data))]
    if kind == "repeat":
        a, at = rng.randrange(len(data)), rng.randrange(len(data))
        return kind, data[:at] + data[a : a + rng.randint(1, 20_000)] + data[at:]
    heads = mcap_records(data) if fmt == "mcap" else rrd_messages(data)
    at = rng.choice(heads)[0] + (1 if fmt == "mcap" else 8) if rng.random() < 0.5 else rng.randrange(len(data) - 8)
    return kind, overwrite(data, at, struct.pack("<Q", rng.choice(BOMBS)))


def read(path, salvage: bool, ref, times: list) -> tuple:
    """Read one damaged file and check what the user gets; ("error", 0), or ("partial" or "whole", the samples
    read). The seconds it took are appended to ``times``.

    The samples read must be the run's first samples, bit for bit, and the events and the summary the run's: an
    MCAP file's chunks carry CRCs, an .rrd the recorder's own checksums (docs/recordings.md).
    """
    t0 = time.perf_counter()
    try:
        rec = recording.load_recording(path, salvage=salvage)
    except recording.RecordingError as err:
        times.append(time.perf_counter() - t0)
        assert times[-1] < CALL_BOUND_S
        assert str(err).startswith(f"{path}: ") and len(str(err)) > len(str(path)) + 20, str(err)
        return "error", 0
    times.append(time.perf_counter() - t0)
    assert times[-1] < CALL_BOUND_S
    series = rec.result.series
    n = len(series["t"])
    assert 0 <= n <= len(ref.t)
    assert set(series) == set(ref.series) and all(len(v) == n for v in series.values())
    assert all(len(v) == n for topic in rec.topics.values() for v in topic.values())
    if not salvage:
        assert not rec.salvaged and rec.damage == ""
    if rec.salvaged:  # what was dropped, said: the file, the samples kept
        assert rec.damage.startswith(f"{path}: ") and f" {n} sample" in rec.damage
    if n < len(ref.t):  # a shorter recording says it is: incomplete (no summary) or damaged
        assert not rec.complete or rec.damage
    for name, v in series.items() if n else ():
        want = ref.series[name][:n]
        assert v.shape == want.shape and v.dtype.kind == want.dtype.kind, name  # "U": as long as its longest phase
        same = list(v) == list(want) if v.dtype.kind == "U" else np.array_equal(v, want, equal_nan=True)
        assert same, name
    assert list(rec.result.events) == list(ref.events[: len(rec.result.events)])
    if rec.complete:
        assert rec.result.summary["peak_heat_flux_W_m2"] == ref.summary["peak_heat_flux_W_m2"]
    return ("whole" if n == len(ref.t) and rec.complete else "partial"), n


def report(label: str, times: list):
    """Print the reads' count and times (pytest -rP shows them)."""
    print(f"{label}: {len(times)} reads, the longest {max(times):.3f} s, in all {sum(times):.1f} s")


def write(d, name: str, data: bytes):
    """The path of ``data`` written as ``d/name``."""
    path = d / name
    path.write_bytes(data)
    return path


def test_intact_recordings_read_back_bit_for_bit(made):
    """An intact file reads back as the run, strict or salvaged, and is not marked salvaged."""
    d, ref, _ = made
    for fmt in ("mcap", "rrd"):
        for salvage in (False, True):
            assert read(d / f"r.{fmt}", salvage, ref, []) == ("whole", len(ref.t))
            assert not recording.load_recording(d / f"r.{fmt}", salvage=salvage).salvaged


@pytest.mark.timeout(300)
def test_mcap_cut_at_every_chunk_boundary(made):
    """A cut at a chunk's start, inside it, or after its message indexes: strict reading refuses the file and
    says how to salvage it; salvaging keeps exactly the samples of the whole chunks before the cut."""
    d, ref, data = made
    heads = mcap_records(data["mcap"])
    chunks = [(start, end) for start, opcode, end in heads if opcode == 0x06]  # opcode 6: Chunk
    assert len(chunks) > 40
    kept, times = [], []
    for i, (start, end) in enumerate(chunks):
        counts = []
        for cut in (start, (start + end) // 2):
            path = write(d, f"chunk{i}_{cut}.mcap", data["mcap"][:cut])
            with pytest.raises(recording.RecordingError, match="truncated or damaged.*--salvage"):
                recording.load_recording(path)
            outcome, n = read(path, True, ref, times)
            assert outcome == "partial"
            counts.append(n)
            path.unlink()
        assert counts[0] == counts[1]  # a chunk is all or nothing
        kept.append(counts[0])
    assert kept[0] == 0 and kept == sorted(kept)
    data_end = next(start for start, opcode, _ in heads if opcode == 0x0F)  # opcode 15: DataEnd
    path = write(d, "data_end.mcap", data["mcap"][:data_end])  # every chunk, with its message indexes
    assert read(path, True, ref, times) == ("whole", len(ref.t))
    assert "none is missing" in recording.load_recording(path, salvage=True).damage
    assert len(set(kept)) > 20  # the samples come back chunk by chunk
    report(f"MCAP, {2 * len(chunks)} cuts at and inside its {len(chunks)} chunks", times)


@pytest.mark.timeout(300)
def test_rrd_cut_at_message_boundaries(made):
    """A cut between .rrd messages is what a killed run leaves: the samples of the batches before the cut come
    back bit for bit, the more the later the cut."""
    d, ref, data = made
    messages = rrd_messages(data["rrd"])
    picks = range(len(messages)) if RRD_BOUNDARIES is None else np.linspace(0, len(messages) - 1, RRD_BOUNDARIES)
    picks = sorted({int(i) for i in picks})
    kept, times = [], []
    for k, i in enumerate(picks):
        path = write(d, f"msg{i}.rrd", data["rrd"][: messages[i][0]])
        kept.append(read(path, k % 2 == 1, ref, times)[1])  # strict and salvage in turn
        path.unlink()
    assert kept == sorted(kept) and kept[0] == 0 and kept[-1] > len(ref.t) // 2
    report(f".rrd, cuts at {len(picks)} of its {len(messages)} message boundaries", times)


@pytest.mark.timeout(600)
@pytest.mark.parametrize("fmt", ["mcap", "rrd"])
def test_seeded_random_damage(made, fmt):
    """Bits flipped, cuts, ranges repeated, length fields overwritten with gigabytes: an error or a salvage,
    never another exception, and never a changed value back: the MCAP's CRCs and the .rrd's own checksums find
    it. (The MCAP bytes are the same on every run; the .rrd's are not, rerun's chunk ids being drawn anew, so
    its cases check what holds for any damage.)"""
    d, ref, data = made
    rng = random.Random(f"{SEED}-{fmt}")
    outcomes, times = {}, []
    for i in range(RANDOM_CASES[fmt]):
        kind, damaged = random_damage(data[fmt], rng, fmt)
        path = write(d, f"random{i}.{fmt}", damaged)
        outcome, _ = read(path, i % 2 == 1, ref, times)  # strict and salvage in turn
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
        path.unlink()
    assert outcomes.get("error", 0) and outcomes.get("partial", 0)  # both ways out are taken
    report(f"{fmt}, {RANDOM_CASES[fmt]} random damages {outcomes}", times)


def test_mcap_metadata_damage_is_found_by_the_data_section_crc(made):
    """The writer stores the data section's CRC: a flipped digit in the stored scenario is refused, and a salvage
    says the scenario read back may be wrong."""
    from mcap.records import DataEnd
    from mcap.stream_reader import StreamReader

    d, ref, data = made
    mcap = data["mcap"]
    data_end = next(start for start, opcode, _ in mcap_records(mcap) if opcode == 0x0F)
    (record,) = [r for r in StreamReader(io.BytesIO(mcap)).records if isinstance(r, DataEnd)]
    assert record.data_section_crc == zlib.crc32(mcap[:data_end])
    at = mcap.index(b'"diameter_mm": 1.0') + len(b'"diameter_mm": 1.')
    assert any(start <= at < end for start, opcode, end in mcap_records(mcap) if opcode == 0x0C)  # 12: Metadata
    path = write(d, "meta.mcap", overwrite(mcap, at, b"1"))  # 1.0 mm -> 1.1 mm
    with pytest.raises(recording.RecordingError, match="CRC"):
        recording.load_recording(path)
    rec = recording.load_recording(path, salvage=True)
    assert "scenario read back may be wrong" in rec.damage and "none is missing" in rec.damage
    assert len(rec.result.t) == len(ref.t)


def test_rrd_an_altered_value_fails_its_checksum(made):
    """A value changed by one ulp still decodes, so only the recorder's checksum finds it: refused, or the samples
    before it kept bit for bit."""
    d, ref, data = made
    rrd = data["rrd"]
    stored = {i: np.float64(x).tobytes() for i, x in enumerate(ref.series["flight_path_angle"])}
    i = next(i for i in range(len(ref.t) // 2, len(ref.t)) if rrd.count(stored[i]) == 1)  # stored once, raw
    at = rrd.index(stored[i])
    path = write(d, "value.rrd", overwrite(rrd, at, bytes([rrd[at] ^ 1])))
    with pytest.raises(recording.RecordingError, match=f"its sample {i} fails its checksum"):
        recording.load_recording(path)
    assert read(path, True, ref, []) == ("partial", i)


@pytest.mark.parametrize(
    "what, why",
    [
        ("metadata", "its metadata fails its checksum, so the scenario read back may be wrong"),
        ("summary", "its summary fails its checksum and is dropped"),
        ("release", "its event 1 fails its checksum: it and 2 after it are dropped"),
    ],
)
def test_rrd_altered_text_fails_its_checksum(tmp_path, monkeypatch, what, why):
    """The metadata, the summary and the events are stored compressed, so a checksum that does not match them is
    made by the recorder here (the text it covers, altered first): refused, or salvaged saying what it dropped."""
    real = integrity.text_crc32

    def altered(value):
        hit = {
            "metadata": isinstance(value, dict) and "scenario_values_json" in value,
            "summary": isinstance(value, str) and '"stop_reason"' in value,
            "release": isinstance(value, list) and value[1] == "release",
        }[what]
        return real(str(value) + "!") if hit else real(value)

    monkeypatch.setattr(integrity, "text_crc32", altered)
    scenario = from_dict(SMALL)
    ref = simulate(scenario, [RerunRecorder(tmp_path / "r.rrd", flush_every=10)])
    monkeypatch.setattr(integrity, "text_crc32", real)
    with pytest.raises(recording.RecordingError, match=why):
        recording.load_recording(tmp_path / "r.rrd")
    rec = recording.load_recording(tmp_path / "r.rrd", salvage=True)
    assert why in rec.damage and len(rec.result.t) == len(ref.t)
    assert rec.complete == (what != "summary")
    kept = 1 if what == "release" else len(ref.events)
    assert [e.kind for e in rec.result.events] == [e.kind for e in ref.events][:kept]


def test_rrd_a_decoder_crash_is_cut_off(made, monkeypatch):
    """rerun's decoder aborts the process on some damaged bytes, so a file is decoded only after rerun's CLI has
    read it in its own process. Here it 'crashes' on every message from the middle on: strict reading refuses the
    file; salvaging keeps what a cut before that message keeps."""
    d, ref, data = made
    messages = rrd_messages(data["rrd"])
    middle = messages[len(messages) // 2][0]
    path = write(d, "crash.rrd", data["rrd"])
    cut = write(d, "cut.rrd", data["rrd"][:middle])
    plain = recording.load_recording(cut)
    checked = []

    def crash(p):
        checked.append(p.stat().st_size)
        return "a panic: here" if p.stat().st_size > middle else ""

    monkeypatch.setattr(integrity, "rrd_crash", crash)
    with pytest.raises(recording.RecordingError, match="decoder fails on it .a panic: here.*--salvage"):
        recording.load_recording(path)
    rec = recording.load_recording(path, salvage=True)
    assert f"message {len(messages) // 2 + 1} of {len(messages)}" in rec.damage
    assert len(checked) < 2 + np.log2(len(messages)) + 1  # bisection: a dozen reads of a 600-message file
    assert 0 < len(rec.result.t) == len(plain.result.t) < len(ref.t)
    assert np.array_equal(rec.result.altitude, plain.result.altitude)


MEMORY_SCRIPT = """
import resource, sys
from pathlib import Path
from tether_viz.record import readback as recording
recording.load_recording(sys.argv[1]); recording.load_recording(sys.argv[2])  # imports and rerun's threads first
size = int(open("/proc/self/status").read().split("VmSize:")[1].split()[0]) * 1024
resource.setrlimit(resource.RLIMIT_AS, (size + (512 << 20),) * 2)
for p in sys.argv[3:]:
    for salvage in (False, True):
        try:
            recording.load_recording(p, salvage=salvage)
            print(Path(p).name, "read", flush=True)
        except recording.RecordingError:
            print(Path(p).name, "error", flush=True)
"""


def zstd_bomb(data: bytes) -> bytes:
    """The MCAP file with its first chunk claiming, in its record and in its zstd frame alike, 3 GiB."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    out, done = RecordBuilder(), False
    out.write(MCAP_MAGIC)
    for rec in StreamReader(io.BytesIO(data), emit_chunks=True).records:
        if isinstance(rec, Chunk) and not done:  # zstd frame header: magic, descriptor, window?, dict id?, size
            fhd, frame = rec.data[4], rec.data
            single, did = (fhd >> 5) & 1, (0, 1, 2, 4)[fhd & 3]
            fcs = (1 if single else 0, 2, 4, 8)[fhd >> 6]
            head = 5 + (not single) + did
            frame = frame[:4] + bytes([0xC0 | fhd & 0x3F]) + frame[5:head] + struct.pack("<Q", 3 << 30)
            rec = dataclasses.replace(rec, data=frame + rec.data[head + fcs :], uncompressed_size=3 << 30)
            done = True
        rec.write(out)
    out.write(MCAP_MAGIC)
    return out.end()


def rrd_size_bomb(data: bytes) -> bytes:
    """The .rrd with its first Arrow message claiming 2 GiB uncompressed (protobuf field 3, a varint)."""

    def varint(b, i):
        v, s = 0, 0
        while True:
            v, i, s = v | (b[i] & 0x7F) << s, i + 1, s + 7
            if not b[i - 1] & 0x80:
                return v, i

    start, _, end = next(m for m in rrd_messages(data) if m[1] == 2)
    body, i = data[start + 16 : end], 0
    while i < len(body):
        tag, j = varint(body, i)
        value, k = varint(body, j)
        k += value if tag & 7 == 2 else 0
        if tag == 0x18:  # field 3, varint: the uncompressed size
            body = body[:i] + b"\x18\xff\xff\xff\xff\x07" + body[k:]
            break
        i = k
    return data[:start] + struct.pack("<QQ", 2, len(body)) + body + data[end:]


@pytest.mark.timeout(300)
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status for the address space")
def test_no_length_field_allocates_gigabytes(made):
    """Worst cases read in a process whose address space is capped at 512 MiB above what it has after its first
    reads: every length a flipped field may claim is checked against the file before anything is allocated (a
    MemoryError would be a traceback here, and a rerun allocation failure an abort)."""
    d, _, data = made
    rng = random.Random(f"{SEED}-memory")
    mcap, rrd = data["mcap"], data["rrd"]
    paths = [write(d, "zstd_bomb.mcap", zstd_bomb(mcap)), write(d, "size_bomb.rrd", rrd_size_bomb(rrd))]
    heads = mcap_records(mcap)
    for start, _, _ in rng.sample(heads, 16) + heads[:4]:  # a record's length
        paths.append(write(d, f"len{start}.mcap", overwrite(mcap, start + 1, struct.pack("<Q", rng.choice(BOMBS)))))
    for i in range(12):  # anywhere: inner length fields (strings, maps, a chunk's records) too
        at = rng.randrange(len(mcap) - 8)
        paths.append(write(d, f"inner{i}.mcap", overwrite(mcap, at, struct.pack("<Q", BOMBS[i % 3]))))
    for start, _, _ in rng.sample(rrd_messages(rrd), 3):  # a message's length
        paths.append(write(d, f"len{start}.rrd", overwrite(rrd, start + 8, struct.pack("<Q", BOMBS[1]))))
    proc = subprocess.run(
        [sys.executable, "-c", MEMORY_SCRIPT, str(d / "r.mcap"), str(d / "r.rrd"), *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    assert len(lines) == 2 * len(paths) and all(line.split()[-1] in ("read", "error") for line in lines)
    assert lines[:2] == ["zstd_bomb.mcap error", "zstd_bomb.mcap read"]  # salvaged: the chunks before it (none)


def cli(args: list, serve: bool = False) -> tuple:
    """(exit status, stderr, seconds) of ``tether-viz ARGS``; ``serve``: a viewer that got as far as serving is
    stopped and counts as 0."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "tether_viz", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    if serve:
        served = "viewer at" in proc.stdout.readline()
        if served:
            proc.terminate()
        _, err = proc.communicate(timeout=120)
        return (0 if served else proc.returncode), err, time.perf_counter() - t0
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err, time.perf_counter() - t0


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_command_line_on_damaged_recordings(made):
    """check, export (HTML and CZML) and view on damaged files: exit 0 with what was dropped said on stderr, or
    2 with a message naming the file; never a traceback."""
    d, _, data = made
    rng = random.Random(f"{SEED}-cli")
    mcap, rrd = data["mcap"], data["rrd"]
    chunk = [(start + end) // 2 for start, opcode, end in mcap_records(mcap) if opcode == 0x06]
    message = [(start + end) // 2 for start, _, end in rrd_messages(rrd)]
    files = {
        "cut.mcap": mcap[: len(mcap) // 2],
        "flip.mcap": overwrite(mcap, chunk[len(chunk) // 2], b"\xff"),  # inside a chunk's compressed data
        "flip.rrd": overwrite(rrd, message[len(message) // 2], bytes([rrd[message[len(message) // 2]] ^ 0x10])),
        "random.rrd": random_damage(rrd, rng, "rrd")[1],
    }
    paths = {name: write(d, name, b) for name, b in files.items()}
    out = d / "out"
    calls = [  # each command strict and with --salvage, the two formats between them
        (["check", "cut.mcap", "--expect", "summary.links == 2"], False),
        (["export", "flip.mcap", "--salvage", "--html", f"{out}.html", "--czml", f"{out}.czml"], False),
        (["view", "cut.mcap", "--salvage", "--port", "0"], True),
        (["check", "flip.rrd", "--salvage", "--allow-incomplete", "--expect", "max(capsule.altitude_km) > 100"], False),
        (["view", "random.rrd", "--port", "0"], True),
    ]
    calls = [([str(paths[a]) if a in paths else a for a in args], serve) for args, serve in calls]
    with ThreadPoolExecutor(2) as pool:  # two at a time: the machine has two cores
        results = list(pool.map(lambda c: cli(*c), calls))
    for (args, _), (code, err, _) in zip(calls, results):
        path = next(a for a in args if a.startswith(str(d)))
        try:
            recording.load_recording(path)
            damaged = False
        except recording.RecordingError:
            damaged = True
        assert code in (0, 2), (args, err)
        assert "Traceback" not in err, err
        if code == 2:
            assert f"error: {path}: " in err, err
        elif damaged:  # read with --salvage: what was dropped
            assert f"warning: {path}: " in err and "kept" in err, err
        if code == 0 and args[0] == "export":
            assert all(os.path.getsize(a) > 1000 for a in args if a.endswith((".html", ".czml")))
    assert max(t for *_, t in results) < 120
    print("command line:", [(c[0][0], code, round(t, 1)) for c, (code, _, t) in zip(calls, results)])
