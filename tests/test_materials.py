"""The fibres in physics/materials.py are the ones docs/materials.md documents, value for value."""

import re
from pathlib import Path

import pytest

from tether_viz.physics.materials import MATERIALS

DOC = (Path(__file__).resolve().parents[1] / "docs" / "materials.md").read_text(encoding="utf-8")


def _high_temperature_rows() -> dict:
    """The "High-temperature fibres" table: material -> its six numbers (SI)."""
    rows = {}
    for line in DOC.split("## High-temperature fibres", 1)[1].splitlines():
        m = re.match(r"\| `([a-z0-9_]+)`[^|]*\|(.*)\|\s*$", line)
        if m:
            numbers = [float(re.match(r"\s*([\d.]+)", cell).group(1)) for cell in m.group(2).split("|")]
            rows[m.group(1)] = numbers
    return rows


@pytest.mark.parametrize("name", ["nextel610", "nextel720", "sic", "carbon", "carbon_no_oxidation"])
def test_the_high_temperature_fibres_are_the_documented_ones(name):
    density, strength_gpa, modulus_gpa, heat, emissivity, limit = _high_temperature_rows()[name]
    m = MATERIALS[name]
    assert (m.density_kg_m3, m.tensile_strength_Pa, m.youngs_modulus_Pa) == (
        density,
        strength_gpa * 1e9,
        modulus_gpa * 1e9,
    )
    assert (m.specific_heat_J_kgK, m.emissivity, m.max_temperature_K) == (heat, emissivity, limit)


@pytest.mark.parametrize("name", sorted(MATERIALS))
def test_retention_falls_from_one_to_zero_at_the_limit(name):
    m = MATERIALS[name]
    t, f = zip(*m.strength_retention, strict=True)
    assert f[0] == 1.0 and f[-1] == 0.0 and t[-1] == m.max_temperature_K
    assert all(a < b for a, b in zip(t, t[1:])) and all(a >= b for a, b in zip(f, f[1:]))


def test_a_line_that_starts_at_its_limit_is_refused_naming_the_key():
    """A tether whose initial temperature is at or past its fibre's limit would start destroyed: exit 2's message."""
    from tether_viz.scenario.case import ScenarioError, from_dict

    base = {"length_km": 20.0, "diameter_mm": 1.0, "material": "zylon"}
    from_dict({"tether": {**base, "initial_temperature_K": 922.0}})
    with pytest.raises(ScenarioError) as info:
        from_dict({"tether": {**base, "initial_temperature_K": 923.0}})
    assert info.value.key == "tether.initial_temperature_K" and "923 K" in str(info.value)
