"""Aerodynamic heating of a thin tether and its temperature, per unit length of line (SI).

A point of the tether is a cylinder of diameter d in a wind of speed V at angle ψ to its axis.

* Free-molecular flow: Schaaf & Chambré's net energy flux to a surface element (Schaaf & Chambré,
  "Flow of rarefied gases", Princeton 1961, sec. H; Bird, "Molecular Gas Dynamics and the Direct Simulation
  of Gas Flows", 1994, sec. 7.4), with accommodation α, integrated in closed form over the circumference.
  With speed ratio s = V / √(2 R T), a = s sin ψ, x = a² / 2:

      q' = α d ρ (R T)^{3/2} √(π/2) e^{-x} { K [I₀(x) + a² (I₀(x) + I₁(x))] − ½ I₀(x) },
      K = s² + γ/(γ−1) − (γ+1)/(2(γ−1)) T_w / T,

  whose hypersonic limit (s ≫ 1) is q' = ½ α ρ V³ d sin ψ: every molecule in the swept area gives up
  its kinetic energy. q' is linear in the wall temperature T_w: q' = q_a − q_b T_w.
* Continuum flow: the stagnation line of a cylinder, Sutton–Graves' constant divided by √2 (a 2-D
  stagnation line against an axisymmetric one, Mangler's factor), swept by cos^{3/2} of the sweep angle,
  i.e. sin^{3/2} ψ (the usual swept-cylinder scaling), and averaged over the circumference with Lees'
  laminar distribution q/q_s ≈ cos^{3/2} φ on the windward half: q'_c = 0.2782 π d K_SG/√2 √(2ρ/d) V³ sin^{3/2} ψ.
* Between them the bridging function Φ(Kn) of the drag (Appendix A), with the tether's diameter as the
  Knudsen length: q' = (1 − Φ) q'_c + Φ q'_fm. The continuum correlation grows as √ρ against the
  free-molecular ρ, so in thin air it exceeds the free-molecular input, the energy the incoming molecules
  carry and the most any flow can deliver: q'_c is capped at q'_fm at T_w = T (the cap acts above about
  65 km for a 1 mm line at orbital speed). Without it, the erf tail of Φ (Φ = 0.98 at Kn = 140, 100 km)
  would add 2 % of a continuum value 13 times the free-molecular one. The cap is continuous and takes the
  free-molecular input at the gas temperature, not the wall's, so q' stays linear in T_w.
* Out: radiation ε σ π d (T⁴ − T_env⁴) to an environment at the line's temperature on orbit (the sun and
  the Earth kept it there; without that term a line with no heating would cool towards 0 K).
* Stored: ρ c A per unit length. Conduction along the line is neglected (docs/modelling.md).
* Oxidation (a carbon fibre, ``Material.oxidation_onset_K`` finite): the air brings oxygen atoms, free or
  bound in O2, at χ per kilogram of air (the atmosphere's table), and the fibre loses one atom of carbon to
  CO for each one that reacts. The air's mass flux to the surface per unit length is, in free-molecular flow,
  the kinetic-theory flux integrated over the circumference (with a = s sin ψ, x = a² / 2)

      ṁ'_fm = ρ d √(2 R T) (√π / 2) e^{-x} [(1 + a²) I₀(x) + a² I₁(x)]  (→ ρ V d sin ψ for s ≫ 1),

  and in continuum flow the heating's by the Reynolds analogy, ṁ'_c = q'_c / (V² / 2) (Lewis number 1,
  the wall's enthalpy neglected against the flow's), capped at ṁ'_fm and bridged by Φ as the heating is. Of
  the atoms that arrive the share γ(T_w) reacts: 0 below the onset, rising linearly to 1 over
  ``OXIDATION_RAMP_K`` (the flux-limited rate, an upper bound: docs/materials.md). The diameter then falls at
  ḋ = −2 γ χ ṁ' / (π d n_f), n_f the fibre's atoms per m³, and each reacting atom gives the fibre the heat
  of C + ½ O2 → CO.
"""

import math

import numpy as np
from scipy.special import i0e, i1e

from tether_viz.constants import STEFAN_BOLTZMANN_W_M2K4, SUTTON_GRAVES_K
from tether_viz.physics.aero import bridging

GAMMA_AIR = 1.4
"""Ratio of specific heats of the incoming air (diatomic N2/O2; above ~120 km atomic O raises it, where the
heating is small)."""
LEES_MEAN = 0.5 * math.sqrt(math.pi) * math.gamma(1.25) / math.gamma(1.75) / math.pi
"""Circumferential mean of Lees' cos^{3/2} φ distribution on the windward half of a cylinder (0.2782)."""
OXIDATION_RAMP_K = 100.0
"""Rise of the reacting share of the oxygen arriving from 0 at the fibre's oxidation onset to 1 (K; chosen:
docs/materials.md)."""
AVOGADRO_PER_MOL = 6.02214076e23
"""Avogadro constant (1/mol), exact in the SI since 2019."""
CARBON_MOLAR_MASS_KG_MOL = 12.011e-3
"""Standard atomic weight of carbon (kg/mol), IUPAC."""
CO_FORMATION_HEAT_J_MOL = 110.53e3
"""Heat released by C + ½ O2 → CO at 298 K (J/mol): −Δ_f H°(CO, g), NIST-JANAF Thermochemical Tables (1998)."""
CYLINDER_K = SUTTON_GRAVES_K / math.sqrt(2.0)
"""Stagnation-line heating constant of a cylinder (kg^½/m): Sutton–Graves' over √2 (Mangler factor)."""


def free_molecular(density, gas_rt, gas_temperature, speed, sin_psi, diameter, wall_temperature, accommodation=1.0):
    """Free-molecular heat input per unit length (W/m) to a cylinder; see the module docstring.

    gas_rt: R T = p / ρ of the gas (m²/s²); gas_temperature T (K); speed V (m/s) of the wind; sin_psi: the
    sine of its angle to the axis; wall_temperature T_w (K).
    """
    density = np.asarray(density, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = np.where(density > 0, np.asarray(speed) ** 2 / (2.0 * np.asarray(gas_rt)), 0.0)
        a2 = s2 * np.asarray(sin_psi) ** 2
        x = 0.5 * a2
        g = GAMMA_AIR
        k = s2 + g / (g - 1.0) - (g + 1.0) / (2.0 * (g - 1.0)) * np.asarray(wall_temperature) / gas_temperature
        i0, i1 = i0e(x), i1e(x)
        bracket = k * (i0 + a2 * (i0 + i1)) - 0.5 * i0
        out = accommodation * diameter * density * np.asarray(gas_rt) ** 1.5 * math.sqrt(math.pi / 2.0) * bracket
    return np.where(density > 0, out, 0.0)


def continuum(density, speed, sin_psi, diameter):
    """Continuum (cold-wall) heat input per unit length (W/m) to a cylinder; see the module docstring."""
    return (
        LEES_MEAN
        * math.pi
        * diameter
        * CYLINDER_K
        * np.sqrt(2.0 * np.asarray(density) / diameter)
        * np.asarray(speed) ** 3
        * np.abs(sin_psi) ** 1.5
    )


def heat_input(
    density, mean_free_path, gas_rt, gas_temperature, speed, sin_psi, diameter, wall_temperature, accommodation=1.0
):
    """Heat input per unit length (W/m), bridged between continuum and free-molecular flow by Kn = L / d."""
    phi = bridging(np.asarray(mean_free_path) / diameter)
    fm = free_molecular(density, gas_rt, gas_temperature, speed, sin_psi, diameter, wall_temperature, accommodation)
    cap = free_molecular(density, gas_rt, gas_temperature, speed, sin_psi, diameter, gas_temperature, accommodation)
    cont = np.minimum(continuum(density, speed, sin_psi, diameter), cap)
    return (1.0 - phi) * cont + phi * fm


def radiated(temperature, environment_temperature, diameter, emissivity):
    """Radiated power per unit length (W/m): ε σ π d (T⁴ − T_env⁴)."""
    return (
        emissivity
        * STEFAN_BOLTZMANN_W_M2K4
        * math.pi
        * diameter
        * (np.asarray(temperature) ** 4 - environment_temperature**4)
    )


def reacting_share(temperature, onset):
    """Share γ of the oxygen atoms arriving that burn the fibre at temperature(s) (K); see the module docstring."""
    return np.clip((np.asarray(temperature) - onset) / OXIDATION_RAMP_K, 0.0, 1.0)


def air_flux(density, mean_free_path, gas_rt, speed, sin_psi, diameter):
    """Mass of air reaching the surface per unit length and time (kg/(m s)), bridged between continuum and
    free-molecular flow by Kn = L / d; see the module docstring."""
    density = np.asarray(density, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        a2 = np.where(density > 0, np.asarray(speed) ** 2 / (2.0 * np.asarray(gas_rt)), 0.0) * np.asarray(sin_psi) ** 2
        x = 0.5 * a2
        i0, i1 = i0e(x), i1e(x)
        fm = density * diameter * np.sqrt(2.0 * np.asarray(gas_rt)) * 0.5 * math.sqrt(math.pi) * (i0 + a2 * (i0 + i1))
        cont = continuum(density, speed, sin_psi, diameter) / (0.5 * np.asarray(speed) ** 2)
        phi = bridging(np.asarray(mean_free_path) / diameter)
        out = (1.0 - phi) * np.minimum(cont, fm) + phi * fm
    return np.where(density > 0, out, 0.0)


def recession_rate(oxygen_per_kg, air_flux_kg_ms, share, diameter, fibre_atoms):
    """Rate (m/s) at which the diameter falls: ḋ = 2 γ χ ṁ' / (π d n_f), χ the oxygen atoms per kilogram of air,
    ṁ' the air's mass flux to the surface (kg/(m s)), γ the share that reacts, n_f the fibre's atoms per m³."""
    return 2.0 * share * oxygen_per_kg * air_flux_kg_ms / (math.pi * diameter * fibre_atoms)
