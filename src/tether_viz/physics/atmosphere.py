"""U.S. Standard Atmosphere 1976 (COESA 1976, NOAA-S/T 76-1562), 0-1000 km geometric altitude.

The model is evaluated once at import (about 0.05-0.1 s) on a uniform 10 m grid and then
read by linear interpolation: a call costs about ten numpy operations whatever the altitudes.
The interpolated values are within 3e-5 of the exact model (worst at the 11 km' lapse-rate kink).

* 0-86 km: seven layers that are linear in molecular-scale temperature versus
  geopotential altitude, hydrostatic pressure with constant molecular weight,
  and the 80-86 km molecular-weight ratio of the report's Table 8 for the
  kinetic temperature.
* 86-1000 km: kinetic temperature in four segments (isothermal, elliptical,
  linear, exponential) and number densities of N2, O, O2, Ar, He and H from the
  report's diffusion / vertical-transport equations, integrated by the
  trapezoidal rule on the same 10 m grid.  Mass density is ``sum(n_i M_i) / N_A``.

For the mean molecular weight ``M`` in the eddy-diffusion term this module uses
``M0`` up to 100 km and, above, ``M_N2`` for O and O2 (whose diffusion background
is N2) and the mean of N2+O+O2 for Ar and He (whose background is that mixture).
That reading reproduces the report's Table VIII number densities to their printed
four figures; implementations differ here, and ``M_N2`` throughout is 2-8 % off,
``M0`` throughout 1-3 % off, between 100 and 1000 km.

Mean free path is ``L = sqrt(2) / (2 pi sigma^2 n)`` with ``n`` the total number
density.  Outside the model range: altitudes below 0 m return the 0 m values
(the simulator stops at the ground); above 1000 km the density is continued
exponentially with the local density scale height at 1000 km, temperature and
composition stay those of 1000 km (so the mean free path grows as ``1/rho``).
NaN altitudes give NaN; no input raises (numpy may warn: 'invalid value in cast' for NaN,
overflow of the mean free path beyond ~1.6e5 km; +inf and |Z| > 9e19 m give meaningless values).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Atmosphere",
    "US1976",
    "Vacuum",
    "atmosphere_model",
    "density",
    "gas_rt",
    "mean_free_path",
    "oxygen_atoms_per_kg",
    "temperature",
    "us1976",
]

FloatArray = NDArray[np.float64]

# --- Report Table 2, category I constants (values per kmol, as in the report) ----------------
_N_A = 6.022169e26  # Avogadro constant [1/kmol], Table 2 cat. I
_R_STAR = 8.31432e3  # universal gas constant R* [J/(kmol K)], Table 2 cat. I
# molecular weights [kg/kmol], Table 2 cat. I / Table 3; M_O and M_H are half of M_O2 and M_H2
_M_N2 = 28.0134
_M_O = 31.9988 / 2.0
_M_O2 = 31.9988
_M_AR = 39.948
_M_HE = 4.0026
_M_H = 2.01594 / 2.0
_M_SPECIES = np.array([_M_N2, _M_O, _M_O2, _M_AR, _M_HE, _M_H])  # order N2, O, O2, Ar, He, H

# --- Report Table 2, category II constants ----------------------------------------------------
_G0 = 9.80665  # sea-level gravity g0 [m/s^2] (= g0' [m^2/(s^2 m')]), Table 2 cat. II
_R0 = 6.356766e6  # effective Earth radius r0 [m], Table 2 cat. II
_P0 = 101325.0  # sea-level pressure P0 [Pa], Table 2 cat. II
_T0 = 288.15  # sea-level temperature T0 [K], Table 2 cat. II
_SIGMA = 3.65e-10  # mean effective collision diameter sigma [m], Table 2 cat. II
_M0 = 28.9644  # sea-level mean molecular weight M0 [kg/kmol], Sec. 1.2.4 (from Table 3)
_X_O2 = 0.209476  # mole fraction of O2 in the well-mixed air below 86 km, Table 3

# --- 0-86 km: Table 4 (geopotential base heights H_b [m'] and gradients L_M,b [K/m']) ---------
_H_B = np.array([0.0, 11.0e3, 20.0e3, 32.0e3, 47.0e3, 51.0e3, 71.0e3, 84.852e3])
_L_MB = np.array([-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3])
# Table 8: M/M0 versus geometric altitude, 80-86 km in 0.5 km steps (1.0 below 80 km)
_Z_MRATIO = np.arange(80.0e3, 86.0e3 + 1.0, 500.0)
_MRATIO = np.array(
    [1.0, 0.999996, 0.999989, 0.999971, 0.999941, 0.999909, 0.999870,
     0.999829, 0.999786, 0.999741, 0.999694, 0.999641, 0.999579]
)  # fmt: skip

# --- 86-1000 km: Table 5 levels Z_7..Z_12 [m] and Table 2 cat. III temperature constants -----
_Z7, _Z8, _Z9, _Z10, _Z11, _Z12 = 86.0e3, 91.0e3, 110.0e3, 120.0e3, 500.0e3, 1000.0e3
# elliptical segment 91-110 km, T = T_c + A sqrt(1 - ((Z - Z_8) / a)^2), Part 1 text (Table 5)
_T_C = 263.1905  # T_c [K]
_ELL_A = -76.3232  # A [K]
_ELL_SCALE = -19.9429e3  # a [m]
_T9 = 240.0  # kinetic temperature at Z_9 = 110 km [K], Table 2 cat. III
_L_K9 = 12.0e-3  # dT/dZ on 110-120 km [K/m], Table 5
_T_INF = 1000.0  # exospheric temperature T_inf [K], Table 2 cat. III
_T10 = _T9 + _L_K9 * (_Z10 - _Z9)  # 360 K at 120 km, continuity of the linear segment
_LAMBDA = _L_K9 / (_T_INF - _T10)  # 1.875e-5 1/m, slope continuity at 120 km (Part 1 text)

# --- 86-1000 km composition: Table 2 cat. III (a_i, b_i, alpha_i also Table 6) --------------
_K7 = 1.2e2  # eddy-diffusion coefficient K on 86-95 km [m^2/s], Table 2 cat. III, eq. (7a)
_Z_K_BREAK, _Z_K_ZERO = 95.0e3, 115.0e3  # K decays from K7 at 95 km to 0 at 115 km, eqs. (7b-c)
# molecular-diffusion D_i = a_i / n_b * (T / 273.15)**b_i, eq. (8); a_i [1/(m s)], b_i [-]
_DIFF_A = {"O": 6.986e20, "O2": 4.863e20, "Ar": 4.487e20, "He": 1.7e21, "H": 3.305e21}
_DIFF_B = {"O": 0.75, "O2": 0.75, "Ar": 0.87, "He": 0.691, "H": 0.5}
_ALPHA = {"O": 0.0, "O2": 0.0, "Ar": 0.0, "He": -0.40, "H": -0.25}  # thermal diffusion, Table 6
# vertical transport v_i/(D_i+K) = Q (Z-U)^2 exp(-W (Z-U)^3) [+ q (u-Z)^2 exp(-w (u-Z)^3)]
# (Part 1 transport term): Q, W [1/m^3], U [m]; used from 86 to 150 km, neglected above
_Q = {"O": -5.809644e-13, "O2": 1.366212e-13, "Ar": 9.434079e-14, "He": -2.457369e-13}
_U = {"O": 56.90311e3, "O2": 86.0e3, "Ar": 86.0e3, "He": 86.0e3}
_W = {"O": 2.706240e-14, "O2": 8.333333e-14, "Ar": 8.333333e-14, "He": 6.666667e-13}
_Q_O_LOW, _U_O_LOW, _W_O_LOW = -3.416248e-12, 97.0e3, 5.008765e-13  # O only, below 97 km
_Z_M_SWITCH = 100.0e3  # mean molecular weight M0 -> species/mixture value above 100 km, Part 1
_Z_TRANSPORT_TOP = 150.0e3  # top of the vertical-transport term and base of H, Part 1 text
# number densities at Z_7 = 86 km [1/m^3]: n_O7 is Table 2 cat. III, the others p. 13 / App. A
_N7 = {"N2": 1.129794e20, "O": 8.6e16, "O2": 3.030898e19, "Ar": 1.351400e18, "He": 7.5817e14}
_N_H11 = 8.0e10  # atomic-hydrogen number density at Z_11 = 500 km [1/m^3], Table 2 cat. III
_PHI_H = 7.2e11  # vertical flux of atomic hydrogen [1/(m^2 s)], Table 2 cat. III

# --- derived layer bases for 0-86 km (Table 4 integrated, eqs. for T_M and P) ------------------
_TM_B = _T0 + np.concatenate(([0.0], np.cumsum(_L_MB * np.diff(_H_B))))
_GMR = _G0 * _M0 / _R_STAR  # hydrostatic constant g0' M0 / R* [K/m']
_P_EXP = np.divide(_GMR, _L_MB, out=np.zeros_like(_L_MB), where=_L_MB != 0.0)


def _layer_base_pressures() -> FloatArray:
    pb = [_P0]
    for b, lapse in enumerate(_L_MB):
        if lapse == 0.0:
            pb.append(pb[-1] * np.exp(-_GMR * (_H_B[b + 1] - _H_B[b]) / _TM_B[b]))
        else:
            pb.append(pb[-1] * (_TM_B[b] / _TM_B[b + 1]) ** _P_EXP[b])
    return np.array(pb)


_P_B = _layer_base_pressures()
_T7 = _TM_B[-1] * _MRATIO[-1]  # 186.8673 K: kinetic temperature at 86 km (Table 8 ratio)
_MFP_FACTOR = np.sqrt(2.0) / (2.0 * np.pi * _SIGMA**2)  # L = factor / n [m^-2], Part 1 text


def _lower_atmosphere(altitude_m: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closed-form 0-86 km model: density [kg/m^3], temperature [K], number density [1/m^3]."""
    z = np.asarray(altitude_m, dtype=np.float64)
    h = _R0 * z / (_R0 + z)  # geopotential altitude [m']
    b = np.clip(np.searchsorted(_H_B, h, side="right") - 1, 0, _L_MB.size - 1)
    dh = h - _H_B[b]
    tm = _TM_B[b] + _L_MB[b] * dh
    p = np.where(
        _L_MB[b] == 0.0,
        _P_B[b] * np.exp(-_GMR * dh / _TM_B[b]),
        _P_B[b] * (_TM_B[b] / tm) ** _P_EXP[b],
    )
    rho = p * _M0 / (_R_STAR * tm)
    t = tm * np.interp(z, _Z_MRATIO, _MRATIO)
    return rho, t, _N_A * p / (_R_STAR * t)


def _cumulative_trapezoid(f: FloatArray, step: float) -> FloatArray:
    out = np.empty_like(f)
    out[0] = 0.0
    np.cumsum(0.5 * step * (f[:-1] + f[1:]), out=out[1:])
    return out


def _upper_profile(step: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Integrate the 86-1000 km model on a uniform grid.

    Parameters
    ----------
    step : float
        Grid spacing [m]; must divide 1000 m so that every segment boundary is a node.

    Returns
    -------
    z, t, dtdz, n : ndarray
        Geometric altitude [m], kinetic temperature [K], its gradient [K/m] and the
        number densities [1/m^3] of N2, O, O2, Ar, He, H (shape ``(6, z.size)``).
    """

    def node(zb: float) -> int:
        return int(round((zb - _Z7) / step))

    z = _Z7 + step * np.arange(node(_Z12) + 1)
    i8, i9, i10, i95, i97 = node(_Z8), node(_Z9), node(_Z10), node(_Z_K_BREAK), node(97.0e3)
    i100, i115, i150, i500 = node(_Z_M_SWITCH), node(_Z_K_ZERO), node(_Z_TRANSPORT_TOP), node(_Z11)

    # kinetic temperature and its gradient, Table 5 segments
    t = np.full_like(z, _T7)
    dtdz = np.zeros_like(z)
    x = (z[i8:i9] - _Z8) / _ELL_SCALE
    root = np.sqrt(1.0 - x * x)
    t[i8:i9] = _T_C + _ELL_A * root
    dtdz[i8:i9] = -(_ELL_A / _ELL_SCALE) * x / root
    t[i9:i10] = _T9 + _L_K9 * (z[i9:i10] - _Z9)
    dtdz[i9:i10] = _L_K9
    ratio = (_R0 + _Z10) / (_R0 + z[i10:])
    decay = np.exp(-_LAMBDA * (z[i10:] - _Z10) * ratio)
    t[i10:] = _T_INF - (_T_INF - _T10) * decay
    dtdz[i10:] = _LAMBDA * (_T_INF - _T10) * ratio**2 * decay

    g_rt = _G0 * (_R0 / (_R0 + z)) ** 2 / (_R_STAR * t)  # g / (R* T) [kmol/(kg m)]
    eddy = np.zeros_like(z)
    eddy[:i95] = _K7
    zk = (z[i95:i115] - _Z_K_BREAK) / 1.0e3  # eq. (7b) is written with Z in km
    eddy[i95:i115] = _K7 * np.exp(1.0 - 400.0 / (400.0 - zk * zk))

    def profile(n7: float, f: FloatArray, jump_100: float) -> FloatArray:
        # n_i = n_i7 (T7 / T) exp(-int_Z7^Z f dZ) by the trapezoidal rule; f steps by jump_100
        # at 100 km (M0 -> the weight above), so the intervals above use its right-hand limit
        integral = _cumulative_trapezoid(f, step)
        integral[i100 + 1 :] += 0.5 * step * jump_100
        return n7 * (_T7 / t) * np.exp(-integral)

    below_100 = z <= _Z_M_SWITCH
    n_n2 = profile(_N7["N2"], np.where(below_100, _M0, _M_N2) * g_rt, (_M_N2 - _M0) * g_rt[i100])

    def diffusing(species: str, mass: float, n_bkg: FloatArray, m_bkg_above: FloatArray | float) -> FloatArray:
        # report eq. (36): f = g/(R*T) D/(D+K) (M_i + M K/D + alpha_i R* dT/dZ / g) + v_i/(D+K)
        diff = _DIFF_A[species] / n_bkg * (t / 273.15) ** _DIFF_B[species]
        m_bkg = np.where(below_100, _M0, m_bkg_above)
        alpha_term = _ALPHA[species] * dtdz / t * diff
        f = (g_rt * (diff * mass + eddy * m_bkg) + alpha_term) / (diff + eddy)
        m_step = np.broadcast_to(m_bkg_above, z.shape)[i100] - _M0
        jump_100 = g_rt[i100] * eddy[i100] * m_step / (diff[i100] + eddy[i100])
        dz = z[: i150 + 1] - _U[species]
        f[: i150 + 1] += _Q[species] * dz**2 * np.exp(-_W[species] * dz**3)
        if species == "O":
            du = _U_O_LOW - z[: i97 + 1]
            f[: i97 + 1] += _Q_O_LOW * du**2 * np.exp(-_W_O_LOW * du**3)
        return profile(_N7[species], f, jump_100)

    n_o = diffusing("O", _M_O, n_n2, _M_N2)
    n_o2 = diffusing("O2", _M_O2, n_n2, _M_N2)
    n_mix = n_n2 + n_o + n_o2
    m_mix = (n_n2 * _M_N2 + n_o * _M_O + n_o2 * _M_O2) / n_mix
    n_ar = diffusing("Ar", _M_AR, n_mix, m_mix)
    n_he = diffusing("He", _M_HE, n_mix, m_mix)

    # atomic hydrogen (report Part 1): with tau = int_Z11^Z M_H g / (R* T) dZ,
    # n_H = [n_H11 - int_Z11^Z phi / D_H (T / T11)^(1+alpha) e^tau dZ] (T11 / T)^(1+alpha) e^-tau
    # on 150-500 km (upward flux phi), and diffusive equilibrium (no flux term) above Z11 = 500 km
    t_h = t[i150:]
    tau = _cumulative_trapezoid(_M_H * g_rt[i150:], step)
    tau -= tau[i500 - i150]
    temp_ratio = (t_h / t[i500]) ** (1.0 + _ALPHA["H"])
    n_bkg = (n_mix + n_ar + n_he)[i150:]
    diff_h = _DIFF_A["H"] / n_bkg * (t_h / 273.15) ** _DIFF_B["H"]
    flux = _cumulative_trapezoid(_PHI_H / diff_h * temp_ratio * np.exp(tau), step)
    flux -= flux[i500 - i150]
    flux[i500 - i150 :] = 0.0
    n_h = np.zeros_like(z)
    n_h[i150:] = (_N_H11 - flux) / temp_ratio * np.exp(-tau)

    return z, t, dtdz, np.stack([n_n2, n_o, n_o2, n_ar, n_he, n_h])


_STEP = 10.0  # table spacing [m]; also the integration step above 86 km


def _build_table() -> tuple[FloatArray, FloatArray]:
    """Interpolation lines per node: rows ``ln rho, ln L, T, oxygen`` equal ``a[:, k] + b[:, k] * u``, ``oxygen``
    being the oxygen atoms, free or bound in O2, per kilogram of air (1/kg; the fibre oxidation of
    ``tether_heating``).

    ``u = Z / _STEP``; column ``k`` holds the chord from node ``k`` to ``k + 1``, and the last
    column the continuation beyond 1000 km (local density scale height, frozen temperature
    and composition, so ``ln L`` falls as ``ln rho`` rises).
    """
    z_low = _STEP * np.arange(int(round(_Z7 / _STEP)))
    rho_low, t_low, n_low = _lower_atmosphere(z_low)
    _, t_up, dtdz_up, n_up = _upper_profile(_STEP)
    mass = _M_SPECIES @ n_up  # sum n_i M_i [kg/(kmol m^3)]
    rho = np.concatenate((rho_low, mass / _N_A))
    n = np.concatenate((n_low, n_up.sum(axis=0)))
    oxygen = np.concatenate((2.0 * _X_O2 * n_low / rho_low, (n_up[1] + 2.0 * n_up[2]) / rho[z_low.size :]))
    values = np.stack((np.log(rho), np.log(_MFP_FACTOR / n), np.concatenate((t_low, t_up)), oxygen))
    # d ln n_i / dZ at 1000 km (K = 0, no transport): -(1 + alpha_i) T'/T - M_i g / (R* T)
    alpha = np.array([0.0, 0.0, 0.0, 0.0, _ALPHA["He"], _ALPHA["H"]])
    g_top = _G0 * (_R0 / (_R0 + _Z12)) ** 2
    dln_n = -(1.0 + alpha) * dtdz_up[-1] / t_up[-1] - _M_SPECIES * g_top / (_R_STAR * t_up[-1])
    dln_rho = (_M_SPECIES * n_up[:, -1]) @ dln_n / mass[-1]
    beyond = np.array([[dln_rho], [-dln_rho], [0.0], [0.0]]) * _STEP
    slopes = np.hstack((np.diff(values, axis=1), beyond))
    intercepts = values - slopes * np.arange(values.shape[1])
    return np.ascontiguousarray(intercepts), np.ascontiguousarray(slopes)


_INTERCEPT, _SLOPE = _build_table()
_INV_STEP = 1.0 / _STEP

GAS_FACTOR = _R_STAR / _N_A * _MFP_FACTOR
"""k_B √2 / (2π σ²) (J/K m²): the gas's R T = p / ρ = n k_B T / ρ is GAS_FACTOR · T / (ρ L), since L = √2 / (2π σ²
n)."""


def gas_rt(density: ArrayLike, temperature: ArrayLike, mean_free_path: ArrayLike) -> FloatArray:
    """R T = p / ρ of the gas (m²/s²) from density (kg/m^3), kinetic temperature (K) and mean free path (m).

    >>> rho, t, mfp = us1976(0.0)
    >>> print(f"{gas_rt(rho, t, mfp) / t:.2f}")
    287.05
    """
    return GAS_FACTOR * np.asarray(temperature) / (np.asarray(density) * np.asarray(mean_free_path))


def us1976(altitude_m: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(density kg/m^3, temperature K, mean free path m) at geometric altitude(s) in metres.

    Parameters
    ----------
    altitude_m : float or array_like
        Geometric altitude above sea level [m]. Below 0 m the 0 m values are
        returned; above 1000 km see the module docstring.

    Returns
    -------
    density, temperature, mean_free_path : ndarray
        Arrays of the input's shape: mass density [kg/m^3], kinetic
        temperature [K] and mean free path [m].

    Examples
    --------
    >>> rho, t, mfp = us1976([0.0, 200e3])
    >>> print(f"{rho[0]:.4f} {t[0]:.2f} {mfp[0]:.4e}")
    1.2250 288.15 6.6332e-08
    >>> print(f"{rho[1]:.3e} {t[1]:.2f}")
    2.541e-10 854.56
    """
    u = np.maximum(np.multiply(altitude_m, _INV_STEP), 0.0)
    i = u.astype(np.intp)  # floor for u >= 0; 'clip' below sends u beyond 1000 km to the last line
    val = _SLOPE[:3].take(i, axis=1, mode="clip")
    val *= u
    val += _INTERCEPT[:3].take(i, axis=1, mode="clip")
    e = np.exp(val[:2])
    return e[0, ...], val[2, ...], e[1, ...]


def oxygen_atoms_per_kg(altitude_m: ArrayLike) -> FloatArray:
    """Oxygen atoms, free (O) or bound (O2), per kilogram of air (1/kg) at geometric altitude(s) [m]: the
    well-mixed O2 of Table 3 below 86 km, (n_O + 2 n_O2) / rho of the diffusion model above.

    >>> print(f"{oxygen_atoms_per_kg(50e3):.4e}")
    8.7107e+24
    """
    u = np.maximum(np.multiply(altitude_m, _INV_STEP), 0.0)
    i = u.astype(np.intp)
    return _SLOPE[3].take(i, mode="clip") * u + _INTERCEPT[3].take(i, mode="clip")


def density(altitude_m: ArrayLike) -> FloatArray:
    """Mass density [kg/m^3] at geometric altitude(s) [m]; see :func:`us1976`.

    >>> print(f"{density(100e3):.3e}")
    5.604e-07
    """
    return us1976(altitude_m)[0]


def temperature(altitude_m: ArrayLike) -> FloatArray:
    """Kinetic temperature [K] at geometric altitude(s) [m]; see :func:`us1976`.

    >>> print(f"{temperature(11e3):.3f}")
    216.774
    """
    return us1976(altitude_m)[1]


def mean_free_path(altitude_m: ArrayLike) -> FloatArray:
    """Mean free path [m] at geometric altitude(s) [m]; see :func:`us1976`.

    >>> print(f"{mean_free_path(100e3):.4f}")
    0.1421
    """
    return us1976(altitude_m)[2]


class Atmosphere(Protocol):
    """An atmosphere model: ``properties(altitude_m) -> (density, temperature, mean_free_path)``."""

    def properties(self, altitude_m: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Density [kg/m^3], temperature [K] and mean free path [m] at altitude(s) [m]."""
        ...


@dataclass(frozen=True)
class US1976:
    """The U.S. Standard Atmosphere 1976, 0-1000 km (see :func:`us1976`).

    >>> rho, t, mfp = US1976().properties(0.0)
    >>> print(f"{rho:.4f}")
    1.2250
    """

    def properties(self, altitude_m: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Density [kg/m^3], temperature [K] and mean free path [m] at altitude(s) [m]."""
        return us1976(altitude_m)

    def lookup_table(self):
        """(intercepts, slopes, 1/step, density factor, vacuum) of the interpolation lines, for compiled code."""
        return _INTERCEPT, _SLOPE, _INV_STEP, 1.0, False


@dataclass(frozen=True)
class Vacuum:
    """No atmosphere: density 0 kg/m^3, temperature 0 K, infinite mean free path.

    >>> Vacuum().properties([1.0, 2.0])
    (array([0., 0.]), array([0., 0.]), array([inf, inf]))
    """

    def properties(self, altitude_m: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Zeros for density [kg/m^3] and temperature [K], ``inf`` mean free path [m]."""
        shape = np.shape(altitude_m)
        return np.zeros(shape), np.zeros(shape), np.full(shape, np.inf)

    def lookup_table(self):
        """A table that compiled code reads as vacuum (see US1976.lookup_table)."""
        return _INTERCEPT, _SLOPE, _INV_STEP, 1.0, True


_MODELS: dict[str, type[US1976] | type[Vacuum]] = {"us1976": US1976, "none": Vacuum}


@dataclass(frozen=True)
class Scaled:
    """Another model with its density multiplied by ``factor`` (a dispersion of the atmosphere).

    The number density scales with the mass density, so the mean free path scales by 1/factor.

    >>> rho, _, mfp = Scaled(US1976(), 2.0).properties(0.0)
    >>> print(f"{rho:.3f} {mfp:.4e}")
    2.450 3.3166e-08
    """

    model: object
    factor: float

    def properties(self, altitude_m: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Density [kg/m^3], temperature [K] and mean free path [m] at altitude(s) [m]."""
        rho, t, mfp = self.model.properties(altitude_m)
        return rho * self.factor, t, mfp / self.factor

    def lookup_table(self):
        """The scaled model's table with the density factor applied (see US1976.lookup_table)."""
        intercept, slope, inv_step, factor, vacuum = self.model.lookup_table()
        return intercept, slope, inv_step, factor * self.factor, vacuum


def atmosphere_model(name: str, density_scale: float = 1.0) -> US1976 | Vacuum | Scaled:
    """Atmosphere model by name: ``"us1976"`` or ``"none"`` (vacuum), its density scaled by ``density_scale``.

    >>> atmosphere_model("none")
    Vacuum()
    """
    try:
        model = _MODELS[name]()
        return model if density_scale == 1.0 else Scaled(model, density_scale)
    except KeyError:
        allowed = ", ".join(repr(k) for k in _MODELS)
        raise ValueError(f"unknown atmosphere model {name!r}; allowed: {allowed}") from None
