"""The tether's temperature march and link loads, compiled with numba (equations: ``tether_heating``).

``march`` takes the chain's states at a few times inside one integrator step and advances every drag
point's temperature across them by the implicit trapezoidal rule (Newton on the T⁴ term), so that the
heat stored equals the heat absorbed minus the heat radiated to round-off. At every time it also
evaluates the equations of motion (``chain_compiled.evaluate``) for the links' loads. Tested equal to
the numpy formulas of ``tether_heating`` in tests/test_tether_heating.py.
"""

import math
from typing import NamedTuple

import numba
import numpy as np
from numba import njit
from numba.core.types import CompileResultWAP

from tether_viz.constants import STEFAN_BOLTZMANN_W_M2K4
from tether_viz.physics.aero import _OFFSET, _SLOPE
from tether_viz.physics.atmosphere_compiled import density_mean_free_path, table_line
from tether_viz.physics.tether_heating import OXIDATION_RAMP_K

_SQRT_HALF_PI = math.sqrt(math.pi / 2.0)
_HALF_SQRT_PI = 0.5 * math.sqrt(math.pi)


@njit(cache=True, inline="always")
def _bridging(knudsen):
    """Φ(Kn) of eq. (A2), from the drag coefficient's constants (C_D = C_mid + half-span · erf(...))."""
    return 0.5 + 0.5 * math.erf(_SLOPE * math.log(knudsen) - _OFFSET)


# Abramowitz & Stegun's polynomials, laid out as printed:
# fmt: off
@njit(cache=True, inline="always")
def _i0e(x):
    """e^{-x} I₀(x), x ≥ 0; Abramowitz & Stegun 9.8.1-9.8.2 (relative error < 5e-7)."""
    if x < 3.75:
        t = (x / 3.75) ** 2
        return math.exp(-x) * (1.0 + t * (3.5156229 + t * (3.0899424 + t * (1.2067492 + t * (
            0.2659732 + t * (0.0360768 + t * 0.0045813))))))
    t = 3.75 / x
    return (0.39894228 + t * (0.01328592 + t * (0.00225319 + t * (-0.00157565 + t * (0.00916281 + t * (
        -0.02057706 + t * (0.02635537 + t * (-0.01647633 + t * 0.00392377)))))))) / math.sqrt(x)


@njit(cache=True, inline="always")
def _i1e(x):
    """e^{-x} I₁(x), x ≥ 0; Abramowitz & Stegun 9.8.3-9.8.4 (relative error < 6e-7)."""
    if x < 3.75:
        t = (x / 3.75) ** 2
        return math.exp(-x) * x * (0.5 + t * (0.87890594 + t * (0.51498869 + t * (0.15084934 + t * (
            0.02658733 + t * (0.00301532 + t * 0.00032411))))))
    t = 3.75 / x
    return (0.39894228 + t * (-0.03988024 + t * (-0.00362018 + t * (0.00163801 + t * (-0.01031555 + t * (
        0.02282967 + t * (-0.02895312 + t * (0.01787654 - t * 0.00420059)))))))) / math.sqrt(x)
# fmt: on


@njit(cache=True)
def point_heating(rho, mfp, gas_t, gas_rt, speed, sin_psi, diameter, accommodation, gamma, lees_k):
    """Heat input per unit length q' = q_a − q_b T_w (W/m) at one point: returns (q_a, q_b)."""
    if rho <= 0.0 or speed <= 0.0:
        return 0.0, 0.0
    phi = _bridging(mfp / diameter)
    s2 = speed * speed / (2.0 * gas_rt)
    a2 = s2 * sin_psi * sin_psi
    x = 0.5 * a2
    i0, i1 = _i0e(x), _i1e(x)
    shape = i0 + a2 * (i0 + i1)
    scale = accommodation * diameter * rho * gas_rt * math.sqrt(gas_rt) * _SQRT_HALF_PI
    fm_a = scale * ((s2 + gamma / (gamma - 1.0)) * shape - 0.5 * i0)
    fm_b = scale * (gamma + 1.0) / (2.0 * (gamma - 1.0)) * shape / gas_t
    cont = lees_k * math.sqrt(rho) * speed * speed * speed * abs(sin_psi) * math.sqrt(abs(sin_psi))
    cont = min(cont, fm_a - fm_b * gas_t)  # capped at the free-molecular input at the gas temperature
    return (1.0 - phi) * cont + phi * fm_a, phi * fm_b


@njit(cache=True)
def point_air_flux(rho, mfp, gas_rt, speed, sin_psi, diameter, lees_k):
    """Mass of air reaching a point's surface per unit length and time (kg/(m s)), bridged like its heating:
    the free-molecular flux and, in continuum flow, the heating's by the Reynolds analogy (``tether_heating``)."""
    if rho <= 0.0 or speed <= 0.0:
        return 0.0
    phi = _bridging(mfp / diameter)
    a2 = speed * speed / (2.0 * gas_rt) * sin_psi * sin_psi
    x = 0.5 * a2
    i0, i1 = _i0e(x), _i1e(x)
    fm = rho * diameter * math.sqrt(2.0 * gas_rt) * _HALF_SQRT_PI * (i0 + a2 * (i0 + i1))
    cont = min(lees_k * math.sqrt(rho) * speed * abs(sin_psi) * math.sqrt(abs(sin_psi)) * 2.0, fm)
    return (1.0 - phi) * cont + phi * fm


@njit(cache=True, inline="always")
def reacting_share(temperature, onset):
    """The share of the oxygen atoms arriving that burn the fibre at its temperature (K): 0 below the onset, 1 from
    ``OXIDATION_RAMP_K`` above it (``tether_heating.reacting_share``)."""
    return min(max((temperature - onset) / OXIDATION_RAMP_K, 0.0), 1.0)


class TetherScalars(NamedTuple):
    """The tether's scalars of ``march``, its ``tprm`` (SI)."""

    emissivity: float
    environment: float  # T_env (K)
    accommodation: float  # thermal accommodation coefficient
    gamma: float  # ratio of specific heats of the air
    gas_factor: float  # k_B √2 / (2π σ²): R T = gas_factor T / (ρ L)
    strength: float  # cold tensile strength (Pa)
    max_temperature: float  # the fibre's limit (K)
    oxidation_onset: float  # above it the fibre burns in the air's oxygen (K; inf: it does not)
    fibre_atoms: float  # the fibre's atoms per m³, one burnt away by each oxygen atom that reacts (1/m³)
    reaction_heat: float  # heat given to the fibre per oxygen atom that reacts (J)


PARAMETERS = TetherScalars._fields
LINK_ROWS = ("heat_capacity", "diameter", "lees_k", "area")
"""The rows of ``march``'s per-link table ``tlinks``."""


_GEOMETRY = {}


def march(
    geometry, links: int, ys, times, temp0, absorbed0, radiated0, recession0, first, tprm, tlinks, ret_t, ret_f, *kernel
):
    """The tether march of a line of ``links`` attached links (``march_line``), the model's ``geometry`` being its
    compiled ``line_geometry`` (``rigid_chain_compiled`` or ``elastic_compiled``): it gives each time's tensions,
    loads and drag points, the march does the rest, the same for both lines. The geometry is called through its
    address (numba's ``CompileResultWAP``), compiled once for the model's kernel."""
    sig = (
        numba.typeof(np.empty(1)),
        numba.intp,
        numba.intp,
        *(numba.typeof(np.empty((1, 1))),) * 2,
        *(numba.typeof(np.empty(1)),) * 3,
        *(numba.typeof(a) for a in kernel),
    )
    if (geometry, sig) not in _GEOMETRY:
        geometry.compile(sig)
        _GEOMETRY[geometry, sig] = CompileResultWAP(geometry.overloads[sig])
    return march_line(
        _GEOMETRY[geometry, sig],
        links,
        ys,
        times,
        temp0,
        absorbed0,
        radiated0,
        recession0,
        first,
        tprm,
        tlinks,
        ret_t,
        ret_f,
        *kernel,
    )


@njit(cache=True)
def march_line(
    geometry,
    n,
    ys,
    times,
    temp0,
    absorbed0,
    radiated0,
    recession0,
    first,
    tprm,
    tlinks,
    ret_t,
    ret_f,
    prm,
    masses,
    quad_s,
    quad_w,
    intercept,
    slope,
    links,
):
    """Advance the drag points' temperatures of a line of n links over the states ys (n_y, n_t) at times
    (n_t,); ``geometry``: the model's ``line_geometry`` as a first-class function (``march``).

    temp0, absorbed0, radiated0, recession0: (N·P,) temperature (K), heat absorbed / radiated per unit length (J/m)
    and diameter burnt away (m) at times[0]. first: (3 N·P + 2 N,) the heat input coefficients q_a, q_b and the
    recession rate (m/s) of every point and the tension and load of every link at times[0] when known (the last row
    of the previous march), or empty to evaluate them. tprm: the tether's scalars named in PARAMETERS: environment
    T_env (K); gas_factor k_B √2 / (2π σ²), so that R T = gas_factor T / (ρ L). tlinks (LINK_ROWS, N): each link's
    heat capacity ρ c A (J/m K), diameter (m), continuum heating coefficient and strength section (m², at its
    thinnest). The strength retention curve is (ret_t, ret_f); the rest is the model's kernel
    (``rigid_chain.Kernel``). Returns (temperature, absorbed, radiated) as (n_t, N·P) and, per link (n_t, N): its
    tension (N), the load at its inner end (|T u + the drag share it hands to its inner node|, N; 0 when the link
    pushes), its hottest point (K) and the share of its strength at that temperature in use (inf once it has none).
    Then stats: [largest tension, attachment load (link 1), load, finite share in use, temperature; the time index
    and the point of that temperature; the first time index at which a link's load passes its strength or its
    temperature max_temperature (-1: none)], counting times[0] only when ``first`` is empty; then ``first`` for a
    march that starts at times[-1]; last, the points' diameter burnt away (m, (n_t, N·P); zero unless the fibre
    oxidises, ``oxidation_onset`` finite).
    """
    emissivity, environment = tprm.emissivity, tprm.environment
    strength, max_temperature = tprm.strength, tprm.max_temperature
    inv_step, scale, vacuum = prm.inv_step, prm.scale, prm.vacuum != 0.0
    n_p = quad_s.shape[0]
    n_t = times.shape[0]
    temp, absorbed, radiated, load, tensions, hottest, use, stats, qa, qb = allocate(n_t, n, n_p)
    recession, rate = np.zeros((n_t, n * n_p)), np.zeros(n * n_p)
    altitude, speed, sin_psi = np.empty(n * n_p), np.empty(n * n_p), np.empty(n * n_p)
    rad_k = np.empty(n)  # each link's radiating factor ε σ π d (W/m K⁴)
    for j in range(n):
        rad_k[j] = emissivity * STEFAN_BOLTZMANN_W_M2K4 * math.pi * tlinks[1, j]
    env4 = environment**4
    known = first.shape[0] > 0
    for i in range(n_t):
        counted = i > 0 or not known  # a march's first row, when known, is the previous march's last
        if not counted:
            carry_first(first, temp0, absorbed0, radiated0, temp, absorbed, radiated, qa, qb, tensions, load, n, n_p)
            recession[0, :] = recession0
            rate[:] = first[2 * n * n_p : 3 * n * n_p]
        else:
            geometry(
                column(ys, i),
                i,
                n,
                tensions,
                load,
                altitude,
                speed,
                sin_psi,
                prm,
                masses,
                quad_s,
                quad_w,
                intercept,
                slope,
                links,
            )
            for m in range(n * n_p):
                j = m // n_p
                march_point(
                    i,
                    m,
                    altitude[m],
                    speed[m],
                    sin_psi[m],
                    times,
                    temp0,
                    absorbed0,
                    radiated0,
                    recession0,
                    temp,
                    absorbed,
                    radiated,
                    recession,
                    qa,
                    qb,
                    rate,
                    tprm,
                    tlinks[0, j],
                    tlinks[1, j],
                    tlinks[2, j],
                    rad_k[j],
                    env4,
                    intercept,
                    slope,
                    inv_step,
                    scale,
                    vacuum,
                )
        link_rows(
            i,
            counted,
            temp,
            load,
            tensions,
            hottest,
            use,
            stats,
            n,
            n_p,
            ret_t,
            ret_f,
            strength,
            tlinks[3],
            max_temperature,
            recession,
        )
    return (
        temp,
        absorbed,
        radiated,
        tensions,
        load,
        hottest,
        use,
        stats,
        last_row(qa, qb, rate, tensions, load),
        recession,
    )


@njit(cache=True, inline="always")
def march_point(
    i,
    m,
    altitude,
    speed,
    sin_psi,
    times,
    temp0,
    absorbed0,
    radiated0,
    recession0,
    temp,
    absorbed,
    radiated,
    recession,
    qa,
    qb,
    rate,
    tprm,
    heat_capacity,
    diameter,
    lees_k,
    rad_k,
    env4,
    intercept,
    slope,
    inv_step,
    scale,
    vacuum,
):
    """Drag point m at times[i]: the air at its altitude (m) from the atmosphere's table, its heat input at the
    wind speed (m/s) and sin ψ there (``point_heating``), its temperature marched from times[i-1]
    (``advance_point``; at i = 0 the values given); its heat input coefficients are kept in qa, qb. A fibre that
    oxidises burns at the oxygen flux times its reacting share at times[i-1] (``point_air_flux``, heat of reaction
    included), on its diameter at times[i-1]; the diameter lost is marched by the trapezoidal rule (rates in rate)."""
    accommodation, gamma, gas_factor = tprm.accommodation, tprm.gamma, tprm.gas_factor
    rho, mfp = density_mean_free_path(altitude, intercept, slope, inv_step, scale, vacuum)
    gas_t = oxygen = 0.0
    if not vacuum:
        u, k = table_line(altitude, inv_step, intercept.shape[1])
        gas_t = intercept[2, k] + slope[2, k] * u
        oxygen = intercept[3, k] + slope[3, k] * u
    gas_rt = gas_factor * gas_t / (rho * mfp) if rho > 0.0 else 1.0
    lost, full = recession0[m] if i == 0 else recession[i - 1, m], diameter
    if lost >= diameter:  # burnt through: nothing left to heat or burn
        hold_point(i, m, temp0, absorbed0, radiated0, temp, absorbed, radiated, recession, qa, qb, rate, lost)
        return
    if lost > 0.0:  # the point as it is now: heating ∝ d (free-molecular) or √d, radiation ∝ d, storage ∝ d²
        shrink = (diameter - lost) / diameter
        diameter, lees_k = diameter * shrink, lees_k * math.sqrt(shrink)
        heat_capacity, rad_k = heat_capacity * shrink * shrink, rad_k * shrink
    q_a, q_b = point_heating(rho, mfp, gas_t, gas_rt, speed, sin_psi, diameter, accommodation, gamma, lees_k)
    burning = 0.0
    if tprm.oxidation_onset < math.inf:
        share = reacting_share(temp0[m] if i == 0 else temp[i - 1, m], tprm.oxidation_onset)
        if share > 0.0:
            atoms = share * oxygen * point_air_flux(rho, mfp, gas_rt, speed, sin_psi, diameter, lees_k)
            q_a += atoms * tprm.reaction_heat
            burning = 2.0 * atoms / (math.pi * diameter * tprm.fibre_atoms)  # d(πd²/4)/dt = −atoms / fibre_atoms
    if i == 0:
        temp[0, m], absorbed[0, m], radiated[0, m] = temp0[m], absorbed0[m], radiated0[m]
        recession[0, m] = recession0[m]
    else:
        advance_point(i, m, times, temp, absorbed, radiated, qa[m], qb[m], q_a, q_b, heat_capacity, rad_k, env4)
        recession[i, m] = min(lost + 0.5 * (times[i] - times[i - 1]) * (rate[m] + burning), full)
    qa[m], qb[m], rate[m] = q_a, q_b, burning


@njit(cache=True, inline="always")
def hold_point(i, m, temp0, absorbed0, radiated0, temp, absorbed, radiated, recession, qa, qb, rate, lost):
    """Point m at times[i] once burnt through: its last temperature and heat, no heat input, no burning."""
    if i == 0:
        temp[0, m], absorbed[0, m], radiated[0, m] = temp0[m], absorbed0[m], radiated0[m]
    else:
        temp[i, m], absorbed[i, m], radiated[i, m] = temp[i - 1, m], absorbed[i - 1, m], radiated[i - 1, m]
    recession[i, m] = lost
    qa[m], qb[m], rate[m] = 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def allocate(n_t, n, n_p):
    """The march's outputs for n_t times, n links of n_p points: (temp, absorbed, radiated) (n_t, n·n_p), (load,
    tensions, hottest, use) (n_t, n), stats (8,) and the heat-input coefficients q_a, q_b (n·n_p,)."""
    stats = np.zeros(8)
    stats[4], stats[7] = -math.inf, -1.0
    return (
        np.empty((n_t, n * n_p)),
        np.empty((n_t, n * n_p)),
        np.empty((n_t, n * n_p)),
        np.empty((n_t, n)),
        np.empty((n_t, n)),
        np.empty((n_t, n)),
        np.empty((n_t, n)),
        stats,
        np.empty(n * n_p),
        np.empty(n * n_p),
    )


@njit(cache=True, inline="always")
def column(ys, i):
    """ys[:, i] as a new contiguous array (a loop: cheaper to compile than np.ascontiguousarray)."""
    y = np.empty(ys.shape[0])
    for k in range(ys.shape[0]):
        y[k] = ys[k, i]
    return y


@njit(cache=True, inline="always")
def last_row(qa, qb, rate, tensions, load):
    """The march's ``last``: q_a, q_b and the recession rate (n·n_p,) of every point, then the last row's tension
    and load (n,)."""
    n_q, n = qa.shape[0], tensions.shape[1]
    last = np.empty(3 * n_q + 2 * n)
    for m in range(n_q):
        last[m], last[n_q + m], last[2 * n_q + m] = qa[m], qb[m], rate[m]
    for j in range(n):
        last[3 * n_q + j], last[3 * n_q + n + j] = tensions[-1, j], load[-1, j]
    return last


@njit(cache=True, inline="always")
def carry_first(first, temp0, absorbed0, radiated0, temp, absorbed, radiated, qa, qb, tensions, load, n, n_p):
    """Row 0 of a march from the previous march's last row (``first``: q_a, q_b, rate, tension, load) and the
    state."""
    for m in range(n * n_p):
        temp[0, m], absorbed[0, m], radiated[0, m] = temp0[m], absorbed0[m], radiated0[m]
        qa[m], qb[m] = first[m], first[n * n_p + m]
    for j in range(n):
        tensions[0, j], load[0, j] = first[3 * n * n_p + j], first[3 * n * n_p + n + j]


@njit(cache=True, inline="always")
def advance_point(i, m, times, temp, absorbed, radiated, qa0, qb0, q_a, q_b, heat_capacity, rad_k, env4):
    """One implicit trapezoidal step of point m from times[i-1] to times[i]: C (T1 − T0) / h = ½ (f(T0) + f(T1)),
    f(T) = q_a − q_b T − ε σ π d (T⁴ − T_env⁴) (Newton on T1); the heat absorbed and radiated by the same rule."""
    h = times[i] - times[i - 1]
    t0 = temp[i - 1, m]
    f0_in = qa0 - qb0 * t0
    f0_out = rad_k * (t0**4 - env4)
    t1 = t0
    for _ in range(50):
        res = heat_capacity * (t1 - t0) / h - 0.5 * (f0_in - f0_out + q_a - q_b * t1 - rad_k * (t1**4 - env4))
        step = res / (heat_capacity / h + 0.5 * (q_b + 4.0 * rad_k * t1**3))
        t1 -= step
        if abs(step) <= 1e-12 * t1:
            break
    temp[i, m] = t1
    absorbed[i, m] = absorbed[i - 1, m] + 0.5 * h * (f0_in + q_a - q_b * t1)
    radiated[i, m] = radiated[i - 1, m] + 0.5 * h * (f0_out + rad_k * (t1**4 - env4))


@njit(cache=True, inline="always")
def link_rows(
    i,
    counted,
    temp,
    load,
    tensions,
    hottest,
    use,
    stats,
    n,
    n_p,
    ret_t,
    ret_f,
    strength,
    area,
    max_temperature,
    recession,
):
    """Row i of each link's hottest point and strength in use, and, if counted, the march's running stats (see
    ``march``)."""
    _link_state(i, temp, load, hottest, use, n, n_p, ret_t, ret_f, strength, area, recession)
    if not counted:
        return
    for j in range(n):
        stats[0] = max(stats[0], tensions[i, j])
        stats[2] = max(stats[2], load[i, j])
        if use[i, j] < math.inf:
            stats[3] = max(stats[3], use[i, j])
        if stats[7] < 0 and (use[i, j] >= 1.0 or hottest[i, j] >= max_temperature):
            stats[7] = i
    if n:
        stats[1] = max(stats[1], load[i, 0])
    for m in range(n * n_p):
        if temp[i, m] > stats[4]:
            stats[4], stats[5], stats[6] = temp[i, m], i, m


@njit(cache=True, inline="always")
def _interp(x, xp, fp):
    """np.interp(x, xp, fp) for one x (xp increasing; the end values beyond them, NaN at NaN), without the
    array call's overhead (it was a fifth of the march's time)."""
    if x != x:
        return math.nan
    if x <= xp[0]:
        return fp[0]
    last = xp.shape[0] - 1
    if x >= xp[last]:
        return fp[last]
    i = 1
    while xp[i] < x:
        i += 1
    slope = (fp[i] - fp[i - 1]) / (xp[i] - xp[i - 1])
    return slope * (x - xp[i - 1]) + fp[i - 1]


@njit(cache=True, inline="always")
def _link_state(i, temp, load, hottest, use, n, n_p, ret_t, ret_f, strength, area, recession):
    """Fill row i of hottest (each link's hottest point) and use (load over the strength left there: its section at
    its thinnest, less the most diameter any of its points has burnt away)."""
    for j in range(n):
        hot = temp[i, j * n_p]
        lost = recession[i, j * n_p]
        for p in range(1, n_p):
            hot = max(hot, temp[i, j * n_p + p])
            lost = max(lost, recession[i, j * n_p + p])
        hottest[i, j] = hot
        section = area[j]
        if lost > 0.0:
            left = max(math.sqrt(4.0 * section / math.pi) - lost, 0.0)
            section = 0.25 * math.pi * left * left
        frac = _interp(hot, ret_t, ret_f)
        use[i, j] = load[i, j] / (strength * frac * section) if frac > 0.0 and section > 0.0 else math.inf
