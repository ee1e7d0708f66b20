"""Tether fibres: density, strength, stiffness, thermal properties and strength at temperature (SI).

Sources, and the reasons behind every value no source gives, are in docs/materials.md. Where no source
gives a number the choice leans to the safe side: a hotter or weaker tether.
"""

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Material:
    """One fibre. strength_retention: ((temperature K, fraction of tensile_strength), ...), piecewise
    linear in temperature, held at its first value below its first point and at its last value above.
    oxidation_onset_K: above it a carbon fibre burns in the air's oxygen (``tether_heating``); inf: it does not."""

    name: str
    density_kg_m3: float
    tensile_strength_Pa: float
    youngs_modulus_Pa: float
    specific_heat_J_kgK: float
    emissivity: float
    max_temperature_K: float
    strength_retention: tuple[tuple[float, float], ...]
    oxidation_onset_K: float = math.inf

    def strength_fraction(self, temperature):
        """Fraction of the room-temperature strength held at temperature(s) (K)."""
        t, f = np.array(self.strength_retention).T
        return np.interp(temperature, t, f)


MATERIALS = {
    # Toyobo, "PBO fiber ZYLON Technical Information" (2005), sec. 1, grade HM throughout: density 1.56 g/cm³ (the
    # paper's Table 2 value; AS is 1.54), strength 5.8 GPa (AS and HM), modulus 270 GPa (1720 cN/dtex; AS: 180 GPa);
    # decomposition in air 650 °C. Specific heat, emissivity and the retention curve are chosen (docs/materials.md).
    "zylon": Material(
        "zylon",
        1560.0,
        5.8e9,
        270e9,
        1000.0,
        0.8,
        923.0,
        ((294.0, 1.0), (373.0, 0.9), (473.0, 0.75), (573.0, 0.6), (673.0, 0.45), (773.0, 0.3), (923.0, 0.0)),
    ),
    # DuPont, "Kevlar Aramid Fiber Technical Guide", Table II-1 (Kevlar 49 yarn: 1.44 g/cm³, 3.0 GPa, 112 GPa,
    # specific heat 1.42 J/g K) and p. 12 (decomposes at 427-482 °C; the lower end). Emissivity and the
    # retention curve are chosen.
    "kevlar": Material(
        "kevlar",
        1440.0,
        3.0e9,
        112e9,
        1420.0,
        0.8,
        700.0,
        ((294.0, 1.0), (373.0, 0.88), (473.0, 0.72), (573.0, 0.5), (673.0, 0.25), (700.0, 0.0)),
    ),
    # DSM Dyneema fact sheet CIS YA100 (2010): SK75/SK78 3.3-3.9 GPa and 109-132 GPa (the lower ends), 0.97 g/cm³;
    # melting 144-152 °C (the lower end). Specific heat, emissivity (polyethylene is partly transparent in the
    # infrared) and the retention curve are chosen.
    "dyneema": Material(
        "dyneema",
        970.0,
        3.3e9,
        109e9,
        1600.0,
        0.5,
        417.0,
        ((294.0, 1.0), (343.0, 0.8), (373.0, 0.55), (393.0, 0.35), (413.0, 0.1), (417.0, 0.0)),
    ),
    # High-temperature fibres (docs/materials.md, "High-temperature fibres"). [B]: A. R. Bunsell (ed.), Handbook of
    # Properties of Textile and Technical Fibres, 2nd ed. (Woodhead, 2018), Table 1.4; [R]: Toray T700S data sheet.
    # Nextel 610 (alumina): [B] 3.75 g/cm³, 1.9 GPa, 370 GPa; the rest chosen.
    "nextel610": Material(
        "nextel610",
        3750.0,
        1.9e9,
        370e9,
        775.0,
        0.4,
        1373.0,
        ((294.0, 1.0), (1073.0, 0.9), (1173.0, 0.75), (1273.0, 0.5), (1373.0, 0.0)),
    ),
    # Nextel 720 (alumina-mullite): [B] 3.4 g/cm³, 2.1 GPa, 260 GPa; the rest chosen.
    "nextel720": Material(
        "nextel720",
        3400.0,
        2.1e9,
        260e9,
        775.0,
        0.4,
        1473.0,
        ((294.0, 1.0), (1173.0, 0.9), (1273.0, 0.8), (1373.0, 0.6), (1473.0, 0.0)),
    ),
    # Tyranno SA (near-stoichiometric SiC): [B] 3.0 g/cm³, 2.9 GPa, 375 GPa; the rest chosen.
    "sic": Material(
        "sic",
        3000.0,
        2.9e9,
        375e9,
        670.0,
        0.8,
        1673.0,
        ((294.0, 1.0), (1273.0, 0.85), (1473.0, 0.7), (1573.0, 0.5), (1673.0, 0.0)),
    ),
    # Carbon fibre T700S: [R] 1.80 g/cm³, 4.9 GPa, 230 GPa. Specific heat: Toray T300 data sheet, 0.19 cal/g °C. The
    # limit and retention without oxygen are chosen. In air it burns from 773 K (the oxidation onset, chosen) at the
    # oxygen-flux limit ("carbon"); "carbon_no_oxidation" is the same fibre where nothing burns, an upper bound.
    "carbon": Material(
        "carbon",
        1800.0,
        4.9e9,
        230e9,
        795.0,
        0.8,
        2273.0,
        ((294.0, 1.0), (1773.0, 0.9), (2073.0, 0.7), (2273.0, 0.0)),
        773.0,
    ),
    "carbon_no_oxidation": Material(
        "carbon_no_oxidation",
        1800.0,
        4.9e9,
        230e9,
        795.0,
        0.8,
        2273.0,
        ((294.0, 1.0), (1773.0, 0.9), (2073.0, 0.7), (2273.0, 0.0)),
    ),
}
"""The fibres a scenario's ``[tether] material`` names; "custom" takes every value from the file."""
