"""NRLMSIS (via pymsis) tabulated in the U.S. 1976 table layout, for one time and place at a time.

NRLMSIS depends on time, latitude, longitude and solar / geomagnetic activity; the simulator's
compiled kernels read only a 1-D table of interpolation lines versus altitude
(:meth:`tether_viz.physics.atmosphere.US1976.lookup_table`).  :class:`Msis` therefore holds
one vertical profile, computed by one vectorised ``pymsis.calculate`` call for all nodes at the
epoch plus ``t_s`` and at (``latitude_deg``, ``longitude_deg``); :meth:`Msis.at` returns a copy
for another time and place, which is how a trajectory refreshes the table.

* Nodes every ``STEP_M`` = 250 m from 0 to 1000 km (4001 nodes).  Rows ``ln rho``, ``ln L``, ``T``
  and the oxygen atoms per kilogram of air (O, anomalous O and twice O2, for the fibre oxidation of
  ``tether_heating``) are linear between nodes.  Measured against pymsis between nodes: within 2.5e-4 in density,
  mean free path and temperature (worst in the polar surface inversion below 250 m and at the
  tropopause; 6e-5 above 20 km); 500 m nodes give 9.4e-4, 1 km nodes 2e-3.
* Mean free path ``L = sqrt(2) / (2 pi sigma^2 n)`` with the U.S. 1976 collision diameter
  sigma = 3.65e-10 m (COESA 1976 Table 2) and ``n`` the sum of the number densities NRLMSIS gives
  (N2, O2, O, He, H, Ar, N, anomalous O, NO; NaN, i.e. not modelled at that height, counts 0).
* Below 0 m the 0 m values; above 1000 km the last line continues with the density's slope at
  1000 km, frozen temperature and composition (so ``ln L`` falls as ``ln rho`` rises), as U.S. 1976.
* pymsis returns single precision (relative round-off ~6e-8); the table is built from those
  values in double precision, so it reproduces them at the nodes to ~1e-14.
* Altitude: pymsis takes geodetic altitude above the WGS84 ellipsoid and geodetic latitude.  The
  simulator reads the table at the altitude of its ``[earth] shape`` (``frames.Earth``) with offset 0:
  ``|r| - R`` and the geocentric latitude on the sphere (the model's heights and latitudes taken as the
  sphere's own), the geodetic height and latitude on ``"wgs84"``.  ``altitude_offset_m`` shifts the
  table: its altitude ``z`` reads NRLMSIS at geodetic ``z + altitude_offset_m`` (clipped at 0);
  :func:`sphere_offset_m` gives ``R - r_ellipsoid(lat)``, the geodetic minus the spherical altitude
  (-7.1 km at the equator, +14.2 km at the poles for R = 6371 km).
* pymsis downloads F10.7 / Ap history when indices are not given; every call here passes
  ``f107s``, ``f107as`` and ``aps`` explicitly, so the module never touches the network.

Solar-activity presets, :data:`SOLAR_ACTIVITY`: ECSS-E-ST-10-04C (Space environment,
15 November 2008), Table 6-3 long-term levels, the inputs of its Annex G NRLMSISE-00 tables.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np
import pymsis
from numpy.typing import ArrayLike, NDArray

from .atmosphere import _MFP_FACTOR
from .frames import WGS84_A_M as _WGS84_A
from .frames import WGS84_B_M as _WGS84_B

__all__ = ["SOLAR_ACTIVITY", "STEP_M", "TOP_M", "Msis", "density_at", "msis_profile", "sphere_offset_m"]

FloatArray = NDArray[np.float64]

SOLAR_ACTIVITY: dict[str, dict[str, float]] = {
    "low": dict(f107_sfu=65.0, f107a_sfu=65.0, ap=0.0),
    "moderate": dict(f107_sfu=140.0, f107a_sfu=140.0, ap=15.0),
    "high": dict(f107_sfu=250.0, f107a_sfu=250.0, ap=45.0),
}
"""Daily F10.7, 81-day mean F10.7 (solar flux units, 1e-22 W m^-2 Hz^-1) and daily Ap for low,
moderate and high long-term activity: ECSS-E-ST-10-04C (15 November 2008) Table 6-3, the levels
its Annex G tabulates NRLMSISE-00 for.  (Its short-term 'high' values, F10.7 = 300 and Ap = 240,
are for analyses shorter than a week and are not included.)"""

STEP_M = 250.0
"""Spacing of the table's nodes [m]; see the module docstring for the interpolation error."""
TOP_M = 1.0e6
"""Top node [m]; above it the last line continues."""

_NODES_M = STEP_M * np.arange(int(round(TOP_M / STEP_M)) + 1)
_INV_STEP = 1.0 / STEP_M
_V = pymsis.Variable
_SPECIES = [_V.N2, _V.O2, _V.O, _V.HE, _V.H, _V.AR, _V.N, _V.ANOMALOUS_O, _V.NO]


def sphere_offset_m(latitude_deg: ArrayLike, radius_m: float) -> FloatArray:
    """Geodetic minus spherical altitude [m] over geodetic latitude: ``radius_m`` minus the WGS84
    ellipsoid's geocentric radius there (to 1 m up to 200 km altitude: the normal's tilt).

    >>> print(f"{sphere_offset_m(0.0, 6371.0e3):.1f} {sphere_offset_m(90.0, 6371.0e3):.1f}")
    -7137.0 14247.7
    """
    phi = np.radians(latitude_deg)
    c, s = np.cos(phi), np.sin(phi)
    a2c, b2s = _WGS84_A**2 * c, _WGS84_B**2 * s
    return radius_m - np.sqrt((a2c * a2c + b2s * b2s) / ((_WGS84_A * c) ** 2 + (_WGS84_B * s) ** 2))


def _utc(epoch: datetime) -> np.datetime64:
    """``epoch`` as a numpy UTC datetime64[us]; a naive datetime is read as UTC."""
    if epoch.tzinfo is not None:
        epoch = epoch.astimezone(timezone.utc).replace(tzinfo=None)
    return np.datetime64(epoch, "us")


def _dates(epoch: datetime, t_s: ArrayLike) -> NDArray[np.datetime64]:
    offset = np.rint(np.multiply(t_s, 1.0e6)).astype(np.int64).astype("timedelta64[us]")
    return _utc(epoch) + offset


def _calculate(dates, lons, lats, alts_km, f107, f107a, ap, version) -> FloatArray:
    """pymsis.calculate with the indices always given (one value per date), so nothing is downloaded."""
    n = np.size(dates)
    f107s = np.broadcast_to(np.asarray(f107, dtype=np.float64), (n,))
    f107as = np.broadcast_to(np.asarray(f107a, dtype=np.float64), (n,))
    # daily Ap in column 0; the 3-hourly columns 1-6 matter only in storm-time mode, set them equal
    aps = np.broadcast_to(np.asarray(ap, dtype=np.float64).reshape(-1, 1), (n, 7))
    out = pymsis.calculate(dates, lons, lats, alts_km, f107s=f107s, f107as=f107as, aps=aps, version=version)
    return out.astype(np.float64)  # pymsis returns float32 (MSIS runs in single precision)


def _number_density(out: FloatArray) -> FloatArray:
    """Total number density [1/m^3] from a pymsis output array (species NaN where not modelled)."""
    return np.nansum(out[..., _SPECIES], axis=-1)


def msis_profile(
    epoch: datetime,
    t_s: float,
    latitude_deg: float,
    longitude_deg: float,
    altitude_m: ArrayLike,
    f107_sfu: float,
    f107a_sfu: float,
    ap: float,
    version: float = 2.1,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(density kg/m^3, temperature K, mean free path m) from pymsis at one time and place, all altitudes in one call.

    >>> from datetime import datetime, timezone
    >>> rho, t, mfp = msis_profile(datetime(2024, 3, 20, tzinfo=timezone.utc), 0.0, 0.0, 0.0,
    ...                            [0.0, 200e3], **SOLAR_ACTIVITY["moderate"])
    >>> print(f"{rho[0]:.3f} {mfp[0]:.2e} {rho[1]:.2e}")
    1.162 6.99e-08 2.43e-10
    """
    return _profile_rows(epoch, t_s, latitude_deg, longitude_deg, altitude_m, f107_sfu, f107a_sfu, ap, version)[:3]


def _profile_rows(epoch, t_s, latitude_deg, longitude_deg, altitude_m, f107_sfu, f107a_sfu, ap, version):
    """``msis_profile``'s (density, temperature, mean free path) and the oxygen atoms, free (O, anomalous O) or
    bound (O2), per kilogram of air (1/kg)."""
    alts_km = np.asarray(altitude_m, dtype=np.float64).ravel() * 1.0e-3
    out = _calculate(
        _dates(epoch, [t_s]), [longitude_deg], [latitude_deg], alts_km, f107_sfu, f107a_sfu, ap, version
    ).reshape(-1, 11)
    shape = np.shape(altitude_m)
    oxygen = np.nansum(out[:, [_V.O, _V.ANOMALOUS_O]], axis=-1) + 2.0 * out[:, _V.O2]
    return (
        out[:, _V.MASS_DENSITY].reshape(shape),
        out[:, _V.TEMPERATURE].reshape(shape),
        (_MFP_FACTOR / _number_density(out)).reshape(shape),
        (oxygen / out[:, _V.MASS_DENSITY]).reshape(shape),
    )


def density_at(
    epoch: datetime,
    t_s: ArrayLike,
    lat_deg: ArrayLike,
    lon_deg: ArrayLike,
    alt_m: ArrayLike,
    f107: ArrayLike,
    f107a: ArrayLike,
    ap: ArrayLike,
    version: float = 2.1,
) -> FloatArray:
    """NRLMSIS mass density [kg/m^3] at points (time since ``epoch`` [s], geodetic latitude and
    longitude [deg], altitude [m], indices): all arguments broadcast together, one pymsis call.

    >>> from datetime import datetime, timezone
    >>> rho = density_at(datetime(2024, 3, 20, tzinfo=timezone.utc), [0.0, 60.0], 0.0, 0.0, 100e3,
    ...                  140.0, 140.0, 15.0)
    >>> print(rho.shape, f"{rho[0]:.3e}")
    (2,) 6.234e-07
    """
    b = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (t_s, lat_deg, lon_deg, alt_m, f107, f107a, ap)))
    t, lat, lon, alt, f, fa, a = (x.ravel() for x in b)
    if t.size == 0:
        return np.zeros(b[0].shape)
    out = _calculate(_dates(epoch, t), lon, lat, alt * 1.0e-3, f, fa, a, version)  # fly-through mode
    return out.reshape(-1, 11)[:, _V.MASS_DENSITY].reshape(b[0].shape)


def _lines(values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Interpolation lines, U.S. 1976 layout: column k is the chord from node k to k+1 in
    ``u = Z / STEP_M``; the last column continues beyond the top with the last chord's density
    slope, ``ln L`` the opposite slope (frozen composition) and constant temperature."""
    d_rho = values[0, -1] - values[0, -2]
    beyond = np.array([[d_rho], [-d_rho], [0.0], [0.0]])
    slopes = np.hstack((np.diff(values, axis=1), beyond))
    intercepts = values - slopes * np.arange(values.shape[1])
    return np.ascontiguousarray(intercepts), np.ascontiguousarray(slopes)


@dataclass(frozen=True)
class Msis:
    """NRLMSIS at one time and place, tabulated versus altitude for the simulator (see module docstring).

    ``epoch`` is a UTC datetime (naive means UTC); the table is for ``epoch + t_s`` at geodetic
    ``latitude_deg``, ``longitude_deg``; its altitude ``z`` [m] is NRLMSIS's geodetic altitude
    ``z + altitude_offset_m`` (clipped at 0; see :func:`sphere_offset_m`).  ``version``: pymsis
    model, 2.1 (NRLMSIS 2.1, default), 2.0 or 0 (NRLMSISE-00, the model ECSS-E-ST-10-04C
    prescribes below 120 km).

    >>> from datetime import datetime, timezone
    >>> m = Msis.from_activity("moderate", datetime(2024, 3, 20, tzinfo=timezone.utc))
    >>> rho, t, mfp = m.at(600.0, 10.0, 20.0).properties([0.0, 100e3])
    >>> print(f"{rho[1]:.3e} {t[1]:.1f}")
    5.996e-07 182.7
    """

    f107_sfu: float
    f107a_sfu: float
    ap: float
    epoch: datetime
    t_s: float = 0.0
    latitude_deg: float = 0.0
    longitude_deg: float = 0.0
    version: float = 2.1
    altitude_offset_m: float = 0.0
    band_m: tuple[float, float] | None = None
    _previous: Msis | None = field(default=None, repr=False, compare=False)
    _intercept: FloatArray = field(init=False, repr=False, compare=False)
    _slope: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        nodes = slice(None)
        if self.band_m is not None and self._previous is not None:  # remake the band, keep the rest
            low, high = self.band_m
            nodes = slice(max(0, int(low * _INV_STEP)), min(_NODES_M.size, int(np.ceil(high * _INV_STEP)) + 1))
            previous = self._previous
            values = previous._intercept + previous._slope * np.arange(_NODES_M.size)
            object.__setattr__(self, "_previous", None)  # no chain of old tables
        else:
            values = np.empty((4, _NODES_M.size))
        geodetic = np.maximum(_NODES_M[nodes] + self.altitude_offset_m, 0.0)
        if geodetic.size:  # empty: the band lies wholly above the table (a chain beyond 1000 km), nothing to remake
            rho, t, mfp, oxygen = _profile_rows(
                self.epoch,
                self.t_s,
                self.latitude_deg,
                self.longitude_deg,
                geodetic,
                self.f107_sfu,
                self.f107a_sfu,
                self.ap,
                self.version,
            )
            values[:, nodes] = np.log(rho), np.log(mfp), t, oxygen
        intercept, slope = _lines(values)
        object.__setattr__(self, "_intercept", intercept)
        object.__setattr__(self, "_slope", slope)

    @classmethod
    def from_activity(cls, level: str, epoch: datetime, **place) -> Msis:
        """Model for a :data:`SOLAR_ACTIVITY` level (``"low"``, ``"moderate"``, ``"high"``); ``place``:
        ``t_s``, ``latitude_deg``, ``longitude_deg``, ``version``, ``altitude_offset_m``."""
        try:
            indices = SOLAR_ACTIVITY[level]
        except KeyError:
            allowed = ", ".join(repr(k) for k in SOLAR_ACTIVITY)
            raise ValueError(f"unknown solar activity {level!r}; allowed: {allowed}") from None
        return cls(epoch=epoch, **indices, **place)

    def at(
        self,
        t_s: float,
        latitude_deg: float,
        longitude_deg: float,
        altitude_offset_m: float | None = None,
        band_m: tuple[float, float] | None = None,
    ) -> Msis:
        """A copy whose table is for ``epoch + t_s`` [s] at geodetic latitude / longitude [deg] (one pymsis
        call); ``altitude_offset_m`` [m] as the class docstring, ``None`` keeps this one's. ``band_m`` (low,
        high) [m]: remake the table only at the nodes between (a refresh along a track, where nothing goes
        outside the band before the next one: 600 nodes instead of 4001, a tenth of the cost); elsewhere the
        lines stay this table's."""
        offset = self.altitude_offset_m if altitude_offset_m is None else float(altitude_offset_m)
        return dataclasses.replace(
            self,
            t_s=float(t_s),
            latitude_deg=float(latitude_deg),
            longitude_deg=float(longitude_deg),
            altitude_offset_m=offset,
            band_m=None if band_m is None else (float(band_m[0]), float(band_m[1])),
            _previous=self,
        )

    def properties(self, altitude_m: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Density [kg/m^3], temperature [K] and mean free path [m] at altitude(s) [m], from the table."""
        u = np.maximum(np.multiply(altitude_m, _INV_STEP), 0.0)
        i = u.astype(np.intp)  # floor for u >= 0; 'clip' sends u beyond the top to the last line
        val = self._slope[:3].take(i, axis=1, mode="clip")
        val *= u
        val += self._intercept[:3].take(i, axis=1, mode="clip")
        e = np.exp(val[:2])
        return e[0, ...], val[2, ...], e[1, ...]

    def lookup_table(self):
        """(intercepts, slopes, 1/step, density factor, vacuum), the layout of US1976.lookup_table."""
        return self._intercept, self._slope, _INV_STEP, 1.0, False
