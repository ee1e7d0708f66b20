"""Tests of tether_viz.physics.msis against pymsis (the authority) and the U.S. 1976 table layout.

pymsis is always given F10.7, F10.7a and Ap explicitly; ``no_network`` makes any download attempt fail.
"""

from __future__ import annotations

import doctest
import socket
import urllib.request
from datetime import datetime, timedelta, timezone

import numpy as np
import pymsis
import pytest

from tether_viz.physics import msis as msis_module
from tether_viz.physics.atmosphere import _SIGMA, US1976, Scaled, us1976
from tether_viz.physics.msis import SOLAR_ACTIVITY, STEP_M, TOP_M, Msis, density_at, sphere_offset_m

EPOCH = datetime(2024, 3, 20, 12, 0, tzinfo=timezone.utc)
MODERATE = SOLAR_ACTIVITY["moderate"]
# (t_s, geodetic latitude, longitude): noon equinox on the equator, a night in the Arctic summer,
# a southern evening and a near-pole point a day later
PLACES = [(0.0, 0.0, 0.0), (15 * 86400.0 + 3600.0, 65.0, 120.0), (40 * 3600.0, -45.0, -70.0), (86400.0, 89.0, 10.0)]
NODES = STEP_M * np.arange(int(round(TOP_M / STEP_M)) + 1)
V = pymsis.Variable
SPECIES = [V.N2, V.O2, V.O, V.HE, V.H, V.AR, V.N, V.ANOMALOUS_O, V.NO]


@pytest.fixture(autouse=True)
def no_network(monkeypatch):
    """Every test here runs with the network and pymsis's index download disabled."""

    def refuse(*args, **kwargs):
        raise AssertionError("network access attempted")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(urllib.request, "urlopen", refuse)
    monkeypatch.setattr(pymsis.msis, "get_f107_ap", refuse)


def reference(t_s, lat, lon, alt_m, f107_sfu, f107a_sfu, ap):
    """pymsis directly (grid mode, one date and place): density, temperature, mean free path."""
    date = np.datetime64(EPOCH.replace(tzinfo=None)) + np.timedelta64(int(round(t_s * 1e6)), "us")
    out = (
        pymsis.calculate(date, lon, lat, np.asarray(alt_m) / 1e3, f107s=[f107_sfu], f107as=[f107a_sfu], aps=[[ap] * 7])
        .reshape(-1, 11)
        .astype(np.float64)
    )  # float32 values, double arithmetic
    n = np.nansum(out[:, SPECIES], axis=1)
    return out[:, V.MASS_DENSITY], out[:, V.TEMPERATURE], np.sqrt(2.0) / (2.0 * np.pi * _SIGMA**2 * n)


@pytest.mark.parametrize("t_s, lat, lon", PLACES)
def test_the_table_is_pymsis_at_its_nodes(t_s, lat, lon):
    model = Msis(epoch=EPOCH, t_s=t_s, latitude_deg=lat, longitude_deg=lon, **MODERATE)
    got = model.properties(NODES)
    want = reference(t_s, lat, lon, NODES, **MODERATE)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=1e-12)


@pytest.mark.parametrize("level", list(SOLAR_ACTIVITY))
@pytest.mark.parametrize("t_s, lat, lon", PLACES)
def test_between_nodes_the_table_is_within_0p1_percent_of_pymsis(t_s, lat, lon, level):
    model = Msis.from_activity(level, EPOCH, t_s=t_s, latitude_deg=lat, longitude_deg=lon)
    z = (NODES[:-1, None] + STEP_M * np.arange(1, 8)[None, :] / 8.0).ravel()  # eighths of each cell
    got = model.properties(z)
    want = reference(t_s, lat, lon, z, **SOLAR_ACTIVITY[level])
    worst = [float(np.max(np.abs(g / w - 1.0))) for g, w in zip(got, want)]
    print(
        f"{level} {lat:+.0f} deg: worst relative error density {worst[0]:.1e}, temperature {worst[1]:.1e}, "
        f"mean free path {worst[2]:.1e}"
    )
    assert max(worst) < 1e-3


def test_lookup_table_has_the_us1976_layout_and_the_compiled_kernel_reads_it():
    from tether_viz.physics.atmosphere_compiled import density_mean_free_path as _atmosphere

    model = Msis(epoch=EPOCH, **MODERATE)
    intercept, slope, inv_step, factor, vacuum = model.lookup_table()
    ref = US1976().lookup_table()
    assert intercept.shape == slope.shape == (4, NODES.size)  # ln ρ, ln L, T and the oxygen atoms per kg
    assert intercept.dtype == slope.dtype == ref[0].dtype and intercept.flags.c_contiguous
    assert inv_step == 1.0 / STEP_M and factor == 1.0 and vacuum is False
    for z in (-50.0, 0.0, 123.4, 86_000.0, 99_999.9, 250_250.0, 999_999.0, 1.0e6, 1.3e6):
        rho, _, mfp = model.properties(z)
        got = _atmosphere(z, intercept, slope, inv_step, factor, vacuum)
        np.testing.assert_allclose(got, (rho, mfp), rtol=1e-14)
    at = np.array([0.0, 86e3, 100e3, 150e3])
    date = np.datetime64(EPOCH.replace(tzinfo=None))
    out = pymsis.calculate(date, 0.0, 0.0, at / 1e3, f107s=[MODERATE["f107_sfu"]], f107as=[MODERATE["f107a_sfu"]],
                           aps=[[MODERATE["ap"]] * 7]).reshape(-1, 11).astype(np.float64)  # fmt: skip
    oxygen = (np.nansum(out[:, [V.O, V.ANOMALOUS_O]], axis=1) + 2.0 * out[:, V.O2]) / out[:, V.MASS_DENSITY]
    k = (at * inv_step).astype(int)
    np.testing.assert_allclose(intercept[3, k] + slope[3, k] * k, oxygen, rtol=1e-12)
    rho2, _, mfp2 = Scaled(model, 2.0).properties(100e3)
    assert _atmosphere(100e3, *Scaled(model, 2.0).lookup_table()) == pytest.approx((rho2, mfp2), rel=1e-14)


def test_outside_the_grid_below_holds_0_m_and_above_continues_the_last_line():
    model = Msis(epoch=EPOCH, **MODERATE)
    below, ground = model.properties([-1000.0, -1.0]), model.properties(0.0)
    for b, g in zip(below, ground):
        np.testing.assert_array_equal(b, g)
    rho, t, mfp = model.properties([1.0e6, 1.1e6, 1.5e6])
    top = reference(0.0, 0.0, 0.0, [TOP_M - STEP_M, TOP_M], **MODERATE)[0]
    np.testing.assert_allclose(rho[1:] / rho[0], (top[1] / top[0]) ** (np.array([1e5, 5e5]) / STEP_M), rtol=1e-9)
    np.testing.assert_allclose(rho * mfp, rho[0] * mfp[0], rtol=1e-12)  # frozen composition
    np.testing.assert_array_equal(t, t[0])


def test_at_returns_a_refreshed_copy_and_leaves_the_original():
    model = Msis.from_activity("moderate", EPOCH)
    moved = model.at(600.0, 30.0, 40.0)
    assert (moved.t_s, moved.latitude_deg, moved.longitude_deg) == (600.0, 30.0, 40.0)
    assert (model.t_s, model.latitude_deg, model.longitude_deg) == (0.0, 0.0, 0.0)
    assert moved.f107_sfu == model.f107_sfu and moved.epoch == model.epoch
    np.testing.assert_allclose(
        moved.properties(NODES)[0], reference(600.0, 30.0, 40.0, NODES, **MODERATE)[0], rtol=1e-12
    )
    assert moved.at(0.0, 0.0, 0.0) == model and hash(moved.at(0.0, 0.0, 0.0)) == hash(model)
    with pytest.raises(ValueError, match="unknown solar activity"):
        Msis.from_activity("extreme", EPOCH)


def test_altitude_offset_shifts_the_table_to_geodetic_altitude():
    lat = 60.0
    offset = float(sphere_offset_m(lat, 6371.0e3))
    assert sphere_offset_m([0.0, 90.0], 6378137.0) == pytest.approx([0.0, 6378137.0 - 6356752.314245], abs=1e-6)
    model = Msis(epoch=EPOCH, latitude_deg=lat, altitude_offset_m=offset, **MODERATE)
    z = np.array([80e3, 100e3, 150e3])
    np.testing.assert_allclose(model.properties(z)[0], reference(0.0, lat, 0.0, z + offset, **MODERATE)[0], rtol=1e-12)
    assert model.at(10.0, lat, 1.0).altitude_offset_m == offset
    assert model.at(10.0, 0.0, 1.0, altitude_offset_m=-7137.0).properties(0.0)[0] == pytest.approx(
        reference(10.0, 0.0, 1.0, [0.0], **MODERATE)[0][0], rel=1e-12
    )  # geodetic altitude clipped at 0


def test_a_naive_epoch_is_utc_and_an_aware_one_is_converted():
    aware = Msis(epoch=EPOCH, **MODERATE).properties(150e3)[0]
    naive = Msis(epoch=EPOCH.replace(tzinfo=None), **MODERATE).properties(150e3)[0]
    shifted = Msis(epoch=EPOCH.astimezone(timezone(timedelta(hours=5))), **MODERATE).properties(150e3)[0]
    assert aware == naive == shifted


def test_density_rises_with_solar_activity_at_300_km():
    rho = [Msis.from_activity(level, EPOCH).properties(300e3)[0] for level in ("low", "moderate", "high")]
    print("300 km density low/moderate/high [kg/m^3]: " + ", ".join(f"{r:.3e}" for r in rho))
    assert rho[0] < rho[1] < rho[2]


def test_sea_level_mean_free_path_is_us1976s_at_mid_latitude():
    """Same sigma and formula as US 1976, so L differs only by the number density (n ~ p / T)."""
    mfp_us = us1976(0.0)[2]
    assert mfp_us == pytest.approx(6.63e-8, rel=1e-3)
    for lat in (0.0, 45.0, 60.0):
        mfp = Msis(epoch=EPOCH, latitude_deg=lat, **MODERATE).properties(0.0)[2]
        print(f"sea level, latitude {lat:.0f} deg: L = {mfp:.4e} m, {mfp / mfp_us - 1:+.1%} from US 1976")
        if lat == 45.0:
            assert mfp == pytest.approx(mfp_us, rel=0.02)
        else:
            assert mfp == pytest.approx(mfp_us, rel=0.07)  # tropical / sub-polar surface temperature


def test_thermosphere_differs_from_us1976_by_solar_activity():
    z = np.array([120e3, 150e3, 200e3])
    us = us1976(z)[0]
    ratio = {
        level: Msis.from_activity(level, EPOCH, latitude_deg=45.0).properties(z)[0] / us for level in SOLAR_ACTIVITY
    }
    for level, r in ratio.items():
        print(f"{level:>8} / US 1976 at 120, 150, 200 km: " + ", ".join(f"{x:.2f}" for x in r))
    assert ratio["low"][-1] < ratio["moderate"][-1] < ratio["high"][-1]
    assert 0.5 < ratio["moderate"][-1] < 2.0


def test_density_at_is_pymsis_in_fly_through_mode_and_broadcasts():
    t = np.array([0.0, 60.0, 120.0])
    lat, lon = np.array([10.0, 11.0, 12.0]), np.array([20.0, 23.0, 26.0])
    got = density_at(EPOCH, t, lat, lon, 100e3, 140.0, 140.0, 15.0)
    dates = np.datetime64(EPOCH.replace(tzinfo=None)) + (t * 1e6).astype("timedelta64[us]")
    want = pymsis.calculate(
        dates, lon, lat, np.full(3, 100.0), f107s=np.full(3, 140.0), f107as=np.full(3, 140.0), aps=np.full((3, 7), 15.0)
    )[:, V.MASS_DENSITY]
    np.testing.assert_allclose(got, want, rtol=1e-15)
    grid = density_at(EPOCH, 0.0, 0.0, 0.0, np.array([[80e3], [150e3]]), [65.0, 250.0], [65.0, 250.0], [0.0, 45.0])
    assert grid.shape == (2, 2) and grid[1, 0] < grid[1, 1]
    assert np.ndim(density_at(EPOCH, 0.0, 0.0, 0.0, 1e5, 140.0, 140.0, 15.0)) == 0


def test_docstring_examples():
    failures, _ = doctest.testmod(msis_module)
    assert failures == 0


def test_the_network_guard_catches_a_pymsis_download():
    """Without indices pymsis fetches them; under the guard that fails, so the tests above are offline."""
    with pytest.raises(AssertionError, match="network access attempted"):
        pymsis.calculate(np.datetime64("2031-01-01T00:00"), 0.0, 0.0, 100.0)


def test_a_band_refresh_is_the_whole_table_inside_the_band_and_the_old_one_outside():
    """``at(..., band_m=(low, high))``: at every node inside the band the values are pymsis's for the new time
    and place (as a whole new table's, to 1e-12), outside it they are the previous table's, unchanged."""
    old = Msis(epoch=EPOCH, t_s=0.0, latitude_deg=10.0, longitude_deg=20.0, **MODERATE)
    new = old.at(600.0, -35.0, 120.0, band_m=(62e3, 151e3))
    whole = old.at(600.0, -35.0, 120.0)
    nodes = STEP_M * np.arange(int(TOP_M / STEP_M) + 1)
    inside = (nodes >= 62e3) & (nodes <= 151e3)
    for g, w, o in zip(new.properties(nodes), whole.properties(nodes), old.properties(nodes)):
        np.testing.assert_allclose(g[inside], w[inside], rtol=1e-12)
        np.testing.assert_allclose(g[nodes < 61e3], o[nodes < 61e3], rtol=1e-12)
        np.testing.assert_allclose(g[nodes > 152e3], o[nodes > 152e3], rtol=1e-12)
    assert not np.allclose(whole.properties(nodes)[0][inside], old.properties(nodes)[0][inside], rtol=1e-3)


def test_a_band_above_the_table_keeps_the_table():
    """A chain flung beyond 1000 km refreshes a band wholly above the table: nothing to remake, the old table holds
    (it asked pymsis for no altitudes, which pymsis refuses), to the round-off of remaking its lines."""
    old = Msis(epoch=EPOCH, t_s=0.0, latitude_deg=10.0, longitude_deg=20.0, **MODERATE)
    new = old.at(600.0, -35.0, 120.0, band_m=(1.2e6, 1.4e6))
    nodes = STEP_M * np.arange(int(TOP_M / STEP_M) + 1)
    for g, o in zip(new.properties(nodes), old.properties(nodes)):
        np.testing.assert_allclose(g, o, rtol=1e-12)
