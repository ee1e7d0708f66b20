"""Tests of tether_viz.physics.atmosphere against the U.S. Standard Atmosphere 1976 tables.

Reference values live in tests/data/us1976_table.csv; its header says where each came from.
"""

from __future__ import annotations

import csv
import dataclasses
import doctest
from pathlib import Path

import numpy as np
import pytest

from tether_viz.physics import atmosphere as atm
from tether_viz.physics.atmosphere import (
    US1976,
    Vacuum,
    atmosphere_model,
    density,
    mean_free_path,
    temperature,
    us1976,
)

TABLE = Path(__file__).parent / "data" / "us1976_table.csv"
SPECIES = ("n_N2", "n_O", "n_O2", "n_Ar", "n_He", "n_H")
R0 = 6.356766e6  # effective Earth radius of the report [m]: H = r0 Z / (r0 + Z)

# Allowance on top of the half-unit print rounding of each table value, relative. 1e-4 is the
# accuracy the 10 m table is specified to (test_table_matches_exact_model measures 2.5e-5 at
# worst, at the 11 km' lapse-rate kink). It also covers (a) the 6.7e-5 by which ICAO (source I)
# mean free paths differ through ICAO's Avogadro constant and (b) above 86 km the difference
# between the report's numerical integration and ours (Table VIII agrees to 1e-4 beyond rounding).
ALLOWANCE = 1.0e-4


def _rows() -> list[dict[str, str]]:
    with TABLE.open(newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


ROWS = _rows()


def _geometric_m(row: dict[str, str]) -> float:
    alt = float(row["altitude_km"]) * 1e3
    return R0 * alt / (R0 - alt) if row["alt_kind"] == "H" else alt


def _half_unit(printed: str) -> float:
    """Half a unit in the last printed digit of ``printed`` (e.g. '6.958e-6' -> 5e-10)."""
    mantissa, _, exponent = printed.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def _row_id(row: dict[str, str]) -> str:
    return f"{row['alt_kind']}={row['altitude_km']}km"


def test_reference_file_covers_the_range() -> None:
    full = [
        _geometric_m(r)
        for r in ROWS
        if r["temperature_K"]
        and (r["mean_free_path_m"] or all(r[s] for s in SPECIES))
        and (r["density_kg_m3"] or all(r[s] for s in SPECIES))
    ]
    assert len(full) >= 15
    assert min(full) == 0.0 and max(full) == 1000e3
    assert np.count_nonzero(np.array(full) > 86e3) >= 5


@pytest.mark.parametrize("row", ROWS, ids=_row_id)
def test_printed_table_values(row: dict[str, str]) -> None:
    """Temperature, density and mean free path agree with the table to its print precision."""
    rho, t, mfp = us1976(_geometric_m(row))
    for column, value in (("temperature_K", t), ("density_kg_m3", rho), ("mean_free_path_m", mfp)):
        if row[column]:
            ref = float(row[column])
            tol = _half_unit(row[column]) + ALLOWANCE * abs(ref)
            assert abs(value - ref) <= tol, f"{column}: {float(value)!r} vs {ref!r}"


TABLE_VIII = [r for r in ROWS if all(r[s] for s in SPECIES)]


@pytest.fixture(scope="module")
def upper_profile() -> tuple:
    """Integrate the 86-1000 km model on the table's own 10 m grid (nodes, no interpolation)."""
    return atm._upper_profile(atm._STEP)


@pytest.mark.parametrize("row", TABLE_VIII, ids=_row_id)
def test_density_and_mean_free_path_from_table_viii(row: dict[str, str]) -> None:
    """Above 86 km: rho = sum n_i M_i / N_A and L = sqrt(2) / (2 pi sigma^2 sum n_i), Table VIII.

    The tolerance propagates the half-unit rounding of each printed n_i, plus ALLOWANCE.
    """
    n = np.array([float(row[s]) for s in SPECIES])
    dn = np.array([_half_unit(row[s]) for s in SPECIES])
    masses = atm._M_SPECIES  # kg/kmol, report Table 3
    rho_ref = masses @ n / 6.022169e26  # N_A [1/kmol], report Table 2
    mfp_ref = np.sqrt(2.0) / (2.0 * np.pi * (3.65e-10) ** 2 * n.sum())  # sigma [m], Table 2
    rho, _, mfp = us1976(_geometric_m(row))
    assert abs(rho / rho_ref - 1.0) <= masses @ dn / (masses @ n) + ALLOWANCE
    assert abs(mfp / mfp_ref - 1.0) <= dn.sum() / n.sum() + ALLOWANCE


@pytest.mark.parametrize("row", TABLE_VIII, ids=_row_id)
def test_table_viii_number_densities(row: dict[str, str], upper_profile: tuple) -> None:
    """Each species of the diffusion model matches Table VIII to its four printed figures.

    Atomic hydrogen is zero below 150 km in the report and in the model.
    """
    z, _, _, n = upper_profile
    k = int(np.flatnonzero(np.isclose(z, _geometric_m(row), rtol=0.0, atol=1e-6))[0])
    for i, species in enumerate(SPECIES):
        ref = float(row[species])
        if ref == 0.0:
            assert n[i, k] == 0.0, species
        else:
            tol = _half_unit(row[species]) / ref + ALLOWANCE
            assert abs(n[i, k] / ref - 1.0) <= tol, f"{species}: {n[i, k]:.4e} vs {ref:.4e}"


def test_headline_values() -> None:
    rho, t, mfp = us1976(np.array([0.0, 100e3, 200e3, 500e3, 1000e3]))
    np.testing.assert_allclose(rho, [1.2250, 5.604e-7, 2.541e-10, 5.215e-13, 3.561e-15], rtol=3e-4)
    np.testing.assert_allclose(t[[0, 1, 2, 4]], [288.15, 195.08, 854.56, 1000.0], atol=6e-3)
    assert mfp[0] == pytest.approx(6.6332e-8, rel=1e-4)


def test_table_matches_exact_model() -> None:
    """The interpolated 10 m table is within 1e-4 of the exact model everywhere.

    Below 86 km the exact model is closed-form; sampled every 0.1 m plus the layer kinks,
    where linear interpolation is worst. Above 86 km the reference is the same diffusion model
    integrated with a 4x finer step (2.5 m), which also bounds the integration error of the table.
    """
    kinks = R0 * atm._H_B / (R0 - atm._H_B)
    z_low = np.concatenate((np.arange(0.0, 86e3, 0.1), kinks[:-1], kinks[:-1] + 5.0))
    rho_x, t_x, n_x = atm._lower_atmosphere(z_low)
    z_up, t_up, _, n_up = atm._upper_profile(2.5)
    z = np.concatenate((z_low, z_up))
    rho_exact = np.concatenate((rho_x, atm._M_SPECIES @ n_up / 6.022169e26))
    t_exact = np.concatenate((t_x, t_up))
    mfp_exact = atm._MFP_FACTOR / np.concatenate((n_x, n_up.sum(axis=0)))
    rho, t, mfp = us1976(z)
    assert np.max(np.abs(rho / rho_exact - 1.0)) < 1e-4
    assert np.max(np.abs(t / t_exact - 1.0)) < 1e-4
    assert np.max(np.abs(mfp / mfp_exact - 1.0)) < 1e-4


def test_continuous_at_86_km(upper_profile: tuple) -> None:
    """The closed-form lower atmosphere and the diffusion model meet at 86 km.

    T7 = 186.8673 K is defined at the rounded 84.8520 km' (86 km is 84.85205 km'), hence 1e-6.
    """
    rho_low, t_low, n_low = atm._lower_atmosphere(86e3)
    _, t_up, _, n_up = upper_profile
    assert t_up[0] == pytest.approx(t_low, rel=1e-6)
    assert atm._M_SPECIES @ n_up[:, 0] / 6.022169e26 == pytest.approx(rho_low, rel=2e-5)
    assert n_up[:, 0].sum() == pytest.approx(n_low, rel=2e-5)


def test_scalar_and_array_inputs_agree() -> None:
    z = np.array([-10.0, 0.0, 1234.5, 11019.07, 86e3, 86.005e3, 150e3, 999.99e3, 1e6, 3e6])
    arrays = us1976(z)
    for k, zk in enumerate(z):
        scalars = us1976(float(zk))
        for a, s in zip(arrays, scalars, strict=True):
            assert isinstance(s, np.ndarray) and s.shape == () and s.dtype == np.float64
            assert s == a[k]
    listed = us1976(z.tolist())
    for a, b in zip(arrays, listed, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("shape", [(), (1,), (5,), (2, 3), (4, 1, 2)])
def test_shapes_and_dtype_preserved(shape: tuple[int, ...]) -> None:
    z = np.linspace(0.0, 1.2e6, int(np.prod(shape))).reshape(shape)
    for out in (*us1976(z), density(z), temperature(z), mean_free_path(z)):
        assert out.shape == shape and out.dtype == np.float64
    rho, t, mfp = us1976(z)
    np.testing.assert_array_equal(density(z), rho)
    np.testing.assert_array_equal(temperature(z), t)
    np.testing.assert_array_equal(mean_free_path(z), mfp)
    assert all(q.dtype == np.float64 for q in us1976(z.astype(np.float32)))


def test_below_ground_is_clipped_to_sea_level() -> None:
    rho, t, mfp = us1976(np.array([-1e7, -500.0, -1e-9, 0.0]))
    for q in (rho, t, mfp):
        np.testing.assert_array_equal(q, q[-1])


def test_above_1000_km_exponential_with_frozen_temperature_and_composition() -> None:
    z = np.array([1000e3, 1200e3, 1400e3, 3000e3])
    rho, t, mfp = us1976(z)
    ln_rho = np.log(rho)
    scale_height = (z[1] - z[0]) / (ln_rho[0] - ln_rho[1])
    # constant scale height: ln(rho) is linear in altitude beyond 1000 km
    np.testing.assert_allclose(np.diff(ln_rho) / np.diff(z), -1.0 / scale_height, rtol=1e-9)
    # ... equal to the local one just below 1000 km (finite difference over the last 1 km)
    rho_below = density(np.array([999e3, 1000e3]))
    assert scale_height == pytest.approx(1e3 / np.log(rho_below[0] / rho_below[1]), rel=2e-3)
    np.testing.assert_array_equal(t, t[0])
    np.testing.assert_allclose(mfp * rho, mfp[0] * rho[0], rtol=1e-12)
    assert t[0] == pytest.approx(1000.0, abs=1e-3)


def test_density_decreases_with_altitude() -> None:
    rho = density(np.linspace(0.0, 2e6, 200_001))
    assert np.all(np.diff(rho) < 0.0)


def test_out_of_range_and_nan_do_not_raise() -> None:
    with np.errstate(invalid="ignore", over="ignore"):  # NaN cast to index; L overflows to inf
        rho, t, mfp = us1976(np.array([np.nan, -1e12, 1e12]))
    assert np.isnan(rho[0]) and np.isnan(t[0]) and np.isnan(mfp[0])
    assert np.all(np.isfinite(t[1:])) and rho[2] >= 0.0


def test_vacuum() -> None:
    rho, t, mfp = Vacuum().properties(np.zeros((2, 3)))
    assert rho.shape == t.shape == mfp.shape == (2, 3)
    assert np.all(rho == 0.0) and np.all(t == 0.0) and np.all(np.isinf(mfp))
    rho, t, mfp = Vacuum().properties(5.0)
    assert rho.shape == () and mfp == np.inf


def test_us1976_model_matches_functions() -> None:
    z = np.linspace(0.0, 1e6, 7)
    for a, b in zip(US1976().properties(z), us1976(z), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("cls", [US1976, Vacuum])
def test_models_are_frozen_dataclasses(cls: type) -> None:
    model = cls()
    assert dataclasses.is_dataclass(model)
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.anything = 1  # type: ignore[attr-defined]


def test_model_selection() -> None:
    assert atmosphere_model("us1976") == US1976()
    assert atmosphere_model("none") == Vacuum()


@pytest.mark.parametrize("name", ["US1976", "", "vacuum", "msis"])
def test_model_selection_rejects_unknown_names(name: str) -> None:
    with pytest.raises(ValueError, match=r"'us1976'.*'none'") as info:
        atmosphere_model(name)
    assert repr(name) in str(info.value)


def test_docstring_examples() -> None:
    result = doctest.testmod(atm, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
