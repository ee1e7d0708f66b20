"""Read recordings (.mcap, .rrd) back into a ``tether_viz.run.result.Result``; salvage truncated files.

    >>> result = load("recordings/paper_20km_1mm.mcap")        # doctest: +SKIP
    >>> rec = load_recording("recordings/paper_20km_1mm.rrd")   # doctest: +SKIP
    >>> rec.topics["capsule"]["surface_temperature_K"].max()   # doctest: +SKIP

Both formats hold exact SI copies of every Sample field (MCAP ``/sample``, Rerun ``/data/<field>``),
so the Result round-trips to float precision. A recording that was killed mid-run has no summary and
is "incomplete"; an MCAP file cut mid-chunk has no footer and is read with ``salvage=True`` (or
rewritten into a clean file with ``salvage(path, out)``). A damaged file (cut, overwritten, a range
repeated) is a RecordingError, or with ``salvage=True`` the samples before the damage, with
``Recording.damage`` saying what was dropped; no length field read from a file allocates more than the
file's size, and an .rrd is decoded only after rerun's CLI has read it in a process of its own (rerun's
decoder aborts its process on some damaged bytes).
"""

import json
import math
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from tether_viz.physics.frames import Earth
from tether_viz.record import channels as C
from tether_viz.record import integrity
from tether_viz.record.columns import stack
from tether_viz.run.result import Event, Result, Sample, build_result

MCAP_MAGIC = b"\x89MCAP0\r\n"
RRD_MAGIC = b"RRF2"


class RecordingError(Exception):
    """A recording that cannot be read: missing, foreign, truncated, damaged, or from an unknown version."""

    def __init__(self, path, message: str, incomplete: bool = False):
        super().__init__(f"{path}: {message}")
        self.path = str(path)
        self.incomplete = incomplete


@dataclass
class Recording:
    """What a recording holds: the rebuilt Result, the metadata, and per-topic field arrays.

    ``topics["capsule"]`` maps each ``/capsule/state`` field to an array over time (likewise
    ``station`` for ``/station/state``), computed from the exact samples for both formats, so a value
    the JSON holds as null stays what it was (inf, e.g. no strength left, or NaN); ``complete`` is
    False for a run that never wrote its summary.
    """

    path: str
    format: str  # "mcap" or "rrd"
    result: Result
    metadata: dict
    topics: dict = field(default_factory=dict)
    complete: bool = True
    salvaged: bool = False
    damage: str = ""  # what a salvaged read dropped and why, a sentence naming the file; "" if nothing


class DamagedRecordingWarning(UserWarning):
    """A recording read with ``salvage=True`` that was damaged: the message says what was dropped."""


def load(path: str | Path, salvage: bool = False) -> Result:
    """Read an .mcap or .rrd recording back into a Result; a salvaged one warns what was dropped."""
    rec = load_recording(path, salvage=salvage)
    if rec.damage:
        warnings.warn(rec.damage, DamagedRecordingWarning, stacklevel=2)
    return rec.result


def load_recording(path: str | Path, salvage: bool = False) -> Recording:
    path = Path(path)
    kind = _sniff(path)
    if kind == "mcap":
        return _load_mcap(path, salvage)
    return _load_rrd(path, salvage)


def _sniff(path: Path) -> str:
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except FileNotFoundError:
        raise RecordingError(path, "no such file") from None
    except IsADirectoryError:
        raise RecordingError(path, "is a directory, not a recording") from None
    except OSError as err:
        raise RecordingError(path, f"cannot be read ({err.strerror})") from None
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(RRD_MAGIC):
        return "rrd"
    if not head:
        raise RecordingError(path, "is empty (the recorder never wrote to it)", incomplete=True)
    raise RecordingError(path, "is neither an MCAP nor a Rerun .rrd file (unknown leading bytes)")


def _check_metadata(path, meta: dict | None, fmt: str):
    if not meta or meta.get("format") != C.FORMAT:
        raise RecordingError(
            path,
            f"is a {fmt} file but not a tether_viz recording, or one cut short before its metadata (no "
            f"'{C.METADATA_NAME}' metadata with format '{C.FORMAT}')",
        )
    try:
        version = int(meta.get("format_version", ""))
    except (TypeError, ValueError):
        version = None
    if version is None or version > C.FORMAT_VERSION or version < 1:
        raise RecordingError(
            path,
            f"was written with recording format version {meta.get('format_version')!r} "
            f"(tether_viz {meta.get('tether_viz_version', '?')}); this tether_viz reads "
            f"versions 1 to {C.FORMAT_VERSION}",
        )


def _scenario(path, meta: dict):
    from tether_viz.scenario.case import ScenarioError, from_dict

    try:
        doc = json.loads(meta.get("scenario_values_json") or "{}")
        return from_dict(doc, source=meta.get("scenario_source", str(path)), text=meta.get("scenario_text", ""))
    except (ScenarioError, ValueError, TypeError, AttributeError, KeyError) as err:
        raise RecordingError(path, f"its stored scenario cannot be rebuilt ({err})") from None


_ARRAY_FIELDS = {
    "q",
    "q_dot",
    "nodes_r",
    "nodes_v",
    "station_r",
    "station_v",
    "tension",
    "temperature",
    "tether_temperature",
    "tether_load",
    "tether_strength_use",
    "link_broken",
    "tether_strain",
}
_BOOL_FIELDS = {"link_broken"}


def _ensemble(summary: dict | None) -> dict | None:
    """The ensemble's statistics a /summary carries under "ensemble" ([run] ensemble > 1); None for a single
    run's recording and for recordings written before ensembles (the format is otherwise the same)."""
    ensemble = (summary or {}).get("ensemble")
    return ensemble if isinstance(ensemble, dict) else None


def _sample_from_record(d: dict) -> Sample:
    kw = {}
    for f in fields(Sample):
        v = d.get(f.name)  # None: a field this recording predates
        if isinstance(v, list) or v is None and f.name in _ARRAY_FIELDS:
            kw[f.name] = np.array(v if v is not None else [], dtype=float)  # "nan", "inf" strings -> floats
            if f.name in _BOOL_FIELDS:
                kw[f.name] = kw[f.name].astype(bool)
        elif f.name == "phase":
            kw[f.name] = v
        else:
            kw[f.name] = math.nan if v is None else float(v)  # float("inf") for "inf"
    return Sample(**kw)


# --- MCAP -------------------------------------------------------------------------------------------------
def _mcap_records(path: Path, salvage: bool):
    """(metadata records, [(topic, log_time, data)] in log-time order, damage) of the file: damage is "" for a
    file read to its end, else a sentence saying where it stopped (``salvage``; otherwise a RecordingError)."""
    from mcap.records import Channel, Message, Metadata

    records, size, stop = integrity.mcap_scan(path)
    channels, metas, messages, last = {}, {}, [], -1
    for rec in records:
        if isinstance(rec, Channel):
            channels[rec.id] = rec.topic
        elif isinstance(rec, Message) and rec.channel_id in channels:
            topic = channels[rec.channel_id]
            if topic == C.SAMPLE and rec.log_time < last:  # samples are written in time order: a repeated range
                stop = (None, f"a sample at {rec.log_time * 1e-9:.3f} s follows one at {last * 1e-9:.3f} s")
                break
            last = rec.log_time if topic == C.SAMPLE else last
            messages.append((topic, rec.log_time, rec.data))
        elif isinstance(rec, Metadata):
            metas[rec.name] = dict(rec.metadata)
    messages.sort(key=lambda m: m[1])  # stable: ties stay in file order, as mcap's indexed reader gives them
    if stop is None:
        return metas, messages, ""
    where = f" at byte {stop[0]:,} of {size:,}" if stop[0] is not None else ""
    if not salvage:
        raise RecordingError(
            path,
            f"is truncated or damaged{where} ({stop[1]}); if it comes from a killed run, read the part before "
            "with --salvage (tether-viz check, view, export), tether_viz.record.readback.load(path, salvage=True), "
            "or rewrite it with tether_viz.record.readback.salvage(path, out)",
            incomplete=True,
        )
    return metas, messages, f"unreadable{where} ({stop[1]})" if stop[1] != integrity.DATA_ALTERED else stop[1]


def salvage(path, out=None) -> int:
    """Rewrite the intact prefix of a truncated recording into a clean file; return the messages kept.

    For MCAP, every intact record up to the first broken one; for .rrd, ``rerun rrd merge
    --continue-on-error``. ``out`` defaults to ``<name>.salvaged<suffix>`` beside the input.
    """
    path = Path(path)
    kind = _sniff(path)
    out = Path(out) if out else path.with_name(path.stem + ".salvaged" + path.suffix)
    if kind == "rrd":
        try:
            proc = integrity.rerun_cli(path, "rrd", "merge", "--continue-on-error", "-o", str(out), str(path))
        except integrity.CliError as err:
            raise RecordingError(path, str(err)) from None
        if proc.returncode != 0 or not out.exists():
            raise RecordingError(path, f"rerun rrd merge could not recover it: {proc.stderr.strip()[-300:]}")
        return -1
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    n = 0
    with open(out, "wb") as f:
        w = Writer(f, chunk_size=C.MCAP_CHUNK_SIZE, compression=CompressionType.ZSTD, enable_data_crcs=True)
        w.start(profile="", library="tether_viz salvage")
        schemas, chans = {}, {}
        for rec in integrity.mcap_scan(path)[0]:
            if isinstance(rec, Schema):
                schemas[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data) if rec.id else 0
            elif isinstance(rec, Channel):
                chans[rec.id] = w.register_channel(
                    rec.topic, rec.message_encoding, schemas.get(rec.schema_id, 0), dict(rec.metadata)
                )
            elif isinstance(rec, Message) and rec.channel_id in chans:
                w.add_message(chans[rec.channel_id], rec.log_time, rec.data, rec.publish_time, rec.sequence)
                n += 1
            elif isinstance(rec, Metadata):
                w.add_metadata(rec.name, dict(rec.metadata))
        w.finish()
    return n


def _load_mcap(path: Path, salvage_: bool) -> Recording:
    metas, messages, damage = _mcap_records(path, salvage_)
    meta = metas.get(C.METADATA_NAME)
    _check_metadata(path, meta, "MCAP")
    scenario = _scenario(path, meta)
    import msgspec

    dec = msgspec.json.Decoder()
    samples, events, summary, profile_depth = [], [], None, None
    try:
        for topic, _, data in messages:
            if topic == C.SAMPLE:
                samples.append(_sample_from_record(dec.decode(data)))
            elif topic == C.EVENTS:
                e = dec.decode(data)
                events.append(Event(float(e["t_s"]), e["kind"], e.get("detail", "")))
            elif topic == C.SUMMARY:
                summary = dec.decode(data)
            elif topic == C.PROFILE and profile_depth is None:
                profile_depth = dec.decode(data)["depth_mm"]
        depth = metas.get(C.METADATA_NAME + ".result", {}).get("depth_m_json")
        depth = json.loads(depth) if depth else [x * 1e-3 for x in (profile_depth or [])]
    except (msgspec.DecodeError, ValueError, KeyError, TypeError, AttributeError) as err:
        raise RecordingError(path, f"holds a malformed message ({err})") from None
    return _recording(path, "mcap", scenario, meta, (samples, events, summary, depth), damage, summary is not None)


def _recording(path, fmt: str, scenario, meta: dict, parts: tuple, damage: str, whole: bool) -> Recording:
    """The Recording of what was read: ``parts`` (samples, events, summary, depth); ``damage`` where reading
    stopped ("" if nowhere), made a sentence saying what was kept; ``whole``: no sample is missing."""
    samples, events, summary, depth = parts
    try:
        result = build_result(scenario, samples, events, summary or {}, depth, _ensemble(summary))
        topics = _topics(samples, scenario)
    except (ValueError, IndexError, KeyError, TypeError, AttributeError) as err:
        raise RecordingError(path, f"holds samples that do not fit together ({err})") from None
    if damage:
        kept = f"{len(samples)} sample{'s' * (len(samples) != 1)} kept"
        kept += f", the last at t = {samples[-1].t:.1f} s" if samples else ""
        damage = f"{path}: {damage}: {kept}; " + ("none is missing" if whole else "the rest is dropped")
    return Recording(
        str(path),
        fmt,
        result,
        dict(meta),
        topics,
        complete=summary is not None,
        salvaged=bool(damage),
        damage=damage,
    )


def _topics(samples: list[Sample], scenario) -> dict:
    """The /capsule/state and /station/state fields of the samples, each an array over time (vectors a list over
    time of [x, y, z] or None)."""
    if not samples:
        return {"capsule": {}, "station": {}}
    c = stack(samples)
    return {
        "capsule": _arrays(C.capsule_state(c)),
        "station": _arrays(C.station_state(c, Earth(scenario.earth_shape, scenario.earth_radius))),
    }


def _arrays(fields_: dict) -> dict:
    return {
        k: C.vector_rows(v) if k in C.VECTOR_FIELDS else v if v.dtype.kind == "U" else np.asarray(v, float)
        for k, v in fields_.items()
    }


# --- Rerun ------------------------------------------------------------------------------------------------
def _rrd_store(path: Path, salvage_: bool):
    """(rerun's chunk store of the file, "" or where reading it stopped): a file rerun's decoder crashes on is
    cut before the message it crashes on; one it cannot read is rewritten by ``rerun rrd merge
    --continue-on-error`` (``salvage_``; otherwise both are a RecordingError)."""
    import tempfile

    import rerun as rr

    def read(src):
        with warnings.catch_warnings():  # "no footer": a killed run; stream() reads it all the same
            warnings.simplefilter("ignore")
            return rr.chunk.RrdReader(str(src)).stream().collect()

    try:
        crash = integrity.rrd_crash(path)
    except integrity.CliError as err:
        raise RecordingError(path, str(err)) from None
    if crash and not salvage_:
        raise RecordingError(path, f"is damaged: rerun's decoder fails on it ({crash}); {_RRD_HINT}", incomplete=True)
    with tempfile.TemporaryDirectory() as tmp:
        src, damage = path, ""
        if crash:
            try:
                src, kept, total = integrity.rrd_decodable(path, Path(tmp))
            except integrity.CliError as err:
                raise RecordingError(path, str(err)) from None
            damage = f"rerun's decoder fails on its message {kept + 1} of {total} ({crash})"
        try:
            return read(src), damage
        except Exception as err:  # rerun's reader raises its own errors on damaged bytes
            if not salvage_:
                raise RecordingError(path, f"is truncated or damaged ({err}); {_RRD_HINT}", incomplete=True) from None
            damage = damage or f"unreadable ({str(err)[:200]})"
        fixed = Path(tmp) / "fixed.rrd"
        salvage(src, fixed)
        try:
            return read(fixed), damage
        except Exception as err:
            raise RecordingError(path, f"could not be salvaged ({err})") from None


_RRD_HINT = (
    "read the part before the damage with --salvage (tether-viz check, view, export) or "
    "tether_viz.record.readback.load(path, salvage=True), or rewrite it with "
    "tether_viz.record.readback.salvage(path, out) (rerun rrd merge --continue-on-error)"
)


def _load_rrd(path: Path, salvage_: bool) -> Recording:
    import rerun as rr

    if not rr.__version__.startswith(C.RERUN_SDK_PIN + "."):
        raise RecordingError(path, f"needs rerun-sdk {C.RERUN_SDK_PIN}.* to read .rrd files, found {rr.__version__}")
    store, damage = _rrd_store(path, salvage_)
    try:
        static, temporal = _rrd_columns(store)
    except (ValueError, KeyError, TypeError, IndexError) as err:
        raise RecordingError(path, f"holds a malformed chunk ({err})") from None
    meta = {k: _one(v) for k, v in static.get(C.E_META, {}).items()}
    _check_metadata(path, meta, "Rerun .rrd")
    altered = []  # what fails its checksum (recordings written before 0.3.0 have none)
    if not _crc_holds(static.get(C.E_DATA, {}).get("metadata_crc32"), integrity.non_empty(meta)):
        altered.append("its metadata fails its checksum, so the scenario read back may be wrong")
    meta.setdefault("scenario_text", "")
    scenario = _scenario(path, meta)
    try:
        samples, gap = _rrd_samples(static, temporal)
        events, bad_event = _rrd_events(store)
        sj = _one(static.get(C.E_SUMMARY, {}).get("summary_json"))
        summary = json.loads(sj) if sj else None
        if summary is not None and not _crc_holds(static[C.E_SUMMARY].get("summary_crc32"), sj):
            altered.append("its summary fails its checksum and is dropped")
            summary = None
        depth = static.get(C.E_META + "/depth_m", {}).get("Scalars:scalars", [])
    except (ValueError, KeyError, TypeError, IndexError, AttributeError) as err:
        raise RecordingError(path, f"holds malformed data ({err})") from None
    if bad_event:
        altered.append(bad_event)
    if (gap or altered) and not salvage_:
        raise RecordingError(
            path, f"is damaged: {'; '.join([gap, *altered] if gap else altered)}; {_RRD_HINT}", incomplete=True
        )
    damage = "; ".join(x for x in (damage, gap, *altered) if x)
    parts = (samples, events, summary, depth)
    return _recording(path, "rrd", scenario, meta, parts, damage, summary is not None and not gap)


def _one(value):
    """A static AnyValues value: the value of a one-element list."""
    return value[0] if isinstance(value, list) and len(value) == 1 else value


def _crc_holds(stored, value) -> bool:
    """Whether ``value`` has the checksum ``stored`` beside it; True where there is none (older recordings)."""
    return stored is None or _one(stored) == integrity.text_crc32(value)


def _rrd_columns(store) -> tuple:
    """({entity: {column: last value}} of the static /data, /meta and /summary chunks, {entity: [(steps,
    {column: values})]} of the temporal ones)."""
    static, temporal = {}, {}
    for chunk in store.stream():
        ent = str(chunk.entity_path)
        if not (ent.startswith(C.E_DATA) or ent in (C.E_META, C.E_SUMMARY, C.E_META + "/depth_m")):
            continue
        rb = chunk.to_record_batch()
        names = rb.schema.names
        if chunk.is_static:
            static.setdefault(ent, {}).update(
                {n: rb.column(n).to_pylist()[-1] for n in names if not n.startswith("rerun.")}
            )
        else:
            temporal.setdefault(ent, []).append(
                (
                    rb.column("step").to_pylist(),
                    {
                        n: rb.column(n).to_pylist()
                        for n in names
                        if not n.startswith("rerun.") and n not in ("step", "sim_time")
                    },
                )
            )
    return static, temporal


def _rrd_samples(static: dict, temporal: dict) -> tuple:
    """(the Samples of the /data columns, "" or why the columns hold more than them). A sample is a step that
    every field has: the steps 0, 1, ... up to the first one a field lacks (a run killed mid-batch writes some
    fields' rows and not others'); a field lacking a step it has later ones of, fields of unequal lengths in
    a finished run, or a malformed row, is damage."""
    sj = static.get(C.E_DATA, {}).get("shapes_json")
    if not sj:  # written with the first batch: a run killed in it has no samples
        return [], ""
    shapes = json.loads(sj[0] if isinstance(sj, list) else sj)
    rows = {}  # field -> {step: row}; a field neither logged nor in the shapes is one this recording predates
    for f in fields(Sample):
        if f"{C.E_DATA}/{f.name}" in temporal or f.name in shapes or f.name == "phase":
            rows[f.name] = {}
            for steps, cols in temporal.get(f"{C.E_DATA}/{f.name}", []):
                col = next(iter(cols.values())) if len(cols) == 1 else cols.get("Scalars:scalars")
                for k, v in zip(steps, col):
                    rows[f.name].setdefault(k, v)
    crcs = {}  # step -> its values' CRC-32 (recordings written before 0.3.0 have none)
    for steps, cols in temporal.get(C.E_DATA_CRC, []):
        for k, v in zip(steps, cols.get("Scalars:scalars", [])):
            crcs.setdefault(k, v)
    if crcs:
        rows["crc32"] = crcs
    runs = {name: next(i for i in range(len(r) + 1) if i not in r) for name, r in rows.items()}
    gap = next((f"its /data/{k} lacks step {runs[k]} but holds later ones" for k in rows if len(rows[k]) > runs[k]), "")
    if not gap and static.get(C.E_SUMMARY) and len(set(runs.values())) > 1:  # a finished run logs every field
        short = min(runs, key=runs.get)
        gap = f"its /data/{short} holds {runs[short]} steps, other fields {max(runs.values())}"
    samples = []
    for i in range(min(runs.values())):
        row = {name: r[i] for name, r in rows.items()}
        if crcs and _one(row["crc32"]) != _values_crc32(row, rows):
            return samples, f"its sample {i} fails its checksum (a value is altered)"
        try:
            samples.append(_rrd_sample(row, shapes))
        except (ValueError, TypeError, IndexError) as err:
            return samples, f"its sample {i} is malformed ({err})"
    return samples, gap


def _values_crc32(row: dict, fields_: dict) -> float:
    """The CRC-32 of one step's /data values as the recorder made it: the fields in ``Sample``'s order."""
    values = [math.nan if x is None else x for name in fields_ if name != "crc32" for x in (row[name] or ())]
    return integrity.values_crc32([values])[0]


def _rrd_sample(row: dict, shapes: dict) -> Sample:
    """The Sample of one step's /data rows (each a list of values; None for NaN)."""
    kw = {}
    for f in fields(Sample):
        col = row.get(f.name)
        if col is None:  # a field this recording predates
            kw[f.name] = np.array([]) if f.name in _ARRAY_FIELDS else math.nan
            continue
        v = np.array([math.nan if x is None else x for x in col], float)
        shape = shapes.get(f.name, [-1] if f.name in _ARRAY_FIELDS else [])
        if f.name == "phase" or not shape:
            if v.shape != (1,) or f.name == "phase" and v[0] not in (0.0, 1.0):
                raise ValueError(f"{f.name} is {col!r}")
            kw[f.name] = C.PHASES[int(v[0])] if f.name == "phase" else float(v[0])
            continue
        kw[f.name] = v.reshape([-1] + list(shape[1:]) if len(shape) > 1 else [-1])
        if f.name in _BOOL_FIELDS:
            kw[f.name] = kw[f.name].astype(bool)
    return Sample(**kw)


def _rrd_events(store) -> tuple:
    """(the events, "" or the first one that fails its checksum: it and those after it are dropped)."""
    out = []
    for chunk in store.stream():
        if str(chunk.entity_path) != C.E_EVENTS or chunk.is_static:
            continue
        rb = chunk.to_record_batch()
        names = ("t_s", "kind", "detail", "crc32") if "crc32" in rb.schema.names else ("t_s", "kind", "detail")
        for t, kind, detail, *crc in zip(*(rb.column(n).to_pylist() for n in names)):
            out.append((Event(float(_one(t)), _one(kind), _one(detail) or ""), crc))
    out.sort(key=lambda ec: ec[0].t)
    for i, (e, crc) in enumerate(out):
        if crc and not _crc_holds(crc[0], [e.t, e.kind, e.detail]):
            return [
                e for e, _ in out[:i]
            ], f"its event {i} fails its checksum: it and {len(out) - i - 1} after it are dropped"
    return [e for e, _ in out], ""
