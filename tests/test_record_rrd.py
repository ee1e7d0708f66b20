"""RerunRecorder: real .rrd files written by rerun-sdk 0.41, read back with rerun's own RrdReader."""

import numpy as np
import pytest
import rerun as rr
from sinks import Interrupt

from tether_viz import recording, simulate
from tether_viz.record import channels as C
from tether_viz.record.rrd import RerunRecorder, blueprint
from tether_viz.scenario import from_dict

SHORT = {"tether": {"length_km": 20, "diameter_mm": 1.0, "links": 2},
         "run": {"end_altitude_km": 150, "output_step_s": 5.0}}


class SizeWatch:
    """Follows the recorder: notes the .rrd size at every sample, to show the file grows during the run."""

    def __init__(self, path):
        self.path, self.sizes = path, []

    def start(self, sc): pass
    def event(self, e): pass
    def finish(self, r): pass
    def close(self): pass

    def sample(self, s):
        self.sizes.append(self.path.stat().st_size if self.path.exists() else 0)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "short.rrd"
    watch = SizeWatch(path)
    result = simulate(from_dict(SHORT), [RerunRecorder(path, flush_every=40), watch])
    chunks = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream().collect().stream():
        chunks.setdefault(str(chunk.entity_path), []).append(chunk)
    return result, path, chunks, watch


def column(chunks, entity, name):
    rows = []
    for c in chunks[entity]:
        rb = c.to_record_batch()
        if name not in rb.schema.names:
            continue  # e.g. the static colours and radii of the entity
        steps = rb.column("step").to_pylist() if "step" in rb.schema.names else [0] * rb.num_rows
        rows += list(zip(steps, rb.column(name).to_pylist()))
    return [v for _, v in sorted(rows, key=lambda r: r[0])]


def test_pinned_version_and_metadata(run):
    result, path, chunks, _ = run
    assert rr.__version__.startswith(C.RERUN_SDK_PIN + ".")
    (meta,) = [c for c in chunks[C.E_META] if c.is_static]
    rb = meta.to_record_batch()
    assert rb.column("tether_viz_version").to_pylist() == [["0.1.0"]]
    assert rb.column("rerun_sdk_version").to_pylist()[0][0] == rr.__version__
    assert "km" in rb.column("scene_units").to_pylist()[0][0]


def test_scene_in_km_and_timeline(run):
    result, path, chunks, _ = run
    cap = np.array([p[0] for p in column(chunks, C.E_CAPSULE, "Points3D:positions")])
    assert cap.shape == (len(result.t), 3)
    # float32 km: ~0.5 m at Earth's radius
    assert np.allclose(cap[:, :2], result.nodes_r[:, 0] / 1e3, atol=1e-3, rtol=0)
    strips = column(chunks, C.E_TETHER, "LineStrips3D:strips")
    assert len(strips[-1][0]) == len(result.nodes_r[-1])  # reentry: capsule + N tether masses
    assert len(strips[0][0]) == len(result.nodes_r[0]) + 1  # swing: ... up to the station
    tc = next(c for c in chunks[C.E_CAPSULE] if not c.is_static).to_record_batch()
    assert {"sim_time", "step"} <= set(tc.schema.names) and "log_time" not in tc.schema.names
    assert {C.E_GLOBE, C.E_GRATICULE, C.E_ATMOSPHERE, C.E_EARTH, C.E_CAPSULE_TRAIL, C.E_STATION} <= set(chunks)
    verts = np.array(column(chunks, C.E_GLOBE, "Mesh3D:vertex_positions")[0])
    assert np.linalg.norm(verts, axis=1).max() == pytest.approx(6371.0, rel=1e-6)  # true scale, km


def test_series_profile_and_exact_copies(run):
    result, path, chunks, _ = run
    alt = np.array([v[0] for v in column(chunks, C.E_SERIES + "/altitude_km", "Scalars:scalars")])
    assert np.allclose(alt, result.altitude / 1e3, rtol=1e-15)
    q = np.array([v[0] for v in column(chunks, C.E_SERIES + "/heat_flux_W_m2", "Scalars:scalars")])
    assert np.array_equal(q, result.heat_flux)
    layers = np.array(column(chunks, C.E_PROFILE_LAYERS, "Scalars:scalars"))
    assert layers.shape[1] == 6 and np.array_equal(layers[:, 0], result.surface_temperature)
    exact = np.array(column(chunks, C.E_DATA + "/nodes_r", "Scalars:scalars"))
    assert np.array_equal(exact.reshape(result.nodes_r.shape), result.nodes_r)
    heat = [c for c in chunks[C.E_PROFILE_HEATMAP] if c.is_static]
    assert heat


def test_file_grows_during_the_run(run):
    result, path, chunks, watch = run
    grown = sorted(set(watch.sizes))
    assert len(grown) >= 1 + len(result.t) // 40 - 1  # one step up per flushed batch
    assert watch.sizes[-1] < path.stat().st_size


def test_blueprint_builds():
    bp = blueprint()
    assert bp is not None


def test_ctrl_c_gives_a_finalised_file(tmp_path):
    path = tmp_path / "int.rrd"
    result = simulate(from_dict(SHORT), [RerunRecorder(path), Interrupt(30)])
    assert result.stop_reason == "interrupted"
    rr.chunk.RrdReader(str(path)).store()  # the lazy store needs the footer: finalised
    rec = recording.load_recording(path)
    assert rec.complete and rec.result.summary["stop_reason"] == "interrupted"
    assert len(rec.result.t) == 30


def test_truncated_rrd_salvaged(run, tmp_path):
    result, path, chunks, _ = run
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(recording.RecordingError, match="truncated"):
        recording.load(cut)
    rec = recording.load_recording(cut, salvage=True)
    assert rec.salvaged and not rec.complete
    n = len(rec.result.t)
    assert 0 < n < len(result.t)
    assert np.array_equal(rec.result.altitude, result.altitude[:n])
