"""McapRecorder: real MCAP files written by the mcap library, read back with its reader."""

import json
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from mcap.reader import make_reader
from sinks import Interrupt

from tether_viz import recording, simulate
from tether_viz.cli import json_ready
from tether_viz.record import channels as C
from tether_viz.record.mcap_log import McapRecorder
from tether_viz.scenario import from_dict

SHORT = {"tether": {"length_km": 20, "diameter_mm": 1.0, "links": 2},
         "run": {"end_altitude_km": 150, "output_step_s": 5.0}}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("mcap") / "short.mcap"
    scenario = from_dict(SHORT, source="short.toml", text="# short\n")
    result = simulate(scenario, [McapRecorder(path)])
    return scenario, result, path


def messages(path, topic):
    with open(path, "rb") as f:
        reader = make_reader(f)
        return [(m.log_time, json.loads(m.data)) for _, _, m in reader.iter_messages(topics=[topic])]


def test_schemas_channels_and_metadata(run):
    scenario, result, path = run
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        topics = {c.topic: c for c in summary.channels.values()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    for topic in (C.CAPSULE, C.TETHER, C.STATION, C.PROFILE, C.EVENTS, C.SUMMARY, C.SCENE, C.EARTH_SCENE, C.TF):
        assert topics[topic].message_encoding == "json"
    assert schemas["foxglove.SceneUpdate"].encoding == "jsonschema"
    fx = json.loads(schemas["foxglove.FrameTransforms"].data)
    assert fx["title"] == "foxglove.FrameTransforms" and "transforms" in fx["properties"]
    assert meta[C.METADATA_NAME]["scenario_text"] == "# short\n"
    assert meta[C.METADATA_NAME]["tether_viz_version"] == "0.1.0"
    assert meta[C.METADATA_NAME]["format_version"] == str(C.FORMAT_VERSION)
    assert len(summary.chunk_indexes) > 3  # small chunks: a crash loses little
    sizes = sorted(ci.uncompressed_size for ci in summary.chunk_indexes)
    assert sizes[-2] < 2 * C.MCAP_CHUNK_SIZE  # all but the one holding the static Earth scene


def test_capsule_state_values_and_epoch_timestamps(run):
    scenario, result, path = run
    msgs = messages(path, C.CAPSULE)
    assert len(msgs) == len(result.t)
    epoch_ns = int(scenario.epoch.timestamp()) * 10**9
    assert epoch_ns > 1.8e18  # 2030, not 1970-zero
    for (log_time, m), t, h, q, r in zip(msgs, result.t, result.altitude, result.heat_flux, result.nodes_r):
        assert log_time == epoch_ns + round(t * 1e9)
        assert m["t_s"] == t and m["altitude_km"] == pytest.approx(h / 1e3, rel=1e-15)
        assert m["heat_flux_W_m2"] == q
        assert m["position_km"][:2] == pytest.approx(r[0] / 1e3, rel=1e-15)
    required = {"t_s", "phase", "position_km", "velocity_m_s", "altitude_km", "speed_m_s", "relative_speed_m_s",
                "flight_path_angle_deg", "drag_N", "tether_force_N", "knudsen", "cd", "heat_flux_W_m2",
                "surface_temperature_K"}
    assert required <= set(msgs[0][1])
    assert msgs[-1][1]["surface_temperature_K"] == result.surface_temperature[-1]


def test_tether_profile_events_summary(run):
    scenario, result, path = run
    links = messages(path, C.TETHER)
    assert np.allclose(np.array(links[-1][1]["nodes_km"])[:, :2], result.nodes_r[-1] / 1e3, rtol=1e-15)
    assert links[-1][1]["angles_deg"] == pytest.approx(np.degrees(result.q[-1][2:]))
    prof = messages(path, C.PROFILE)
    assert prof[-1][1]["temperature_K"] == result.temperature[-1].tolist()
    assert prof[0][1]["depth_mm"] == pytest.approx(result.depth * 1e3)
    station = messages(path, C.STATION)
    assert station[0][1]["phase"] == "swing" and abs(station[0][1]["swing_angle_deg"]) == pytest.approx(45.0, abs=0.2)
    assert station[0][1]["swing_angle_deg"] == pytest.approx(np.degrees(result.q[0][2]))
    events = [m for _, m in messages(path, C.EVENTS)]
    assert [e["kind"] for e in events] == [e.kind for e in result.events]
    assert events[-1]["stop_reason"] == "end altitude"
    (_, summ), = messages(path, C.SUMMARY)
    assert summ == json.loads(json.dumps(json_ready(result.summary)))
    tf = messages(path, C.TF)
    last = tf[-1][1]["transforms"][0]
    assert last["child_frame_id"] == "earth"
    assert last["rotation"]["z"] == pytest.approx(np.sin(result.earth_angle[-1] / 2))


KILL_SCRIPT = textwrap.dedent("""
    import os, signal, sys
    from tether_viz import simulate
    from tether_viz.scenario import from_dict
    from tether_viz.record.mcap_log import McapRecorder
    from tether_viz.record.rrd import RerunRecorder

    class Killer:
        n = 0
        def start(self, sc): pass
        def sample(self, s):
            self.n += 1
            if self.n == int(sys.argv[3]):
                os.kill(os.getpid(), signal.SIGKILL)
        def event(self, e): pass
        def finish(self, r): pass
        def close(self): pass

    sc = from_dict({"tether": {"length_km": 20, "diameter_mm": 1.0, "links": 2},
                    "run": {"end_altitude_km": 150, "output_step_s": 2.0}})
    simulate(sc, [RerunRecorder(sys.argv[1], flush_every=50), McapRecorder(sys.argv[2], chunk_size=16384), Killer()])
""")


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    d = tmp_path_factory.mktemp("killed")
    rrd, mcap = d / "k.rrd", d / "k.mcap"
    proc = subprocess.run([sys.executable, "-c", KILL_SCRIPT, str(rrd), str(mcap), "230"], capture_output=True)
    assert proc.returncode == -signal.SIGKILL
    ref = simulate(from_dict({"tether": {"length_km": 20, "diameter_mm": 1.0, "links": 2},
                              "run": {"end_altitude_km": 150, "output_step_s": 2.0}}))
    return rrd, mcap, ref


def test_killed_mcap_needs_salvage_and_recovers_prefix(killed, tmp_path):
    rrd, mcap, ref = killed
    with pytest.raises(recording.RecordingError, match="salvage") as err:
        recording.load(mcap)
    assert err.value.incomplete
    rec = recording.load_recording(mcap, salvage=True)
    n = len(rec.result.t)
    assert not rec.complete and rec.salvaged
    assert 150 < n < 230  # lost at most the open 16 KiB chunk
    assert np.array_equal(rec.result.altitude, ref.altitude[:n])
    assert np.array_equal(rec.result.temperature, ref.temperature[:n])
    out = tmp_path / "fixed.mcap"
    kept = recording.salvage(mcap, out)
    assert kept > 5 * n
    with open(out, "rb") as f:  # a clean, indexed file now
        assert make_reader(f).get_summary().statistics.message_count == kept
    assert np.array_equal(recording.load(out).altitude, ref.altitude[:n])


def test_killed_rrd_opens_with_the_flushed_prefix(killed):
    rrd, mcap, ref = killed
    rec = recording.load_recording(rrd)
    n = len(rec.result.t)
    assert not rec.complete
    assert n >= 200 and n % 50 == 0  # every flushed batch of 50 samples is there
    assert np.array_equal(rec.result.altitude, ref.altitude[:n])


def test_truncated_mcap_mid_file(run, tmp_path):
    scenario, result, path = run
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(recording.RecordingError, match="truncated"):
        recording.load(cut)
    part = recording.load(cut, salvage=True)
    n = len(part.t)
    assert 0 < n < len(result.t)
    assert np.array_equal(part.heat_flux, result.heat_flux[:n])


def test_ctrl_c_gives_a_finalised_file(tmp_path):
    path = tmp_path / "int.mcap"
    result = simulate(from_dict(SHORT), [McapRecorder(path), Interrupt(40)])
    assert result.stop_reason == "interrupted"
    with open(path, "rb") as f:
        assert make_reader(f).get_summary() is not None  # indexed footer written
    rec = recording.load_recording(path)
    assert rec.complete and rec.result.summary["stop_reason"] == "interrupted"
    assert len(rec.result.t) == len(result.t) == 40
    assert rec.result.events[-1].kind == "end" and rec.result.events[-1].detail == "interrupted"
