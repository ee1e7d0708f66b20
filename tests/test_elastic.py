"""The elastic 3-D tether (physics/elastic.py, elastic_compiled.py) and Earth's frames (physics/frames.py),
against analytic results: conservation laws, libration of a dumbbell, the wave speed of a line, the J2
regression of the node, the Earth rotation angle of the IERS Conventions, and the rigid chain as its stiff
limit. Integrations use scipy's DOP853 on the compiled right-hand side."""

import dataclasses
import math
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tether_viz.physics import rigid_chain as ch
from tether_viz.physics import elastic as el
from tether_viz.physics import elastic_compiled as ec
from tether_viz.physics import frames
from tether_viz.physics import rigid_chain_compiled as rcc
from tether_viz.physics import tether_heating_compiled as tc
from tether_viz.physics.atmosphere import GAS_FACTOR, atmosphere_model
from tether_viz.physics.materials import MATERIALS
from tether_viz.physics.tether_heating import CYLINDER_K, GAMMA_AIR, LEES_MEAN

MU = 3.986004418e14
R_EARTH = 6371e3
OMEGA = 7.2921159e-5
ZYLON = MATERIALS["zylon"]
D_TETHER = 1e-3
AREA = math.pi * D_TETHER**2 / 4
EA_ZYLON = ZYLON.youngs_modulus_Pa * AREA
UTC = timezone.utc


def lumped(links, length=20e3, capsule=4800.0):
    """Node masses lumped as the rigid model lumps them: the capsule, then 1/N of the tether each."""
    tether = ZYLON.density_kg_m3 * AREA * length
    return np.concatenate(([capsule], np.full(links, tether / links if links else 0.0)))


def rigid_chain(links, model="us1976", points=1, length=20e3, cd=None):
    s, w = ch.gauss_points(points)
    return ch.Chain(
        masses=lumped(links, length),
        link_length=length / max(links, 1),
        mu=MU,
        earth_radius=R_EARTH,
        rotation=OMEGA,
        atmosphere=atmosphere_model(model),
        capsule_diameter=2.2,
        capsule_cd=cd,
        tether_diameter=D_TETHER,
        skin_friction=0.01,
        quad_s=s,
        quad_w=w,
        capsule_cd_scale=1.1,
    )


def elastic_chain(masses, ell, stiffness, zeta=0.0, j2=0.0, model="none", mu=MU, omega=OMEGA, points=1, compiled=True):
    s, w = ch.gauss_points(points)
    return el.ElasticChain(
        masses=np.asarray(masses, float),
        link_length=ell,
        stiffness=stiffness,
        damping_ratio=zeta,
        mu=mu,
        j2=j2,
        earth_radius=R_EARTH,
        rotation=omega,
        atmosphere=atmosphere_model(model),
        capsule_diameter=2.2,
        capsule_cd=None,
        tether_diameter=D_TETHER,
        skin_friction=0.01,
        quad_s=s,
        quad_w=w,
        compiled=compiled,
    )


def integrate(chain, y0, t_end, rtol=1e-10, atol=1e-8, **kw):
    kernel = chain.kernel
    return solve_ivp(
        lambda t, y: ec.derivatives(y, *kernel),
        (0.0, t_end),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=True,
        **kw,
    )


def circular_state(altitude, inclination, raan, arg_latitude=0.0):
    """A bare capsule (one node) on a circular orbit: the orbital-plane state turned by Q = R3(−Ω) R1(−i) R3(−u)."""
    radius = R_EARTH + altitude
    q = el.rotation(inclination, raan, arg_latitude)
    return el.pack((q @ [radius, 0.0, 0.0])[None], (q @ [0.0, math.sqrt(MU / radius), 0.0])[None])


def random_state(rng, chain, altitude=(30e3, 200e3)):
    """Random 3-D state in the atmosphere: links between 0.97 ℓ and 1.03 ℓ (some slack), turning at random."""
    n, ell = chain.links, chain.link_length
    radius = R_EARTH + rng.uniform(*altitude)
    r = np.zeros((n + 1, 3))
    r[0] = rng.normal(size=3)
    r[0] *= radius / np.linalg.norm(r[0])
    for j in range(n):
        d = rng.normal(size=3)
        r[j + 1] = r[j] + ell * rng.uniform(0.97, 1.03) * d / np.linalg.norm(d)
    speed_dir = np.cross([0.0, 0.0, 1.0], r[0]) + rng.normal(0.0, 0.2 * radius, 3)
    v = 7500.0 * speed_dir / np.linalg.norm(speed_dir) + rng.normal(0.0, 30.0, (n + 1, 3))
    return el.pack(r, v)


# --- the compiled kernel is the numpy reference ---------------------------------------------------------------


@pytest.mark.parametrize("links", [0, 1, 4, 16])
@pytest.mark.parametrize("j2", [0.0, frames.J2_EARTH])
@pytest.mark.parametrize("model, points", [("us1976", 1), ("us1976", 3), ("none", 2)])
def test_compiled_equals_reference(links, j2, model, points):
    rigid = rigid_chain(links, model, points)
    fast = el.ElasticChain.from_chain(rigid, EA_ZYLON, 0.3, j2)
    ref = el.ElasticChain.from_chain(rigid, EA_ZYLON, 0.3, j2, compiled=False)
    assert fast.kernel is not None and ref.kernel is None
    rng = np.random.default_rng(100 * links + 10 * points + (j2 > 0))
    for _ in range(10):
        y = random_state(rng, fast)
        a, b = el.evaluate(fast, y), el.evaluate(ref, y)
        np.testing.assert_array_equal(el.derivatives(0.0, y, fast)[: 3 * (links + 1)], y[3 * (links + 1) :])
        scale = np.abs(b.acceleration).max()
        np.testing.assert_allclose(a.acceleration, b.acceleration, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(
            el.derivatives(0.0, y, fast),
            el.derivatives(0.0, y, ref),
            rtol=0,
            atol=1e-13 * max(scale, np.abs(y[3 * (links + 1) :]).max()),
        )
        for name in ("tension", "inner_share", "load", "capsule_drag", "tether_force"):
            x, z = getattr(a, name), getattr(b, name)
            np.testing.assert_allclose(x, z, rtol=0, atol=1e-12 * max(1.0, np.abs(z).max(initial=0.0)))
        np.testing.assert_allclose(a.strain, b.strain, rtol=1e-12, atol=1e-15)
        for name in ("density", "knudsen", "cd", "relative_speed"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-13)
        if links:
            assert (a.tension == 0).any() or (a.strain > 0).all()


def test_reference_matches_the_rigid_chain_forces_at_the_same_state():
    """Same state (z = 0, natural length, so no spring force): the elastic chain's gravity and drag on every node
    are the rigid chain's external forces (chain._external_forces) — the drag formula is eq. (21) in 3-D."""
    rigid = rigid_chain(4, "us1976", 3)
    elastic = el.ElasticChain.from_chain(rigid, EA_ZYLON, 0.0, compiled=False)
    radius = R_EARTH + 75e3
    y_rigid = np.array([radius, 0.4, 1.0, 2.0, 2.5, 3.0, -150.0, 7600.0 / radius, 0.01, -0.02, 0.03, 0.0])
    z, w, u, _ = ch._complex_state(rigid, y_rigid)
    force, drag_c, *_ = ch._external_forces(rigid, z, w, u)
    f = el.evaluate(elastic, el.from_rigid(rigid, y_rigid))
    assert f.tension.max() < 1e-6  # the links at ℓ to round-off of positions of 6e6 m
    np.testing.assert_allclose(
        f.acceleration[:, :2] * rigid.masses[:, None], np.stack((force.real, force.imag), 1), rtol=1e-11, atol=1e-7
    )
    np.testing.assert_allclose(f.acceleration[:, 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(f.capsule_drag[:2], [drag_c.real, drag_c.imag], rtol=1e-12)


# --- links, slack, damping, breaking ---------------------------------------------------------------------------


def test_a_line_never_pushes():
    rng = np.random.default_rng(7)
    chain = elastic_chain(lumped(6), 20e3 / 6, EA_ZYLON, zeta=0.5, model="us1976")
    free = elastic_chain(lumped(6), 20e3 / 6, 0.0, zeta=0.5, model="us1976")  # EA = 0: no springs, no dampers
    y = random_state(rng, chain)
    r, v = el.unpack(y.copy())
    for j in range(6):  # compress every link (|Δr| < ℓ) and drive the nodes together and apart at random
        r[j + 1] = r[j] + (r[j + 1] - r[j]) * (0.9 * chain.link_length / np.linalg.norm(r[j + 1] - r[j]))
    y = el.pack(r, v)
    f = el.evaluate(chain, y)
    assert np.all(f.tension == 0.0) and np.all(f.strain < 0)
    np.testing.assert_array_equal(el.derivatives(0.0, y, chain), el.derivatives(0.0, y, free))
    # a stretched link retracting fast: k (|Δr| − ℓ) + c d|Δr|/dt < 0 -> no force, not a push
    m = np.array([100.0, 1.0])
    pair = elastic_chain(m, 10.0, 1e4, zeta=1.0, mu=0.0, omega=0.0)
    k, c = pair.spring_constant[0], pair.damping[0]
    assert c == pytest.approx(2.0 * math.sqrt(k * 100.0 / 101.0))
    rr = np.array([[7e6, 0.0, 0.0], [7e6 + 10.01, 0.0, 0.0]])
    for rate, expected in ((-5.0, 0.0), (-0.01, k * 0.01 - c * 0.01), (0.2, k * 0.01 + c * 0.2)):
        vv = np.array([[0.0, 0.0, 0.0], [rate, 3.0, -1.0]])  # the normal velocity does not stretch the link
        tension = el.evaluate(pair, el.pack(rr, vv)).tension[0]
        assert tension == pytest.approx(max(expected, 0.0), rel=1e-5)


def test_tensions_stay_non_negative_through_slack_and_taut():
    """A plucked free chain in space goes slack and taut again; no tension is ever negative."""
    chain = elastic_chain(np.full(9, 2.0), 50.0, 1e4, zeta=0.2, mu=0.0, omega=0.0)
    r = np.zeros((9, 3))
    r[:, 0] = 7e6 + 50.0 * np.arange(9)
    v = np.zeros((9, 3))
    v[8, 0], v[0, 0] = 5.0, -5.0
    sol = integrate(chain, el.pack(r, v), 30.0, rtol=1e-8, atol=1e-8)
    tensions = np.array([el.evaluate(chain, y).tension for y in sol.sol(np.linspace(0, 30.0, 3001)).T])
    assert tensions.min() >= 0.0
    assert (tensions == 0.0).mean() > 0.2 and tensions.max() > 1.0  # it did go slack, and it did pull


def test_a_dumbbell_rings_at_its_damping_ratio():
    """c = 2 ζ √(k m_eff), m_eff the reduced mass: the link's oscillation decays by e^{−2π ζ/√(1−ζ²)} a period.

    In free space; a slow spin keeps the link taut (its centrifugal stretch exceeds the oscillation), and moves
    the frequency by (Ω/ω)² = 1e-4 only."""
    zeta, m = 0.05, np.array([30.0, 10.0])
    chain = elastic_chain(m, 100.0, 1e5, zeta=zeta, mu=0.0, omega=0.0)
    m_eff = m[0] * m[1] / m.sum()
    omega_n = math.sqrt(chain.spring_constant[0] / m_eff)
    spin = 0.01 * omega_n
    stretch = m_eff * spin**2 * 100.0 / (chain.spring_constant[0] - m_eff * spin**2)  # static, centrifugal
    length = 100.0 + stretch * 1.5  # pulled half the static stretch beyond it
    d = np.array([length, 0.0, 0.0])
    r = np.array([-m[1] / m.sum() * d, m[0] / m.sum() * d])
    v = np.cross([0.0, 0.0, spin], r)
    period = 2 * math.pi / (omega_n * math.sqrt(1 - zeta**2))
    sol = integrate(chain, el.pack(r, v), 6 * period, rtol=1e-12, atol=1e-12)
    t = np.linspace(0, 6 * period, 60001)
    ys = sol.sol(t)
    gap = np.linalg.norm(ys[3:6] - ys[0:3], axis=0) - (100.0 + stretch)
    peaks = [i for i in range(1, len(t) - 1) if gap[i] > gap[i - 1] and gap[i] >= gap[i + 1] and gap[i] > 0]
    decrement = math.log(gap[peaks[0]] / gap[peaks[-1]]) / (len(peaks) - 1)
    measured = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    assert measured == pytest.approx(zeta, rel=1e-2)
    assert min(el.evaluate(chain, y).tension[0] for y in ys[:, ::100].T) > 0.0


def test_detached_links_leave_the_dynamics():
    rng = np.random.default_rng(3)
    chain = elastic_chain(lumped(8), 2500.0, EA_ZYLON, zeta=0.1, model="us1976", points=2)
    y = random_state(rng, chain)
    broken = np.array([False, False, False, True, False, True, False, False])
    k = el.links_attached(broken)
    assert k == 3 and el.links_attached(np.zeros(8, bool)) == 8
    short = el.detach(y, k)
    assert len(short) == 6 * (k + 1)
    cut = elastic_chain(lumped(8)[: k + 1], 2500.0, EA_ZYLON, zeta=0.1, model="us1976", points=2)
    f, g = el.evaluate(chain, short), el.evaluate(cut, short)
    np.testing.assert_array_equal(el.derivatives(0.0, short, chain), el.derivatives(0.0, short, cut))
    np.testing.assert_array_equal(f.tension[:k], g.tension)
    assert np.all(f.tension[k:] == 0.0) and np.all(np.isnan(f.strain[k:])) and np.all(f.inner_share[k:] == 0.0)
    assert np.all(f.load[k:] == 0.0)
    ref = el.evaluate(
        elastic_chain(lumped(8), 2500.0, EA_ZYLON, zeta=0.1, model="us1976", points=2, compiled=False), short
    )
    np.testing.assert_allclose(f.acceleration, ref.acceleration, rtol=1e-12, atol=1e-12)


# --- conservation in vacuum ------------------------------------------------------------------------------------


def test_energy_and_angular_momentum_of_a_spinning_taut_chain_in_free_space():
    """No gravity, no damping: kinetic + spring energy ½ k (|Δr| − ℓ)² and Σ m r × v hold (measured 5e-12 and
    5e-14 over 200 s, 100–600 periods of its axial modes)."""
    rng = np.random.default_rng(3)
    m, ell, ea, spin = np.array([50.0, 3.0, 2.0, 4.0, 1.0]), 100.0, 2e4, 0.2
    chain = elastic_chain(m, ell, ea, mu=0.0, omega=0.0)
    x = 100.0 * np.arange(5.0)
    for _ in range(50):  # lengths stretched by the centrifugal tensions of the spin about the centre of mass
        cm = m @ x / m.sum()
        tension = np.array([np.sum(m[j + 1 :] * spin**2 * (x[j + 1 :] - cm)) for j in range(4)])
        x = np.concatenate(([0.0], np.cumsum(ell * (1 + tension / ea))))
    r = np.zeros((5, 3))
    r[:, 0] = x - m @ x / m.sum()
    r += rng.normal(0.0, 0.01, (5, 3))  # small against the stretch of the outer link, 7 cm
    v = np.cross([0.0, 0.0, spin], r) + rng.normal(0.0, 0.002, (5, 3))
    sol = integrate(chain, el.pack(r, v), 200.0, rtol=1e-12, atol=1e-10)
    ys = sol.sol(np.linspace(0.0, 200.0, 2001)).T
    energy = np.array([el.energy(chain, y) for y in ys])
    spring = np.array([0.5 * chain.spring_constant[0] * np.sum(el.evaluate(chain, y).strain ** 2) * ell**2 for y in ys])
    h = np.array([el.angular_momentum(chain, y) for y in ys])
    assert min(el.evaluate(chain, y).tension.min() for y in ys) > 0.0  # taut throughout
    assert np.ptp(energy) / abs(energy[0]) < 1e-9
    assert np.ptp(spring) / abs(energy[0]) > 1e-5  # the spring energy takes part
    assert np.ptp(h, axis=0).max() / np.linalg.norm(h[0]) < 1e-9


def test_energy_through_slack_episodes():
    """A line that goes slack and taut (80 % of the time slack): the force is continuous (no damping) but its
    derivative jumps at |Δr| = ℓ, where an explicit method loses its order at the step across: energy holds
    to 2e-9 here against 5e-12 taut, angular momentum to round-off (the forces stay central)."""
    rng = np.random.default_rng(3)
    m = np.array([50.0, 3.0, 2.0, 4.0, 1.0])
    chain = elastic_chain(m, 100.0, 2e4, mu=0.0, omega=0.0)
    r = np.zeros((5, 3))
    for j in range(4):
        d = rng.normal(size=3) * 0.1 + [1.0, 0.0, 0.0]
        r[j + 1] = r[j] + 101.0 * d / np.linalg.norm(d)
    v = rng.normal(0, 0.3, (5, 3)) + np.cross([0.0, 0.03, 0.1], r - r.mean(0))
    sol = integrate(chain, el.pack(r, v), 100.0, rtol=1e-12, atol=1e-10)
    ys = sol.sol(np.linspace(0.0, 100.0, 1001)).T
    energy = np.array([el.energy(chain, y) for y in ys])
    h = np.array([el.angular_momentum(chain, y) for y in ys])
    slack = np.mean([np.mean(el.evaluate(chain, y).tension == 0) for y in ys])
    assert slack > 0.3
    assert np.ptp(energy) / abs(energy[0]) < 1e-7
    assert np.ptp(h, axis=0).max() / np.linalg.norm(h[0]) < 1e-11


@pytest.mark.parametrize("j2", [0.0, frames.J2_EARTH])
def test_energy_and_angular_momentum_over_an_orbit(j2):
    """Vacuum, no damping, Zylon springs, a librating 20 km tether on an inclined orbit, one orbit: energy
    (kinetic + point-mass + J2 potential + springs) to 1e-9; angular momentum about Earth's centre to 1e-9 —
    all of it without J2, its z component with J2 (the zonal field exerts torques about x and y only)."""
    rigid = rigid_chain(4, "none")
    chain = el.ElasticChain.from_chain(rigid, EA_ZYLON, 0.0, j2)
    radius = R_EARTH + 400e3
    y_rigid = np.concatenate(
        ([radius, 0.3], math.pi + np.array([0.3, 0.2, 0.0, -0.1]), [0.0, math.sqrt(MU / radius) / radius], np.zeros(4))
    )
    y0 = el.from_rigid(rigid, y_rigid, math.radians(51.6), 0.4, 1.0, stiffness=EA_ZYLON * 1.001)
    period = 2 * math.pi * math.sqrt(radius**3 / MU)
    sol = integrate(chain, y0, period, rtol=1e-12, atol=1e-8)
    ys = sol.sol(np.linspace(0.0, period, 1001)).T
    energy = np.array([el.energy(chain, y) for y in ys])
    h = np.array([el.angular_momentum(chain, y) for y in ys])
    assert np.ptp(energy) / abs(energy[0]) < 1e-9
    if j2:
        assert np.ptp(h[:, 2]) / np.linalg.norm(h[0]) < 1e-9
        assert np.ptp(h[:, 0]) / np.linalg.norm(h[0]) > 1e-4  # the torque of J2 turns the orbit plane
        r = ys[:, :15].reshape(-1, 5, 3)
        j2_energy = np.einsum("j,tj->t", chain.masses, frames.j2_potential_energy(r, MU, j2, chain.j2_radius))
        assert np.ptp(energy - j2_energy) / abs(energy[0]) > 1e-5  # without its potential, no conservation
    else:
        assert np.ptp(h, axis=0).max() / np.linalg.norm(h[0]) < 1e-9
    assert min(el.evaluate(chain, y).tension.min() for y in ys) > 0.0  # gravity gradient keeps it taut


# --- a dumbbell's libration ------------------------------------------------------------------------------------


def _dumbbell(in_plane, out_of_plane):
    """Capsule + end mass on one spring, centre of mass on a circular orbit at 400 km (i = 30°, Ω = 40°), tilted
    from the local vertical and at rest in the orbiting frame, stretched to its static tension there."""
    m = np.array([4800.0, 2000.0])
    length, m_eff = 10e3, m[0] * m[1] / m.sum()
    radius = R_EARTH + 400e3
    n = math.sqrt(MU / radius**3)
    k = (50 * n) ** 2 * m_eff  # axial frequency 50 n: the libration is quasi-static for the spring
    chain = elastic_chain(m, length, k * length)
    a, b = in_plane, out_of_plane
    d_hat = np.array([math.cos(b) * math.cos(a), math.cos(b) * math.sin(a), math.sin(b)])  # radial, along, normal
    tension = m_eff * n**2 * length * (3 * d_hat[0] ** 2 - d_hat[2] ** 2)  # Hill's equations at rest
    d = (length + tension / k) * d_hat
    centre, spin = np.array([radius, 0.0, 0.0]), np.array([0.0, 0.0, n])
    r = np.array([centre - m[1] / m.sum() * d, centre + m[0] / m.sum() * d])
    v = np.array([0.0, radius * n, 0.0]) + np.cross(spin, r - centre)
    q = el.rotation(math.radians(30.0), math.radians(40.0), 0.3)
    return chain, m, n, el.pack(r @ q.T, v @ q.T)


def _angles(m, ys):
    """In-plane (from the local vertical, along the track) and out-of-plane angles of the dumbbell (rad)."""
    r, v = ys[:6].reshape(2, 3, -1), ys[6:].reshape(2, 3, -1)
    rc, vc = (m[0] * r[0] + m[1] * r[1]) / m.sum(), (m[0] * v[0] + m[1] * v[1]) / m.sum()
    h = np.cross(rc, vc, axis=0)
    h /= np.linalg.norm(h, axis=0)
    e_r = rc / np.linalg.norm(rc, axis=0)
    e_t = np.cross(h, e_r, axis=0)
    d = r[1] - r[0]
    return np.arctan2(np.sum(d * e_t, 0), np.sum(d * e_r, 0)), np.arcsin(np.sum(d * h, 0) / np.linalg.norm(d, axis=0))


def _frequency(t, x):
    """Angular frequency from the upward zero crossings of x(t) (linear interpolation between samples)."""
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return 2 * math.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0])


@pytest.mark.parametrize("plane, expected", [("in", math.sqrt(3.0)), ("out", 2.0)])
def test_dumbbell_librates_at_root_three_n_in_plane_and_two_n_out_of_it(plane, expected):
    """Gravity-gradient libration of a dumbbell on a circular orbit, small amplitude: √3 n in the orbit plane,
    2 n out of it (e.g. Beletsky & Levin, "Dynamics of Space Tether Systems", 1993, ch. 1). The spring's
    axial frequency 50 n shifts the in-plane one by the Coriolis coupling, −2 n²/ω_a² ≈ −0.08 %."""
    chain, m, n, y0 = _dumbbell(0.05, 0.0) if plane == "in" else _dumbbell(0.0, 0.05)
    t_end = 3 * 2 * math.pi / n
    sol = integrate(chain, y0, t_end, atol=1e-6)
    t = np.linspace(0.0, t_end, 20001)
    ys = sol.sol(t)
    angle = _angles(m, ys)[0 if plane == "in" else 1]
    assert _frequency(t, angle) / n == pytest.approx(expected, rel=1e-2)
    assert min(el.evaluate(chain, y).tension[0] for y in ys[:, ::50].T) > 0.0


# --- axial waves -----------------------------------------------------------------------------------------------


def test_an_axial_pulse_travels_at_the_speed_of_sound_in_the_line():
    """Free space, a straight Zylon line at rest (100 links of 200 m); the end node plucked outward. The pulse
    reaches the middle and the far end after L/√(E/ρ): the lumped chain's long-wave speed ℓ √(k/m) is √(E/ρ).
    Arrival: the first time a node's velocity reaches half its largest value (the discrete chain's front
    spreads as (node count)^{1/3}, well inside the few per cent allowed)."""
    n, length = 100, 20e3
    ell = length / n
    chain = elastic_chain(np.full(n + 1, ZYLON.density_kg_m3 * AREA * ell), ell, EA_ZYLON, mu=0.0, omega=0.0)
    c = math.sqrt(ZYLON.youngs_modulus_Pa / ZYLON.density_kg_m3)
    assert ell * math.sqrt(chain.spring_constant[0] / chain.masses[1]) == pytest.approx(c, rel=1e-12)
    r = np.zeros((n + 1, 3))
    r[:, 0] = 7e6 + ell * np.arange(n + 1)
    v = np.zeros((n + 1, 3))
    v[n, 0] = 1.0
    t_end = 1.3 * length / c
    sol = integrate(chain, el.pack(r, v), t_end, rtol=1e-8, atol=1e-9)
    t = np.linspace(0.0, t_end, 4001)
    vx = sol.sol(t)[3 * (n + 1) :: 3]
    for node in (0, n // 2):
        arrival = t[np.argmax(vx[node] > 0.5 * vx[node].max())]
        assert arrival == pytest.approx((n - node) * ell / c, rel=0.02)


# --- Earth: J2, latitude, the rotation angle -------------------------------------------------------------------


@pytest.mark.parametrize("inclination_deg", [51.6, 98.0])
def test_j2_regresses_the_node(inclination_deg):
    """Bare capsule, vacuum, J2, circular 400 km orbit: the ascending node moves at −(3/2) n J2 (R/p)² cos i
    (Vallado 2013, ch. 9), measured between ascending-node crossings over six orbits (where the short-period
    terms repeat). The first-order formula with the osculating start as mean elements leaves O(J2) ≈ 0.5 %."""
    inc = math.radians(inclination_deg)
    chain = elastic_chain([4800.0], 1.0, 1.0, j2=frames.J2_EARTH)
    y0 = circular_state(400e3, inc, math.radians(20.0))
    radius = R_EARTH + 400e3
    period = 2 * math.pi * math.sqrt(radius**3 / MU)

    def ascending(t, y):
        return y[2]

    ascending.direction = 1

    sol = integrate(chain, y0, 6.05 * period, rtol=1e-11, atol=1e-6, events=ascending)
    nodes = [math.atan2(h[0], -h[1]) for h in np.cross(sol.y_events[0][:, :3], sol.y_events[0][:, 3:])]
    rate = np.polyfit(sol.t_events[0], np.unwrap(nodes), 1)[0]
    expected = frames.node_regression_rate(MU, frames.J2_EARTH, frames.J2_RADIUS_M, radius, inc)
    assert len(nodes) == 7  # the start (t = 0, on the node) and six crossings
    assert rate == pytest.approx(expected, rel=1e-2)


@pytest.mark.parametrize("j2, tolerance_deg", [(0.0, 1e-6), (frames.J2_EARTH, 0.05)])
def test_capsule_reaches_the_latitude_of_its_inclination_and_its_track_drifts_west(j2, tolerance_deg):
    """A circular orbit of inclination i reaches geocentric latitude ±i (exactly without J2; J2's short-period
    terms move i by ~0.03°). Without J2 the node is fixed in space, so successive ascending nodes fall
    ω_E T further west on the ground, ω_E the Earth rotation angle's rate (IERS 2010)."""
    inc = math.radians(51.6)
    chain = elastic_chain([4800.0], 1.0, 1.0, j2=j2)
    y0 = circular_state(400e3, inc, math.radians(20.0), 0.5)
    period = 2 * math.pi * math.sqrt((R_EARTH + 400e3) ** 3 / MU)

    def ascending(t, y):
        return y[2]

    ascending.direction = 1

    sol = integrate(chain, y0, 2.2 * period, rtol=1e-12, atol=1e-6, events=ascending)
    epoch = datetime(2030, 1, 1, tzinfo=UTC)
    t = np.linspace(0.0, 2.2 * period, 40001)
    ys = sol.sol(t)
    lat, lon = frames.latitude_longitude(ys[:3].T, frames.earth_rotation_angle(epoch, t))
    assert lat.max() == pytest.approx(51.6, abs=tolerance_deg)
    assert lat.min() == pytest.approx(-51.6, abs=tolerance_deg)
    if not j2:
        t_nodes = sol.t_events[0]
        _, lon_nodes = frames.latitude_longitude(sol.y_events[0][:, :3], frames.earth_rotation_angle(epoch, t_nodes))
        shift = (lon_nodes[1] - lon_nodes[0] + 180.0) % 360.0 - 180.0
        assert shift == pytest.approx(-math.degrees(frames.ERA_RATE_RAD_S * (t_nodes[1] - t_nodes[0])), abs=1e-7)


def test_earth_rotation_angle_of_the_iers_conventions():
    j2000 = datetime(2000, 1, 1, 12, tzinfo=UTC)
    # IERS Conventions (2010) eq. (5.15) at T_u = 0
    assert frames.earth_rotation_angle(j2000) == pytest.approx(2 * math.pi * 0.7790572732640, abs=1e-15)
    assert math.degrees(frames.earth_rotation_angle(j2000)) == pytest.approx(280.46061837504, abs=1e-11)
    # one stellar day (86400 s / 1.00273781191135448 of UT1) later it has turned once more
    day = 86400.0 / 1.00273781191135448
    assert frames.earth_rotation_angle(j2000, day) == pytest.approx(frames.earth_rotation_angle(j2000), abs=1e-12)
    assert frames.earth_rotation_angle(j2000, 0.5 * day) == pytest.approx(
        (frames.earth_rotation_angle(j2000) + math.pi) % (2 * math.pi), abs=1e-12
    )
    # the IAU SOFA test value: iauEra00(2400000.5, 54388.0) = 0.4022837240028158102 rad (MJD 54388 = 2007-10-15)
    mjd0 = datetime(1858, 11, 17, tzinfo=UTC)
    assert frames.earth_rotation_angle(mjd0 + timedelta(days=54388)) == pytest.approx(0.4022837240028158102, abs=1e-12)
    # epoch + t is the same instant as a later epoch; arrays work
    angles = frames.earth_rotation_angle(j2000, np.array([0.0, 3600.0, 1e6]))
    assert angles[2] == pytest.approx(frames.earth_rotation_angle(j2000 + timedelta(seconds=1e6)), abs=1e-12)
    assert (angles[1] - angles[0]) == pytest.approx(frames.ERA_RATE_RAD_S * 3600.0, rel=1e-12)
    # a naive datetime is UTC
    assert frames.earth_rotation_angle(datetime(2000, 1, 1, 12)) == frames.earth_rotation_angle(j2000)


def test_latitude_and_longitude_of_simple_vectors():
    root2 = math.sqrt(2.0)
    r = np.array([[7e6, 0, 0], [0, 7e6, 0], [0, 0, 7e6], [-7e6, 0, 0], [1.0, 1.0, root2], [1.0, -1.0, -root2]])
    lat, lon = frames.latitude_longitude(r, 0.0)
    np.testing.assert_allclose(lat, [0, 0, 90, 0, 45, -45], atol=1e-12)
    np.testing.assert_allclose(lon[[0, 1, 3, 4, 5]], [0, 90, -180, 45, -45], atol=1e-12)
    # Earth turned by 90°: the inertial y axis is over the prime meridian, the x axis over 90° W
    lat, lon = frames.latitude_longitude(r[:2], math.pi / 2)
    np.testing.assert_allclose(lon, [-90, 0], atol=1e-12)
    np.testing.assert_allclose(frames.to_earth_fixed([[1.0, 2.0, 3.0]], math.pi / 2), [[2.0, -1.0, 3.0]], atol=1e-15)


def test_j2_acceleration_is_minus_the_gradient_of_its_potential():
    rng = np.random.default_rng(0)
    for _ in range(5):
        r = rng.normal(size=3) * 7e6
        a = frames.j2_acceleration(r, MU, frames.J2_EARTH, R_EARTH)
        grad = np.zeros(3)
        for c in range(3):
            e = np.zeros(3)
            e[c] = 1.0
            grad[c] = (
                frames.j2_potential_energy(r + e, MU, frames.J2_EARTH, R_EARTH)
                - frames.j2_potential_energy(r - e, MU, frames.J2_EARTH, R_EARTH)
            ) / 2.0
        np.testing.assert_allclose(a, -grad, rtol=1e-6, atol=1e-12 * np.abs(a).max())
    # on the equator −(3/2) J2 μ R²/r⁴ (towards the centre); over a pole +3 J2 μ R²/r⁴ (outward: weaker pull)
    r, k = 7e6, frames.J2_EARTH * MU * R_EARTH**2 / 7e6**4
    np.testing.assert_allclose(frames.j2_acceleration([r, 0, 0], MU, frames.J2_EARTH, R_EARTH), [-1.5 * k, 0, 0])
    np.testing.assert_allclose(frames.j2_acceleration([0, 0, r], MU, frames.J2_EARTH, R_EARTH), [0, 0, 3 * k])


@pytest.mark.parametrize("compiled", [True, False])
def test_j2_takes_its_own_reference_radius_whatever_the_altitude_datum(compiled):
    """J2's term is −(3/2) J2 μ R_J2² … with R_J2 = 6378137 m, however far the air's datum (earth_radius) is moved:
    the compiled kernel, whose J2 slot is scaled by (R_J2 / R)², and the numpy reference alike."""
    rng = np.random.default_rng(7)
    y = np.concatenate((rng.normal(size=3) * 7e6, rng.normal(size=3) * 7e3))
    a = [
        el.evaluate(
            dataclasses.replace(
                elastic_chain([4800.0], 1.0, 1.0, j2=frames.J2_EARTH, compiled=compiled), earth_radius=radius
            ),
            y,
        ).acceleration[0]
        for radius in (6371e3, 6378137.0)
    ]
    np.testing.assert_allclose(a[0], a[1], rtol=1e-14)
    point = -MU * y[:3] / np.linalg.norm(y[:3]) ** 3
    np.testing.assert_allclose(a[0] - point, frames.j2_acceleration(y[:3], MU, frames.J2_EARTH, 6378137.0), rtol=1e-9)


def test_geodetic_height_and_latitude_round_trip():
    """Points placed at geodetic (φ, h) over WGS 84 (NIMA TR8350.2 eqs. for N) come back to 1e-7 m and 1e-13 rad."""
    a, e2 = frames.WGS84_A_M, frames.WGS84_FLATTENING * (2.0 - frames.WGS84_FLATTENING)
    lat = np.radians(np.linspace(-90.0, 90.0, 721))[:, None]
    h = np.array([-1e3, 0.0, 25e3, 100e3, 200e3, 1000e3])[None, :]
    n = a / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    rho, z = (n + h) * np.cos(lat), (n * (1.0 - e2) + h) * np.sin(lat)
    lat_back, h_back = frames.geodetic(rho, z)
    np.testing.assert_allclose(h_back, np.broadcast_to(h, h_back.shape), rtol=0, atol=1e-7)
    np.testing.assert_allclose(lat_back, np.broadcast_to(lat, lat_back.shape), rtol=0, atol=1e-13)
    earth = frames.Earth("wgs84", 6371e3)
    x, y = rho * math.cos(0.3), rho * math.sin(0.3)
    np.testing.assert_allclose(earth.altitude(x, y, z), h_back, rtol=0, atol=1e-7)
    # the datum: |r| − R is the altitude at the point itself (on the equator R = a, at the pole b)
    for k in (0, 360, 720):
        p = (float(x[k, 3]), float(y[k, 3]), float(z[k, 3]))
        assert math.hypot(*p) - earth.datum_radius(*p) == pytest.approx(100e3, abs=1e-6)
    assert earth.datum_radius(a + 1e5, 0.0, 0.0) == pytest.approx(a, abs=1e-8)
    sphere = frames.Earth("sphere", 6371e3)
    assert sphere.altitude(7e6, 0.0, 0.0) == 7e6 - 6371e3 and sphere.datum_radius(1.0, 2.0, 3.0) == 6371e3
    assert sphere.latitude(1.0, 1.0, math.sqrt(2.0)) == pytest.approx(math.pi / 4)
    with pytest.raises(ValueError, match="unknown Earth shape 'oblate'"):
        frames.Earth("oblate", 6371e3)


# --- from the rigid chain --------------------------------------------------------------------------------------


def test_from_rigid_keeps_the_equatorial_state_and_inclines_it():
    rigid = rigid_chain(4, "us1976")
    radius = R_EARTH + 150e3
    y_rigid = np.array([radius, 0.7, 0.1, -0.2, 0.3, 0.05, -20.0, 7700.0 / radius, 1e-3, -2e-3, 0.0, 5e-4])
    r2, v2, *_ = ch.node_states(rigid, y_rigid)
    r, v = el.unpack(el.from_rigid(rigid, y_rigid))
    np.testing.assert_array_equal(r[:, 2], 0.0)
    np.testing.assert_allclose(r[:, :2], r2, rtol=1e-15, atol=1e-8)
    np.testing.assert_allclose(v[:, :2], v2, rtol=1e-15, atol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(np.diff(r, axis=0), axis=1), rigid.link_length, rtol=1e-12)

    inc, raan, u = math.radians(63.0), math.radians(-120.0), math.radians(200.0)
    r, v = el.unpack(el.from_rigid(rigid, y_rigid, inc, raan, u, stiffness=EA_ZYLON))
    h = np.cross(r[0], v[0])
    assert math.acos(h[2] / np.linalg.norm(h)) == pytest.approx(inc, abs=1e-13)
    assert math.atan2(h[0], -h[1]) == pytest.approx(raan, abs=1e-13)
    node = np.array([math.cos(raan), math.sin(raan), 0.0])
    arg = math.atan2(np.cross(node, r[0]) @ h / np.linalg.norm(h), node @ r[0])
    assert arg % (2 * math.pi) == pytest.approx(u, abs=1e-13)
    # every node stays in the orbit plane; the links stretched by the rigid tensions; no stretching rate
    np.testing.assert_allclose(r @ h / np.linalg.norm(h) / radius, 0.0, atol=1e-13)
    tension = ch.evaluate(rigid, y_rigid).tension
    lengths = np.linalg.norm(np.diff(r, axis=0), axis=1)
    np.testing.assert_allclose(lengths, rigid.link_length * (1 + np.maximum(tension, 0) / EA_ZYLON), rtol=1e-12)
    du = np.diff(r, axis=0) / lengths[:, None]
    np.testing.assert_allclose(np.sum(du * np.diff(v, axis=0), axis=1), 0.0, atol=1e-9)
    elastic = el.ElasticChain.from_chain(rigid, EA_ZYLON, 0.5)
    np.testing.assert_allclose(el.evaluate(elastic, el.pack(r, v)).tension, np.maximum(tension, 0), rtol=1e-6)


def test_stiff_limit_is_the_rigid_chain():
    """Release at 120 km, 7600 m/s, −1.5°, a 20 km / 1 mm tether on 4 links straight up and turning with the
    capsule (3 Gauss points per link), 100 s through the thermosphere: the rigid chain (chain.py) against the
    elastic one at 100 and 1000 times Zylon's modulus, critically damped (ζ = 1), started with the rigid
    tensions' static stretch. The elastic chain departs from the rigid one by its stretch T/EA and the axial
    transients it rings with, both ∝ 1/EA: the rigid model is the limit EA → ∞. Measured: the tether's end
    differs by 8.7 cm and 8.5 mm at the two moduli (×10 per decade), the capsule by 0.3 mm and 0.04 mm; the
    tensions at the end agree to 2e-5 and 2e-6."""
    rigid = rigid_chain(4, "us1976", 3)
    radius, speed, gamma = R_EARTH + 120e3, 7600.0, math.radians(-1.5)
    y_rigid = np.concatenate(
        ([radius, 0.0], np.zeros(4), [speed * math.sin(gamma), speed * math.cos(gamma) / radius], np.zeros(4))
    )
    t_end = 100.0
    ref = solve_ivp(
        lambda t, y: ch.derivatives(t, y, rigid),
        (0.0, t_end),
        y_rigid,
        method="DOP853",
        rtol=1e-11,
        atol=1e-9,
        dense_output=True,
    )
    t = np.linspace(0.0, t_end, 101)
    states = ref.sol(t).T
    rigid_r = np.array([ch.node_states(rigid, y)[0] for y in states])
    end_tension = ch.evaluate(rigid, states[-1]).tension
    errors = []
    for factor in (100.0, 1000.0):
        elastic = el.ElasticChain.from_chain(rigid, EA_ZYLON * factor, 1.0)
        sol = integrate(elastic, el.from_rigid(rigid, y_rigid, stiffness=elastic.stiffness), t_end)
        ys = sol.sol(t)
        r = ys[:15].T.reshape(-1, 5, 3)
        np.testing.assert_allclose(r[:, :, 2], 0.0, atol=1e-9)
        capsule = np.linalg.norm(r[:, 0, :2] - rigid_r[:, 0], axis=1).max()
        end = np.linalg.norm(r[:, 4, :2] - rigid_r[:, 4], axis=1).max()
        tension = el.evaluate(elastic, ys[:, -1]).tension
        errors.append((capsule, end, np.abs(tension / end_tension - 1).max()))
    (cap_soft, end_soft, t_soft), (cap_stiff, end_stiff, t_stiff) = errors
    assert end_stiff < 0.02 and cap_stiff < 2e-4 and t_stiff < 1e-5
    assert 5.0 < end_soft / end_stiff < 20.0  # first order in 1/EA
    assert t_soft < 1e-4


# --- heating and loads on the elastic chain --------------------------------------------------------------------


def _tether_parameters():
    m, d = ZYLON, D_TETHER
    values = dict(
        emissivity=m.emissivity,
        environment=294.0,
        accommodation=1.0,
        gamma=GAMMA_AIR,
        gas_factor=GAS_FACTOR,
        strength=m.tensile_strength_Pa,
        max_temperature=m.max_temperature_K,
        oxidation_onset=m.oxidation_onset_K,
        fibre_atoms=1.0,  # Zylon does not burn: not read
        reaction_heat=0.0,
    )
    links = dict(
        heat_capacity=m.density_kg_m3 * m.specific_heat_J_kgK * AREA,
        diameter=d,
        lees_k=LEES_MEAN * math.pi * d * CYLINDER_K * math.sqrt(2.0 / d),
        area=AREA,
    )
    tlinks = np.array([[links[k]] * 4 for k in tc.LINK_ROWS])  # the 4 links of the tests below
    return tc.TetherScalars(**values), tlinks, np.array(m.strength_retention, float).T.copy()


def test_elastic_march_heats_and_loads_the_line_as_the_rigid_one():
    """The same motion (the rigid chain's, in 3-D with the links stretched by T/EA at EA = 1e9 N: 1e-7 strain)
    heats every drag point as the rigid line's does, and loads every link the same."""
    rigid = rigid_chain(4, "us1976", 2)
    radius = R_EARTH + 85e3
    # the line trailing the capsule, a little above the horizontal: every link pulls
    y_rigid = np.array([radius, 0.0, -1.3, -1.4, -1.45, -1.5, -300.0, 7400.0 / radius, 0.0, 0.0, 0.0, 0.0])
    sol = solve_ivp(
        lambda t, y: ch.derivatives(t, y, rigid), (0.0, 2.0), y_rigid, method="DOP853", rtol=1e-10, dense_output=True
    )
    times = np.linspace(0.0, 2.0, 9)
    ys_rigid = sol.sol(times)
    elastic = el.ElasticChain.from_chain(rigid, 1e9, 0.0)
    ys_elastic = np.stack([el.from_rigid(rigid, y, stiffness=1e9) for y in ys_rigid.T], axis=1)
    tprm, tlinks, (ret_t, ret_f) = _tether_parameters()
    start = np.full(8, 294.0)
    args = (start, np.zeros(8), np.zeros(8), np.zeros(8), np.empty(0), tprm, tlinks, ret_t, ret_f)
    a = tc.march(rcc.line_geometry, 4, np.ascontiguousarray(ys_rigid), times, *args, *rigid.kernel)
    b = tc.march(ec.line_geometry, 4, np.ascontiguousarray(ys_elastic), times, *args, *elastic.kernel)
    assert a[0].max() > 330.0 and a[3].min() > 1.0  # it heats, and it pulls
    for x, z in zip(a[:3], b[:3]):  # temperature, heat absorbed, heat radiated
        np.testing.assert_allclose(z, x, rtol=1e-6)
    np.testing.assert_allclose(b[3], a[3], rtol=1e-6)  # tensions
    np.testing.assert_allclose(b[4], a[4], rtol=1e-6)  # loads
    np.testing.assert_allclose(b[6], a[6], rtol=1e-6)  # share of the strength in use
    # a detached state marches its attached links only
    short = np.stack([el.detach(y, 2) for y in ys_elastic.T], axis=1)
    c = tc.march(
        ec.line_geometry,
        2,
        np.ascontiguousarray(short),
        times,
        start[:4],
        np.zeros(4),
        np.zeros(4),
        np.zeros(4),
        np.empty(0),
        tprm,
        tlinks,
        ret_t,
        ret_f,
        *elastic.kernel,
    )
    assert c[0].shape == (9, 4)
    np.testing.assert_allclose(c[0], b[0][:, :4], rtol=1e-12)


# --- the step the axial waves impose ---------------------------------------------------------------------------


def test_axial_frequencies_of_an_equal_mass_chain():
    """Free–free chain of n+1 equal masses m on n springs k: ω_j = 2 √(k/m) sin(jπ / (2(n+1))), j = 0…n."""
    n, m, k = 12, 2.0, 300.0
    chain = elastic_chain(np.full(n + 1, m), 10.0, k * 10.0, mu=0.0)
    expected = 2 * math.sqrt(k / m) * np.sin(np.arange(n + 1) * math.pi / (2 * (n + 1)))
    np.testing.assert_allclose(el.axial_frequencies(chain), expected, rtol=1e-12, atol=1e-6)


def test_stability_of_the_explicit_methods():
    """RK23's stability polynomial is the cubic Taylor polynomial (imaginary-axis limit √3); RK45's
    (Dormand–Prince 5(4)) Taylor to z⁵ plus z⁶/600 (Hairer, Nørsett & Wanner, Solving ODEs I, sec. II.5)."""
    np.testing.assert_allclose(el.stability_polynomial("RK23"), [1, 1, 1 / 2, 1 / 6], rtol=1e-14)
    np.testing.assert_allclose(
        el.stability_polynomial("RK45"), [1, 1, 1 / 2, 1 / 6, 1 / 24, 1 / 120, 1 / 600], rtol=1e-12
    )
    undamped = elastic_chain(np.full(5, 1.0), 1.0, 100.0)  # ω_max = 2 √100 sin(4π/10)
    omega_max = 20 * math.sin(0.4 * math.pi)
    assert el.stable_step(undamped, "RK23") * omega_max == pytest.approx(math.sqrt(3.0), rel=1e-6)
    damped = elastic_chain(np.full(5, 1.0), 1.0, 100.0, zeta=0.1)
    assert el.stable_step(damped, "RK45") > el.stable_step(undamped, "RK45")
