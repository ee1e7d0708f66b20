"""A tapered line ([tether] capsule_end_diameter_mm): its mass, sections, stiffness and breaking load against hand
calculations, the per-link values the kernels get, and a uniform line unchanged by naming its own diameter."""

import math

import numpy as np
import pytest

from tether_viz.physics.atmosphere import atmosphere_model
from tether_viz.physics.rigid_chain import LINK_ROWS
from tether_viz.run.simulation import reentry_chain, reentry_model, simulate
from tether_viz.scenario.case import ScenarioError, from_dict

ZYLON_RHO, ZYLON_SIGMA, ZYLON_E = 1560.0, 5.8e9, 270e9  # docs/materials.md
BASE = {"name": "taper", "tether": {"length_km": 20.0, "diameter_mm": 2.0, "links": 4}}


def _taper(capsule_end_mm=1.0, **tether):
    return from_dict({**BASE, "tether": {**BASE["tether"], "capsule_end_diameter_mm": capsule_end_mm, **tether}})


def test_the_tapered_line_by_hand():
    """2 mm at the station, 1 mm at the capsule, 20 km of Zylon in 4 links of 5 km: the diameters at the nodes are
    1, 1.25, 1.5, 1.75, 2 mm; link k's mass ρ (π/4) ℓ (a² + a b + b²)/3, its strength section π a²/4 at its thin end
    a, its stiffness E (π/4) a b."""
    s = _taper()
    ends = np.array([1.0, 1.25, 1.5, 1.75, 2.0]) * 1e-3
    a, b = ends[:-1], ends[1:]
    np.testing.assert_allclose(s.link_diameters, [1.125e-3, 1.375e-3, 1.625e-3, 1.875e-3], rtol=1e-14)
    masses = ZYLON_RHO * math.pi / 4 * 5e3 * (a * a + a * b + b * b) / 3
    np.testing.assert_allclose(s.link_masses, masses, rtol=1e-14)
    # the whole line: ρ (π/4) L (1 + 2 + 4) mm² / 3 = 1560 × 0.7853982 × 20 000 × 2.3333e-6 = 57.177 kg
    assert s.tether_mass == pytest.approx(57.177, abs=1e-3)
    assert s.tether_mass == pytest.approx(masses.sum(), rel=1e-14)
    np.testing.assert_allclose(s.link_areas, math.pi * a * a / 4, rtol=1e-14)
    np.testing.assert_allclose(s.link_stiffness, ZYLON_E * math.pi / 4 * a * b, rtol=1e-14)
    # a taper the other way: thick at the capsule, thin at the station; the thin end is then the outer one
    wide = _taper(3.0)
    assert wide.link_areas[0] == pytest.approx(math.pi / 4 * (2.75e-3) ** 2, rel=1e-14)


def test_the_kernels_get_each_links_values():
    s = _taper()
    chain = reentry_chain(s, atmosphere_model("us1976"))
    np.testing.assert_array_equal(chain.masses[1:], s.link_masses)
    np.testing.assert_array_equal(chain.kernel.links[0], s.link_diameters)
    elastic = reentry_model(_taper(model="elastic"), chain).chain
    np.testing.assert_array_equal(elastic.kernel.links[LINK_ROWS.index("stiffness")], s.link_stiffness)
    np.testing.assert_array_equal(elastic.kernel.links[0], s.link_diameters)


def test_a_uniform_line_is_unchanged_by_naming_its_own_end():
    plain = from_dict({**BASE, "run": {"end_altitude_km": 120.0}})
    named = from_dict(
        {**BASE, "tether": {**BASE["tether"], "capsule_end_diameter_mm": 2.0}, "run": {"end_altitude_km": 120.0}}
    )
    assert not named.tapered and named.tether_mass == plain.tether_mass
    assert simulate(named).summary.to_json() == simulate(plain).summary.to_json()


@pytest.fixture(scope="module")
def tapered_run():
    return simulate(_taper(failure="break")).summary


def test_the_breaking_load_is_the_thin_ends(tapered_run):
    """The summary's cold safety factor is σ A / peak load with A the thinnest section, π (1 mm)²/4: σ A =
    5.8e9 × 7.854e-7 = 4555 N, by hand."""
    s = tapered_run
    assert s["tether_mass_kg"] == pytest.approx(57.177, abs=1e-3)
    assert s["min_tether_safety_factor"] * s["peak_tether_load_N"] == pytest.approx(4555.3, abs=0.1)
    assert s["peak_tether_stress_Pa"] == pytest.approx(s["peak_tether_load_N"] / (math.pi * 1e-6 / 4), rel=1e-12)


def test_a_slight_taper_is_the_uniform_line():
    """A taper of 1e-4 of the diameter (2 mm at the station, 1.9998 mm at the capsule) changes the peak heat flux
    by 0.06 % (measured; the 4-link line is not chaotic, its round-off spread is 2e-6): the tapered path is
    continuous with the uniform one. (A strong taper need not lie between its ends' uniform lines: 1 -> 2 mm gives
    1.370 MW/m², more than either, its heavy outer end pulling on a thin inner one.)"""
    uniform = simulate(from_dict(BASE)).summary["peak_heat_flux_W_m2"]
    slight = simulate(_taper(1.9998)).summary["peak_heat_flux_W_m2"]
    assert slight == pytest.approx(uniform, rel=2e-3) and slight != uniform


def test_a_taper_without_links_is_refused_naming_the_key():
    """The bare capsule (links = 0) has no line to taper: exit 2's message, not a division by zero later."""
    with pytest.raises(ScenarioError) as info:
        from_dict({"tether": {"length_km": 20.0, "diameter_mm": 1.0, "links": 0, "capsule_end_diameter_mm": 2.0}})
    assert info.value.key == "tether.capsule_end_diameter_mm" and "links is 0" in str(info.value)
