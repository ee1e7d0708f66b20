"""Tether heating, temperature, loads and breaking, against analytic results and the equations of motion."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import erf, i0e, i1e

import tether_viz
from tether_viz.physics import rigid_chain as ch
from tether_viz.physics import rigid_chain_compiled as rcc
from tether_viz.physics import tether_heating_compiled as tc
from tether_viz.physics import tether_heating as th
from tether_viz.physics.atmosphere import gas_rt, us1976
from tether_viz.scenario.case import ScenarioError, from_dict
from tether_viz.run.simulation import reentry_chain
from tether_viz.physics.atmosphere import atmosphere_model
from tether_viz.run import tether_state

SIGMA = 5.670374419e-8  # W/m² K⁴, CODATA 2018
GAMMA = 1.4


def flat_element_flux(rho, rt, t_gas, speed, sin_theta, t_wall):
    """Schaaf & Chambré's net free-molecular energy flux (W/m²) to a flat element, full accommodation;
    sin_theta: the sine of the angle between the wind and the element's surface (normal component)."""
    s = speed / math.sqrt(2.0 * rt)
    sn = s * sin_theta
    k = s * s + GAMMA / (GAMMA - 1) - (GAMMA + 1) / (2 * (GAMMA - 1)) * t_wall / t_gas
    return (
        rho
        * rt
        * math.sqrt(rt / (2 * math.pi))
        * (k * (math.exp(-sn * sn) + math.sqrt(math.pi) * sn * (1 + erf(sn))) - 0.5 * math.exp(-sn * sn))
    )


@pytest.mark.parametrize(
    "altitude, speed, psi_deg, t_wall",
    [
        (100e3, 7800.0, 90.0, 300.0),
        (120e3, 7600.0, 30.0, 800.0),
        (150e3, 2000.0, 5.0, 500.0),
        (90e3, 500.0, 60.0, 294.0),
        (110e3, 7000.0, 0.0, 600.0),
    ],
)
def test_free_molecular_cylinder_is_the_flat_element_flux_integrated_round_it(altitude, speed, psi_deg, t_wall):
    rho, t_gas, mfp = us1976(altitude)
    rt = float(gas_rt(rho, t_gas, mfp))
    d = 1e-3
    sin_psi = math.sin(math.radians(psi_deg))
    # element at angle φ round the circumference: its normal makes the wind's normal component sin ψ cos φ
    numeric = quad(
        lambda phi: flat_element_flux(rho, rt, t_gas, speed, sin_psi * math.cos(phi), t_wall) * d / 2,
        0,
        2 * math.pi,
        limit=200,
        epsabs=0,
        epsrel=1e-10,
    )[0]
    closed = float(th.free_molecular(rho, rt, t_gas, speed, sin_psi, d, t_wall))
    assert closed == pytest.approx(numeric, rel=1e-8)


def test_free_molecular_hypersonic_limit_is_half_rho_v_cubed_d_sin_psi():
    rho, t_gas, mfp = us1976(100e3)
    rt = float(gas_rt(rho, t_gas, mfp))
    for psi in (90.0, 45.0, 20.0):
        sin_psi = math.sin(math.radians(psi))
        for speed in (3e4, 1e5):  # speed ratios 60 and 200: corrections of order 1/s²
            s2 = speed**2 / (2 * rt)
            limit = 0.5 * 0.7 * rho * speed**3 * 1e-3 * sin_psi
            q = float(th.free_molecular(rho, rt, t_gas, speed, sin_psi, 1e-3, 300.0, accommodation=0.7))
            assert q == pytest.approx(limit, rel=5.0 / (s2 * sin_psi**2))


def test_scaled_bessel_functions_of_the_compiled_kernel():
    """Within Abramowitz & Stegun's stated bounds (9.8.1-9.8.4): relative 1.6e-7 (I₀) and 8e-9 (I₁/x) below
    x = 3.75; above it, 1.9e-7 and 2.2e-7 absolute on √x e^{-x} I(x)."""
    small = np.linspace(0, 3.75, 200, endpoint=False)
    assert np.array([tc._i0e(v) for v in small]) == pytest.approx(i0e(small), rel=1.6e-7)
    assert np.array([tc._i1e(v) for v in small[1:]]) == pytest.approx(i1e(small[1:]), rel=1e-7)
    big = np.concatenate((np.linspace(3.75, 10, 200), np.geomspace(10, 1e6, 50)))
    assert np.max(np.abs(np.sqrt(big) * (np.array([tc._i0e(v) for v in big]) - i0e(big)))) < 1.9e-7
    assert np.max(np.abs(np.sqrt(big) * (np.array([tc._i1e(v) for v in big]) - i1e(big)))) < 2.2e-7


@pytest.mark.parametrize("altitude", [60e3, 75e3, 85e3, 95e3, 110e3, 140e3])
def test_compiled_point_heating_equals_the_numpy_formulas(altitude):
    rho, t_gas, mfp = us1976(altitude)
    rt = float(gas_rt(rho, t_gas, mfp))
    d, speed, t_wall = 1.5e-3, 7400.0, 700.0
    lees_k = th.LEES_MEAN * math.pi * d * th.CYLINDER_K * math.sqrt(2.0 / d)
    for sin_psi in (1.0, 0.5, 0.05):
        qa, qb = tc.point_heating(float(rho), float(mfp), float(t_gas), rt, speed, sin_psi, d, 1.0, GAMMA, lees_k)
        ref = th.heat_input(rho, mfp, rt, t_gas, speed, sin_psi, d, t_wall)
        assert qa - qb * t_wall == pytest.approx(float(ref), rel=1e-6)


@pytest.mark.parametrize("t_wall", [300.0, 1500.0, 3000.0])
def test_heat_input_is_continuous_across_the_continuum_cap(t_wall):
    """q' is continuous in altitude where the cap on the continuum part starts to act (about 65-70 km at
    orbital speed), also for a wall far hotter than the gas: a 1 m altitude step changes it by less than
    5e-4 (the air's own change over 1 m; the earlier switch jumped by 5 % there)."""
    altitude = np.arange(55e3, 85e3, 1.0)
    rho, t_gas, mfp = us1976(altitude)
    rt = gas_rt(rho, t_gas, mfp)
    d, speed = 1e-3, 7300.0
    q = th.heat_input(rho, mfp, rt, t_gas, speed, 1.0, d, t_wall)
    cont = th.continuum(rho, speed, 1.0, d)
    cap = th.free_molecular(rho, rt, t_gas, speed, 1.0, d, t_gas)
    assert np.any(cont > cap) and np.any(cont < cap)  # the cap starts to act inside the range
    assert np.max(np.abs(np.diff(q)) / q[1:]) < 5e-4


def test_continuum_heating_is_lees_mean_of_the_cylinder_stagnation_line():
    # stagnation line: Sutton–Graves over √2 with the cylinder's radius; Lees' mean ∫cos^1.5 / 2π
    mean = quad(lambda p: max(math.cos(p), 0.0) ** 1.5, 0, 2 * math.pi)[0] / (2 * math.pi)
    assert th.LEES_MEAN == pytest.approx(mean, rel=1e-9)
    rho, v, d = 1e-4, 7000.0, 2e-3
    stagnation = 1.83e-4 / math.sqrt(2) * math.sqrt(rho / (d / 2)) * v**3
    assert float(th.continuum(rho, v, 1.0, d)) == pytest.approx(mean * math.pi * d * stagnation, rel=1e-9)


def _equilibrium(altitude, speed, d, emissivity, t_env):  # noqa: D103
    """Radiative equilibrium of a point in a steady transverse wind, solved from the heat balance."""
    rho, t_gas, mfp = us1976(altitude)
    rt = float(gas_rt(rho, t_gas, mfp))
    f = lambda t: (
        float(th.heat_input(rho, mfp, rt, t_gas, speed, 1.0, d, t))
        - float(  # noqa: E731
            th.radiated(t, t_env, d, emissivity)
        )
    )
    return brentq(f, 1.0, 1e4, xtol=1e-10)


@pytest.mark.parametrize("altitude_km, speed", [(100.0, 7800.0), (105.0, 7700.0), (110.0, 7800.0), (120.0, 7600.0)])
def test_equilibrium_temperatures_against_the_atmosphere_table(altitude_km, speed):
    """Free-molecular flow at orbital speed: ½ ρ V³ d = ε σ π d (T⁴ − T_env⁴), ρ from US 1976's table
    (NOAA-S/T 76-1562, Table I: 5.604e-7, 2.222e-7 (105 km), 9.708e-8, 2.222e-8 kg/m³)."""
    table = {100.0: 5.604e-7, 105.0: 2.222e-7, 110.0: 9.708e-8, 120.0: 2.222e-8}
    rho = table[altitude_km]
    eps, d, t_env = 0.8, 1e-3, 294.0
    expected = (0.5 * rho * speed**3 / (eps * SIGMA * math.pi) + t_env**4) ** 0.25
    got = _equilibrium(altitude_km * 1e3, speed, d, eps, t_env)
    assert got == pytest.approx(expected, rel=0.01)  # thermal-motion terms (1/s²) and Kn bridging: < 1 %


def _march_constant(altitude, speed, d, c_heat, emissivity, t_env, temp0, duration, dt):
    """March one link held still in a steady transverse wind (the same state at every time)."""
    scenario = from_dict({"tether": {"length_km": 1.0, "diameter_mm": d * 1e3, "links": 1}})
    chain = reentry_chain(scenario, atmosphere_model("us1976"))
    r = scenario.earth_radius + altitude
    # capsule moving along-track at `speed` relative to the air, link straight down the local vertical
    y = np.array([r, 0.0, math.pi, 0.0, speed / r + chain.rotation, 0.0])
    times = np.arange(0.0, duration + dt / 2, dt)
    ys = np.repeat(y[:, None], times.size, axis=1)
    rho, t_gas, mfp = us1976(altitude)
    area = math.pi * d * d / 4
    lees_k = th.LEES_MEAN * math.pi * d * th.CYLINDER_K * math.sqrt(2.0 / d)
    from tether_viz.physics.atmosphere import GAS_FACTOR

    tether = dict(
        emissivity=emissivity,
        environment=t_env,
        accommodation=1.0,
        gamma=GAMMA,
        gas_factor=GAS_FACTOR,
        strength=5.8e9,
        max_temperature=923.0,
        oxidation_onset=math.inf,
        fibre_atoms=1.0,
        reaction_heat=0.0,
    )
    tprm = tc.TetherScalars(**tether)
    links = dict(heat_capacity=c_heat, diameter=d, lees_k=lees_k, area=area)
    tlinks = np.array([[links[k]] for k in tc.LINK_ROWS])
    out = tc.march(
        rcc.line_geometry,
        1,
        ys,
        times,
        np.array([temp0]),
        np.zeros(1),
        np.zeros(1),
        np.zeros(1),
        np.empty(0),
        tprm,
        tlinks,
        np.array([294.0, 923.0]),
        np.array([1.0, 0.0]),
        *chain.kernel,
    )
    return times, out


def test_march_reaches_radiative_equilibrium_and_balances_heat_to_round_off():
    d, c_heat, eps, t_env = 1e-3, 1.2, 0.8, 294.0
    times, (temp, absorbed, radiated, *_rest) = _march_constant(100e3, 7800.0, d, c_heat, eps, t_env, 294.0, 60.0, 0.05)
    # the link's one point sits at its middle, 0.5 km below the capsule: compare at that altitude
    r = from_dict({"tether": {"length_km": 1.0, "diameter_mm": 1.0}}).earth_radius + 100e3
    expected = _equilibrium(100e3 - 500.0, 7800.0 * (r - 500.0) / r, d, eps, t_env)  # co-rotating link
    assert temp[-1, 0] == pytest.approx(expected, rel=1e-6)
    stored = c_heat * (temp[:, 0] - temp[0, 0])
    assert np.max(np.abs(stored - (absorbed[:, 0] - radiated[:, 0]))) <= 1e-10 * np.max(absorbed)


def test_march_is_second_order_in_its_step():
    """Heating up from 294 K: the trapezoidal march's error falls 4x per halving of its step."""
    args = (100e3, 7800.0, 1e-3, 1.2, 0.8, 294.0, 294.0, 4.0)
    ref = _march_constant(*args, 0.0005)[1][0][-1, 0]
    errors = [abs(_march_constant(*args, dt)[1][0][-1, 0] - ref) for dt in (0.2, 0.1, 0.05)]
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.15)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.15)


@pytest.fixture(scope="module")
def default():
    return tether_viz.load_scenario(tether_viz.__path__[0] + "/../../scenarios/paper_20km_1mm.toml")


@pytest.fixture(scope="module")
def unbreakable(default):
    return tether_viz.simulate(default)


@pytest.fixture(scope="module")
def broken(default):
    return tether_viz.simulate(default.with_values({"tether.failure": "break"}))


def test_loads_are_resolved_on_the_integrator_steps(unbreakable):
    """The peak attachment load from the steps is at least the 1 s samples' largest and equals an
    independent recomputation from the equations of motion at the samples where they agree."""
    s = unbreakable.summary
    sampled = unbreakable.tether_load[:, 0].max()
    assert s["peak_attachment_load_N"] >= sampled
    assert s["peak_tether_tension_N"] >= unbreakable.tension.max()
    assert s["min_tether_safety_factor"] == pytest.approx(
        5.8e9 * math.pi * 1e-6 / 4 / s["peak_tether_load_N"], rel=1e-12
    )
    # at a sample, the load at link 1 is |T u + link 1's drag share| from the numpy equations of motion
    scenario = unbreakable.scenario
    chain = reentry_chain(scenario, atmosphere_model("us1976"))
    k = int(np.argmax(unbreakable.tether_load[:, 0]))
    y = np.concatenate((unbreakable.q[k], unbreakable.q_dot[k]))
    f = ch.reference_evaluate(chain, y)
    assert unbreakable.tether_load[k, 0] == pytest.approx(float(np.hypot(*f.tether_force)), rel=1e-9)


def test_march_step_convergence_on_the_paper_case(default, unbreakable, monkeypatch):
    monkeypatch.setattr(tether_state, "MAX_DT_S", 0.01)
    fine = tether_viz.simulate(default).summary
    s = unbreakable.summary
    assert s["peak_tether_temperature_K"] == pytest.approx(fine["peak_tether_temperature_K"], abs=0.5)
    assert s["peak_attachment_load_N"] == pytest.approx(fine["peak_attachment_load_N"], rel=1e-3)
    assert s["tether_would_break_time_s"] == pytest.approx(fine["tether_would_break_time_s"], abs=1e-3)


def test_unbreakable_run_reports_where_it_would_break(unbreakable):
    s = unbreakable.summary
    assert s["tether_break_cause"] == "" and s["tether_break_time_s"] is None
    assert s["tether_length_at_end_km"] == 20.0
    assert s["tether_would_break_cause"] in ("tension", "temperature")
    assert s["peak_tether_temperature_K"] > 923.0  # free-molecular heating takes a 1 mm line past decomposition
    assert not unbreakable.link_broken.any()


def test_break_happens_where_the_load_meets_the_strength_at_temperature(default, unbreakable, broken):
    s = broken.summary
    assert s["tether_break_cause"] in ("tension", "temperature")
    t_b = s["tether_break_time_s"]
    # the same dynamics up to the first break, and the first break where the unbreakable run would break
    first = broken.event_time("tether_break")
    assert first == pytest.approx(unbreakable.summary["tether_would_break_time_s"], abs=1e-9)
    before = broken.t < first
    n = int(before.sum())
    assert np.array_equal(broken.altitude[:n], unbreakable.altitude[:n])
    assert np.array_equal(broken.tether_temperature[:n], unbreakable.tether_temperature[:n])
    # after the last break: no links, the capsule alone, the run goes on to the end altitude
    after = broken.t > t_b
    assert broken.link_broken[after].all() and np.isnan(broken.nodes_r[after][:, 1:]).all()
    assert s["tether_length_at_end_km"] == 0.0 and s["stop_reason"] == "end altitude"
    # at the first break, the link that broke meets its criterion: load = strength(T) A, or T = T_max
    ev = next(e for e in broken.events if e.kind == "tether_break")
    assert "broke" in ev.detail
    use = broken.tether_strength_use[before]
    assert (use[np.isfinite(use)] < 1.0).all() and (broken.tether_temperature[before] < 923.0).all()


def test_broken_tether_gives_the_untethered_heat_pulse(broken, default):
    """The capsule alone after the break: its peak heat flux is within 1 % of the bare capsule's."""
    bare = tether_viz.simulate(default.with_values({"tether.links": 0})).summary
    assert broken.summary["peak_heat_flux_W_m2"] == pytest.approx(bare["peak_heat_flux_W_m2"], rel=0.01)


def test_materials_and_overrides():
    base = {"tether": {"length_km": 20.0, "diameter_mm": 1.0}}
    s = from_dict(base)
    assert s.material.name == "zylon" and s.tether_density == 1560.0 and s.tensile_strength == 5.8e9
    s = from_dict({"tether": {**base["tether"], "material": "kevlar", "tensile_strength_Pa": 2e9}})
    assert s.material.density_kg_m3 == 1440.0 and s.tensile_strength == 2e9
    assert s.material.strength_fraction(586.5) == pytest.approx(0.5 + (0.25 - 0.5) * (586.5 - 573) / 100)
    with pytest.raises(ScenarioError, match=r"\[tether\] density_kg_m3: missing; material = \"custom\""):
        from_dict({"tether": {**base["tether"], "material": "custom"}})
    custom = {
        "material": "custom",
        "density_kg_m3": 1000.0,
        "tensile_strength_Pa": 1e9,
        "youngs_modulus_Pa": 1e11,
        "specific_heat_J_kgK": 1000.0,
        "emissivity": 0.9,
        "max_temperature_K": 600.0,
        "strength_retention": [[300, 1.0], [600, 0.2]],
    }
    s = from_dict({"tether": {**base["tether"], **custom}})
    assert s.material.strength_retention == ((300.0, 1.0), (600.0, 0.2))
    with pytest.raises(ScenarioError, match="temperatures must increase"):
        from_dict({"tether": {**base["tether"], "strength_retention": [[600, 1.0], [300, 0.2]]}})
    with pytest.raises(ScenarioError, match="failure"):
        from_dict({"tether": {**base["tether"], "failure": "snap"}})
