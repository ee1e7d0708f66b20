"""Equivalent ballistic coefficient, tether safety, equivalents and parameter studies."""

import csv
import math

import numpy as np
import pytest

from tether_viz import analysis, study
from tether_viz.scenario import ScenarioError, from_dict
from tether_viz.simulate import simulate

SHORT = {"release": {"altitude_km": 120.0, "speed_m_s": 7600.0, "flight_path_angle_deg": -1.5}}


def test_untethered_beta_with_constant_cd_is_the_papers_701():
    sc = from_dict({"tether": {"length_km": 20.0, "diameter_mm": 1.0, "links": 0}, "capsule": {"drag": 1.8}})
    beta = simulate(sc).summary["beta_equiv_kg_m2"]
    # paper Sec. III.B: β = m / (C_D S) = 4800 / (1.8 · π · 1.1²) = 701 kg/m²
    assert beta == pytest.approx(4800 / (1.8 * math.pi * 1.1**2), rel=1e-9)
    assert round(beta) in (701, 702)


def test_beta_of_synthetic_series():
    h = np.linspace(130e3, 20e3, 500)
    rho = 1.2 * np.exp(-h / 7e3)
    v = np.full_like(h, 7000.0)
    cds = 5.0  # m²
    drag = 0.5 * rho * v**2 * cds
    assert analysis.beta_equiv(1000.0, h, rho, v, drag, np.zeros_like(h)) == pytest.approx(200.0)
    # a tether pulling as hard as the capsule's own drag doubles C_D S: β halves (eq. B5)
    assert analysis.beta_equiv(1000.0, h, rho, v, drag, drag) == pytest.approx(100.0)
    # a run that never reached the hypersonic range has no β
    assert analysis.beta_equiv(1000.0, h[:10], rho[:10], v[:10], drag[:10], drag[:10]) is None


def test_tether_safety_factor():
    tension = np.array([[10.0, -50.0], [300.0, 20.0], [100.0, 250.0]])
    t = np.array([0.0, 1.0, 2.0])
    area = math.pi * 1e-3**2 / 4
    factor, when, link, stress = analysis.tether_safety(tension, t, 1e-3, 5.8e9)
    assert (when, link) == (1.0, 1)
    assert stress == pytest.approx(300.0 / area)
    assert factor == pytest.approx(5.8e9 * area / 300.0)
    # compression is slack for a real tether: an all-compressed tether is unloaded
    assert analysis.tether_safety(-np.abs(tension), t, 1e-3, 5.8e9)[0] == math.inf


def test_the_papers_one_millimetre_tether_would_break():
    s = simulate(from_dict({"tether": {"length_km": 20.0, "diameter_mm": 1.0, "links": 4}, **SHORT})).summary
    # 1 mm of Zylon holds 5.8 GPa · 0.785 mm² = 4.6 kN; the tether's drag loads it far beyond
    assert s["min_tether_safety_factor"] < 1.0
    assert s["peak_tether_stress_Pa"] == pytest.approx(5.8e9 / s["min_tether_safety_factor"])


def write(path, text):
    path.write_text(text)
    return path


@pytest.fixture
def base(tmp_path):
    return write(tmp_path / "base.toml", """
[tether]
length_km = 20.0
diameter_mm = 1.0
links = 2
[release]
altitude_km = 120.0
speed_m_s = 7600.0
flight_path_angle_deg = -1.5
""")


@pytest.mark.parametrize("body, key, words", [
    ('[sweep]\n"tether.lenght_km" = [1]', "sweep.tether.lenght_km", "not a scenario key"),
    ("[sweep]", "sweep", "is empty"),
    ('[sweep]\n"tether.links" = []', "sweep.tether.links", "non-empty list"),
    ('[sweep]\n"tether.links" = [2, 2.5]', "tether.links", "fractional"),
    ('colour = "red"\n[sweep]\n"tether.links" = [2]', "colour", "unknown key"),
])
def test_bad_studies_are_rejected_before_running(tmp_path, base, body, key, words):
    path = write(tmp_path / "study.toml", f'base = "base.toml"\n{body}\n')
    with pytest.raises(ScenarioError) as info:
        study.load_study(path)
    assert info.value.key == key
    assert words in str(info.value)


def test_a_bad_layer_in_the_base_is_rejected(tmp_path):
    write(tmp_path / "base.toml", '[tether]\nlength_km = 20.0\ndiameter_mm = 1.0\n[[heat_shield.layers]]\n'
          'material = "x"\nthickness_mm = 0.0\nconductivity_W_mK = 1.0\ndiffusivity_m2_s = 1e-6\n')
    path = write(tmp_path / "study.toml", 'base = "base.toml"\n[sweep]\n"tether.links" = [2]\n')
    with pytest.raises(ScenarioError) as info:
        study.load_study(path)
    assert "thickness_mm" in str(info.value)


def test_a_small_study_writes_its_table_and_figures(tmp_path, base):
    path = write(tmp_path / "study.toml", 'base = "base.toml"\nequivalents = false\n'
                                          '[sweep]\n"tether.diameter_mm" = [1.0, 2.0]\n')
    rows = study.run_study(study.load_study(path), tmp_path / "out", workers=2, progress=False)
    assert [r["status"] for r in rows] == ["ok", "ok"]
    with open(tmp_path / "out" / "table.csv") as f:
        table = list(csv.DictReader(f))
    assert [float(r["tether.diameter_mm"]) for r in table] == [1.0, 2.0]
    for r in table:  # the tether lowers the peak heat flux below its untethered twin's
        assert float(r["peak_heat_flux_W_m2"]) < float(r["untethered_peak_heat_flux_W_m2"])
        assert float(r["heat_flux_decrease_pct"]) == pytest.approx(
            100 * (1 - float(r["peak_heat_flux_W_m2"]) / float(r["untethered_peak_heat_flux_W_m2"])))
    assert float(table[1]["heat_flux_decrease_pct"]) > float(table[0]["heat_flux_decrease_pct"])  # thicker drags more
    for name in ("fig6_heat_flux.png", "fig8_reduction.png", "fig10_beta_and_safety.png", "speed_altitude.png"):
        assert (tmp_path / "out" / name).stat().st_size > 10_000


def test_a_failing_case_is_reported_not_raised(monkeypatch, base):
    def broken(scenario):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(study, "simulate", broken)
    out = study.run_case(0, "tethered", from_dict({"tether": {"length_km": 20.0, "diameter_mm": 1.0}}))
    assert out["status"] == "failed: RuntimeError: solver exploded"


def test_equivalent_untethered_mass_gives_the_same_peak_temperature():
    sc = from_dict({"tether": {"length_km": 20.0, "diameter_mm": 2.0, "links": 2}, **SHORT})
    s = simulate(sc).summary
    ratio = study.equivalent_untethered(sc, s, "mass", xtol_rel=1e-4)
    assert 0.01 < ratio < 1.0
    check = study._release_twin(sc, s, {"capsule.mass_kg": sc.capsule_mass * ratio})
    assert check.links == 0 and check.release_speed == pytest.approx(s["release_speed_m_s"])
    assert simulate(check).summary["peak_surface_temperature_K"] == pytest.approx(
        s["peak_surface_temperature_K"], abs=1.0)  # K: the root finder's tolerance in mass maps to < 1 K
