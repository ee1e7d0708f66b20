"""A carbon line burning in the air's oxygen: the oxygen the atmosphere holds, the air's flux to a cylinder, the
recession rate and its march, and a run, against published tables, kinetic theory and hand calculations."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import erf

from tether_viz.physics import atmosphere
from tether_viz.physics.aero import bridging
from tether_viz.physics import rigid_chain_compiled as rcc
from tether_viz.physics import tether_heating as th
from tether_viz.physics import tether_heating_compiled as tc
from tether_viz.physics.atmosphere import GAS_FACTOR, atmosphere_model, gas_rt, us1976
from tether_viz.physics.materials import MATERIALS
from tether_viz.run.simulation import _burnt, reentry_chain, reentry_model, simulate
from tether_viz.run.tether_state import TetherState
from tether_viz.scenario.case import from_dict

CARBON = MATERIALS["carbon"]
FIBRE_ATOMS = CARBON.density_kg_m3 * th.AVOGADRO_PER_MOL / th.CARBON_MOLAR_MASS_KG_MOL


@pytest.mark.parametrize(
    "altitude_km, n_o, n_o2, rho",
    [  # COESA 1976 (NOAA-S/T 76-1562) Table VIII number densities (1/m³) and Table I densities (kg/m³)
        (86.0, 8.6e16, 3.031e19, 6.958e-6),
        (100.0, 4.298e17, 2.151e18, 5.604e-7),
        (150.0, 1.780e16, 2.750e15, 2.076e-9),
    ],
)
def test_oxygen_per_kilogram_of_air_is_the_standard_atmosphere_s(altitude_km, n_o, n_o2, rho):
    assert atmosphere.oxygen_atoms_per_kg(altitude_km * 1e3) == pytest.approx((n_o + 2 * n_o2) / rho, rel=5e-4)


def test_below_86_km_the_air_is_well_mixed():
    """Table 3: O2 is 20.9476 % of the molecules of air of molecular weight 28.9644 kg/kmol, at every height (with
    the report's Avogadro constant, 6.022169e26 /kmol, Table 2)."""
    expected = 2 * 0.209476 * 6.022169e26 / 28.9644
    np.testing.assert_allclose(atmosphere.oxygen_atoms_per_kg([0.0, 30e3, 60e3, 79e3]), expected, rtol=1e-6)


def _kinetic_flux(rho, rt, speed, sin_psi, d):
    """Mass flux (kg/(m s)) of a drifting Maxwellian onto a cylinder, integrated around it numerically."""
    c_m = math.sqrt(2 * rt)
    a = speed * sin_psi / c_m

    def per_area(phi):  # the one-sided flux through a surface element facing the cross-flow at angle phi
        sn = a * math.cos(phi)
        return rho * c_m / (2 * math.sqrt(math.pi)) * (math.exp(-sn * sn) + math.sqrt(math.pi) * sn * (1 + erf(sn)))

    return 0.5 * d * quad(per_area, 0.0, 2 * math.pi, limit=200)[0]


@pytest.mark.parametrize("speed, sin_psi", [(7500.0, 1.0), (7500.0, 0.3), (2000.0, 0.05), (300.0, 1.0)])
def test_free_molecular_air_flux_is_kinetic_theory_s(speed, sin_psi):
    rho, t_gas, mfp = us1976(160e3)  # Kn = L / d ≈ 30,000: free-molecular
    rt = float(gas_rt(rho, t_gas, mfp))
    d = 1e-3
    got = float(th.air_flux(rho, mfp, rt, speed, sin_psi, d))
    assert got == pytest.approx(_kinetic_flux(rho, rt, speed, sin_psi, d), rel=1e-6)


def test_hypersonic_air_flux_is_the_swept_air():
    """a = s sin ψ ≫ 1: the air in the swept area ρ V d sin ψ arrives, and thermal motion adds 1 / (4 a²) (the
    large-x expansions e^{-x} I₀,₁(x) ≈ (1 + 1/(8x), 1 − 3/(8x)) / √(2πx) in the kinetic-theory flux)."""
    rho, t_gas, mfp = us1976(140e3)
    rt = float(gas_rt(rho, t_gas, mfp))
    speed, sin_psi, d = 7500.0, 0.8, 2e-3
    a2 = speed**2 * sin_psi**2 / (2 * rt)
    ratio = float(th.air_flux(rho, mfp, rt, speed, sin_psi, d)) / (rho * speed * sin_psi * d)
    assert a2 > 50 and ratio - 1 == pytest.approx(1 / (4 * a2), rel=0.02)


def test_continuum_air_flux_is_the_heating_over_half_v_squared():
    """Reynolds' analogy in dense air: the cold-wall heating over V² / 2, bridged to the kinetic-theory flux by
    the heating's Φ(Kn) (whose erf tail is still 4e-4 at 20 km for 20 mm, and the free-molecular flux 130 times
    the continuum one there)."""
    rho, t_gas, mfp = us1976(20e3)
    rt = float(gas_rt(rho, t_gas, mfp))
    d, v = 20e-3, 3000.0
    phi = float(bridging(mfp / d))
    continuum = float(th.continuum(rho, v, 1.0, d)) / (0.5 * v * v)
    expected = (1 - phi) * continuum + phi * _kinetic_flux(rho, rt, v, 1.0, d)
    assert float(th.air_flux(rho, mfp, rt, v, 1.0, d)) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("altitude_km", [40.0, 70.0, 85.0, 95.0, 110.0, 150.0])
@pytest.mark.parametrize("speed, sin_psi, d", [(7400.0, 1.0, 1e-3), (6000.0, 0.2, 8e-3), (500.0, 0.9, 20e-3)])
def test_compiled_air_flux_equals_the_formulas(altitude_km, speed, sin_psi, d):
    rho, t_gas, mfp = us1976(altitude_km * 1e3)
    rt = float(gas_rt(rho, t_gas, mfp))
    lees_k = th.LEES_MEAN * math.pi * d * th.CYLINDER_K * math.sqrt(2.0 / d)
    got = tc.point_air_flux(float(rho), float(mfp), rt, speed, sin_psi, d, lees_k)
    assert got == pytest.approx(float(th.air_flux(rho, mfp, rt, speed, sin_psi, d)), rel=2e-6)  # A&S I₀, I₁


def test_reacting_share_ramps_from_the_onset():
    onset = CARBON.oxidation_onset_K
    temps = np.array([300.0, onset, onset + 25.0, onset + 100.0, 2000.0])
    np.testing.assert_allclose(th.reacting_share(temps, onset), [0.0, 0.0, 0.25, 1.0, 1.0])
    assert [tc.reacting_share(t, onset) for t in temps] == list(th.reacting_share(temps, onset))


def _march_carbon(altitude, speed, d, temp0, duration, dt, material=CARBON):
    """March one carbon link held still in a steady transverse wind; returns times and the march's outputs."""
    scenario = from_dict({"tether": {"length_km": 1.0, "diameter_mm": d * 1e3, "links": 1}})
    chain = reentry_chain(scenario, atmosphere_model("us1976"))
    r = scenario.earth_radius + altitude
    y = np.array([r, 0.0, math.pi, 0.0, speed / r + chain.rotation, 0.0])  # the link straight down, moving along-track
    times = np.arange(0.0, duration + dt / 2, dt)
    area = math.pi * d * d / 4
    tprm = tc.TetherScalars(
        emissivity=material.emissivity,
        environment=294.0,
        accommodation=1.0,
        gamma=th.GAMMA_AIR,
        gas_factor=GAS_FACTOR,
        strength=material.tensile_strength_Pa,
        max_temperature=material.max_temperature_K,
        oxidation_onset=material.oxidation_onset_K,
        fibre_atoms=FIBRE_ATOMS,
        reaction_heat=th.CO_FORMATION_HEAT_J_MOL / th.AVOGADRO_PER_MOL,
    )
    links = dict(
        heat_capacity=material.density_kg_m3 * material.specific_heat_J_kgK * area,
        diameter=d,
        lees_k=th.LEES_MEAN * math.pi * d * th.CYLINDER_K * math.sqrt(2.0 / d),
        area=area,
    )
    ret_t, ret_f = np.array(material.strength_retention, float).T.copy()
    out = tc.march(
        rcc.line_geometry,
        1,
        np.repeat(y[:, None], times.size, axis=1),
        times,
        np.array([temp0]),
        np.zeros(1),
        np.zeros(1),
        np.zeros(1),
        np.empty(0),
        tprm,
        np.array([[links[k]] for k in tc.LINK_ROWS]),
        ret_t,
        ret_f,
        *chain.kernel,
    )
    return times, out, scenario


def test_a_hot_line_recedes_at_the_oxygen_flux_limit():
    """At 95 km (free-molecular) a 1 mm line above its onset loses diameter at ḋ = 2 χ ṁ' / (π d n_f): one
    carbon atom for each oxygen atom of the air it meets, ṁ' by kinetic theory, χ from Table VIII at 95 km."""
    altitude, speed, d = 95e3, 7400.0, 1e-3
    times, out, scenario = _march_carbon(altitude, speed, d, 1400.0, 4.0, 0.01)
    temp, recession = out[0][:, 0], out[-1][:, 0]
    assert temp.min() > CARBON.oxidation_onset_K + th.OXIDATION_RAMP_K  # every oxygen atom reacts
    point = altitude - 500.0  # the link's one drag point, half-way down it, co-rotating: the wind falls with radius
    r = scenario.earth_radius + altitude
    rho, t_gas, mfp = us1976(point)
    chi = atmosphere.oxygen_atoms_per_kg(point)
    flux = _kinetic_flux(rho, float(gas_rt(rho, t_gas, mfp)), speed * (r - 500.0) / r, 1.0, d)
    lost = recession[-1] - recession[0]
    expected = 2 * chi * flux / (math.pi * d * FIBRE_ATOMS) * times[-1]  # ṁ' ∝ d: the rate does not change as it burns
    assert lost == pytest.approx(expected, rel=1e-4)
    assert 1e-7 < lost < 1e-5  # micrometres per second, as the estimate (~5 µm/s at 85 km, less higher up)


def test_a_line_below_its_onset_does_not_burn():
    """Below the onset nothing reacts: the carbon line marches exactly as the same fibre that cannot burn."""
    args = (120e3, 7400.0, 1e-3, 294.0, 3.0, 0.05)
    _, burning, _ = _march_carbon(*args)
    _, inert, _ = _march_carbon(*args, material=MATERIALS["carbon_no_oxidation"])
    assert burning[0].max() < CARBON.oxidation_onset_K
    assert not burning[-1].any()
    for a, b in zip(burning[:8], inert[:8]):
        np.testing.assert_array_equal(a, b)


def test_the_strength_left_is_the_section_left():
    """A link whose thinnest point has lost a fraction f of its diameter holds (1 − f)² of its load."""
    d = 1e-3
    times, out, _ = _march_carbon(85e3, 7400.0, d, 1500.0, 2.0, 0.01)
    _, inert, _ = _march_carbon(85e3, 7400.0, d, 1500.0, 2.0, 0.01, material=MATERIALS["carbon_no_oxidation"])
    left = 1.0 - out[-1][-1, 0] / d
    use, use_inert = out[6][-1, 0], inert[6][-1, 0]
    temp, temp_inert = out[0][-1, 0], inert[0][-1, 0]
    frac = CARBON.strength_fraction(temp) / CARBON.strength_fraction(temp_inert)
    assert 0.0 < 1.0 - left < 0.1 and use_inert > 0.0
    assert use == pytest.approx(use_inert / (left * left * frac), rel=1e-9)


def test_a_file_that_overrides_a_carbon_value_keeps_its_oxidation():
    s = from_dict(
        {"tether": {"length_km": 20.0, "diameter_mm": 1.0, "material": "carbon", "tensile_strength_Pa": 3.0e9}}
    )
    assert s.material.tensile_strength_Pa == 3.0e9
    assert s.material.oxidation_onset_K == CARBON.oxidation_onset_K
    inert = from_dict({"tether": {"length_km": 20.0, "diameter_mm": 1.0, "material": "carbon_no_oxidation"}})
    assert inert.material.oxidation_onset_K == math.inf


def test_a_carbon_line_burns_no_faster_than_the_capsules_own_air_allows():
    """The paper's 20 km / 1 mm case in carbon: the line burns (a line that cannot burn does not), and by its first
    break no point has lost more diameter than the free-molecular flux limit along the capsule's own path gives,
    ∫ 2 χ ρ V / (π n_f) dt, the line's points flying higher, in thinner air, at about the capsule's speed."""
    base = {"length_km": 20.0, "diameter_mm": 1.0, "links": 4, "failure": "break"}
    burnt = simulate(from_dict({"tether": {**base, "material": "carbon"}}))
    inert = simulate(from_dict({"tether": {**base, "material": "carbon_no_oxidation"}})).summary
    assert inert["peak_tether_recession_mm"] == 0.0
    series, lost_mm = burnt.series, burnt.summary["peak_tether_recession_mm"]
    on = series["t"] <= burnt.summary["tether_first_break_time_s"]
    chi = atmosphere.oxygen_atoms_per_kg(series["altitude"][on])
    rate = 2 * chi * series["density"][on] * series["relative_speed"][on] / (math.pi * FIBRE_ATOMS)
    assert 0.0 < lost_mm < 1e3 * np.trapezoid(rate, series["t"][on])


@pytest.mark.parametrize("model", ["rigid", "elastic"])
def test_the_motion_follows_the_burnt_line(model):
    """Every BURN_REFRESH_S the chain is remade from the diameter burnt away: each link's drag diameter is its points'
    mean diameter, its mass and EA its points' mean section (by hand here for a link that lost 0.1 and 0.3 of its
    diameter at its two points, the others nothing)."""
    doc = {"tether": {"length_km": 20.0, "diameter_mm": 2.0, "links": 3, "drag_points_per_link": 2}}
    scenario = from_dict({**doc, "tether": {**doc["tether"], "material": "carbon", "model": model}})
    m0 = reentry_model(scenario, reentry_chain(scenario, atmosphere_model("us1976")))
    state = TetherState(scenario, 3)
    assert _burnt(m0, state) is m0  # nothing burnt: the same model
    d = 2e-3
    state.recession[2:4] = [0.1 * d, 0.3 * d]  # link 2's two points
    chain = _burnt(m0, state).chain
    sections = np.array([1.0, (0.9**2 + 0.7**2) / 2, 1.0])
    np.testing.assert_allclose(chain.masses, [scenario.capsule_mass, *(scenario.link_masses * sections)], rtol=1e-15)
    np.testing.assert_allclose(chain.kernel.links[0][:3], [d, 0.8 * d, d], rtol=1e-15)  # the drag diameters
    if model == "elastic":
        np.testing.assert_allclose(chain.link_stiffness, scenario.link_stiffness * sections, rtol=1e-15)
