"""The tether through a run: temperature of every drag point, link loads, peaks and breaks.

``TetherState`` is marched over each integrator step of the reentry on the step's dense output
(``physics.tether_compiled.march``, at most ``MAX_DT_S`` apart), so its temperatures and loads are
resolved on the integrator's steps, finer than the samples. It only observes the dynamics: with
``failure = "none"`` the run is the paper's, unchanged; with ``"break"`` the simulator cuts the chain at
the first link whose load passes its strength at temperature, or whose temperature passes the
material's limit, located by root finding on the dense output.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tether_viz.physics import (
    tether_heating_compiled as tether_compiled,
)  # the tether's scalars (PARAMETERS); the model gives the march
from tether_viz.physics.atmosphere import GAS_FACTOR
from tether_viz.physics.stepper import subdivide
from tether_viz.physics.tether_heating import (
    AVOGADRO_PER_MOL,
    CARBON_MOLAR_MASS_KG_MOL,
    CO_FORMATION_HEAT_J_MOL,
    CYLINDER_K,
    GAMMA_AIR,
    LEES_MEAN,
)

MAX_DT_S = 0.25
"""Largest step of the temperature march (s); within the heat pulse the integrator's own steps are shorter.
On the paper's 20 km / 1 mm case the peak tether temperature, the peak loads and the break time agree with a
0.01 s march within 0.5 K, 0.1 % and 1 ms (tests/test_tether_heating.py)."""
REFINE_POINTS = 41
"""Dense-output samples over the two march intervals around a new peak load (``TetherState._refine_loads``): a
load spike can be shorter than an integrator step. On the paper's 20 km / 1 mm case the peak loads then agree
with a 0.002 s march within 0.01 % on both steppings (tests/test_tether_heating.py holds 0.1 % against 0.01 s)."""

BURNT_THROUGH_LEFT = 0.01
"""The share of its diameter a burnt-through point keeps in the line's drag and mass (``burnt_line``): a node's mass
may not go to zero (its acceleration would). Such a point has no strength left: the line breaks there."""


@dataclass(frozen=True)
class Crossing:
    """The first moment in a step at which a link meets a break criterion."""

    t: float
    link: int  # 1-based, counted from the capsule
    cause: str  # "tension" or "temperature"
    altitude: float  # of the capsule (m)
    temperature: float  # of the link's hottest point (K)


@dataclass(frozen=True)
class _History:
    """The march over one step: times (n,) and per point / per link arrays (n, ·)."""

    times: np.ndarray
    temp: np.ndarray
    absorbed: np.ndarray
    radiated: np.ndarray
    tension: np.ndarray
    load: np.ndarray
    hottest: np.ndarray
    use: np.ndarray
    stats: np.ndarray  # see tether_compiled.march
    last: np.ndarray  # q_a, q_b, recession rate, tension, load at times[-1] (tether_compiled.march's ``first``)
    recession: np.ndarray  # diameter burnt away (m) per point (n, ·)


class TetherState:
    """Temperatures (N·P,) and absorbed / radiated heat (J/m) of the drag points; the links still attached.

    Peaks over the run: ``peak_tension`` (N, any link), ``peak_attachment_load`` (N, the force the tether
    exerts on the capsule), ``peak_load`` (N, any link's inner end), ``peak_use`` (largest share of the
    strength at temperature in use), ``peak_temperature`` (K) with its time and the altitude of that point,
    ``peak_recession`` (m: the most diameter any point has burnt away) and ``would_break``: the first ``Crossing``
    (also when the tether is unbreakable).
    """

    def __init__(self, scenario, links: int):
        m = scenario.material
        self.scenario = scenario
        self.links = links  # N of the run
        self.points = scenario.drag_points_per_link
        self.intact = links  # links still attached to the capsule
        self.strength = m.tensile_strength_Pa
        self.retention = np.array(m.strength_retention, float).T.copy()
        self.max_temperature = m.max_temperature_K
        tether = dict(
            emissivity=m.emissivity,
            environment=scenario.tether_initial_temperature,
            accommodation=scenario.accommodation,
            gamma=GAMMA_AIR,
            gas_factor=GAS_FACTOR,
            strength=self.strength,
            max_temperature=self.max_temperature,
            oxidation_onset=m.oxidation_onset_K,
            fibre_atoms=m.density_kg_m3 * AVOGADRO_PER_MOL / CARBON_MOLAR_MASS_KG_MOL,  # carbon: the fibre that burns
            reaction_heat=CO_FORMATION_HEAT_J_MOL / AVOGADRO_PER_MOL,
        )
        self._tprm = tether_compiled.TetherScalars(**{k: float(v) for k, v in tether.items()})
        d = scenario.link_diameters
        lees_k = np.array([LEES_MEAN * math.pi * x * CYLINDER_K * math.sqrt(2.0 / x) if x else 0.0 for x in d])
        rows = {
            "heat_capacity": m.density_kg_m3 * m.specific_heat_J_kgK * scenario.link_sections,
            "diameter": d,
            "lees_k": lees_k,
            "area": scenario.link_areas,
        }
        self._tlinks = np.ascontiguousarray([rows[k] for k in tether_compiled.LINK_ROWS], float).reshape(
            len(rows), links
        )
        self._packed = (None, None)  # (model, packed march arguments) of the model last marched
        self.temp = np.full(links * self.points, scenario.tether_initial_temperature)
        self.absorbed = np.zeros(links * self.points)
        self.radiated = np.zeros(links * self.points)
        self.recession = np.zeros(links * self.points)
        self.t: float | None = None
        self.last: _History | None = None
        self.peak_tension = 0.0
        self.peak_attachment_load = 0.0
        self.peak_load = 0.0
        self.peak_use = 0.0
        self.peak_temperature = scenario.tether_initial_temperature
        self.peak_temperature_time: float | None = None
        self.peak_temperature_altitude: float | None = None
        self.peak_recession = 0.0
        self.would_break: Crossing | None = None

    def _march(self, model, ys, times, temp0, absorbed0, radiated0, recession0, first=np.empty(0)) -> _History:
        k = self.intact * self.points
        if not self.intact:  # no tether: nothing to march (the kernel would still solve the motion)
            empty = np.empty((len(times), 0))
            stats = np.array([0.0, 0.0, 0.0, 0.0, -math.inf, 0.0, 0.0, -1.0])
            return _History(
                np.asarray(times), empty, empty, empty, empty, empty, empty, empty, stats, np.empty(0), empty
            )
        if self._packed[0] is not model:
            self._packed = (model, (self._tprm, self._tlinks, *self.retention, *model.chain.kernel))
        out = model.march(
            np.ascontiguousarray(ys),
            np.ascontiguousarray(times),
            temp0[:k],
            absorbed0[:k],
            radiated0[:k],
            np.ascontiguousarray(recession0[:k]),
            first,
            *self._packed[1],
        )
        return _History(np.asarray(times), *out)

    def start(self, t: float, model, y: np.ndarray):
        """Begin at the release: time t (s), state y of the reentry model (``physics.reentry``)."""
        self.t = t
        self.last = self._march(
            model, y[:, None], np.array([t]), self.temp, self.absorbed, self.radiated, self.recession
        )
        self._track(model, self.last, None, lambda _: y)

    def advance(self, model, step_ends: np.ndarray, sol, sample_times: np.ndarray) -> _History:
        """March from self.t over integrator steps ending at step_ends (s; the first is self.t), in intervals of
        at most MAX_DT_S within each step, on their dense output ``sol``, through the sample times there (so
        that the samples read exact values); return the history."""
        times = subdivide(np.concatenate(([self.t], step_ends[1:])), MAX_DT_S)
        if sample_times.size:
            times = np.union1d(times, sample_times)
        return self._march(
            model, sol(times), times, self.temp, self.absorbed, self.radiated, self.recession, self._first(model)
        )

    def _first(self, model) -> np.ndarray:
        """The last march's end values when it marched this model (not cut since), else empty."""
        last = self.last
        if last is None or self._packed[0] is not model or last.last.size != self.intact * (3 * self.points + 2):
            return np.empty(0)
        return last.last

    def crossing(self, model, hist: _History, sol) -> Crossing | None:
        """The first break crossing inside the step's history, located on the dense output, or None."""
        if not self.intact:
            return None
        if hist.stats[7] < 0:
            return None
        i = int(hist.stats[7])
        hot = hist.hottest >= self.max_temperature
        over = hist.use >= 1.0
        if i == 0:  # already met at the start of the step
            j = int(np.flatnonzero(hot[0] | over[0])[0])
            t = float(hist.times[0])
            return Crossing(
                t,
                j + 1,
                "temperature" if hot[0, j] else "tension",
                float(model.capsule_radius(sol(t))) - model.chain.earth_radius,
                float(hist.hottest[0, j]),
            )
        t_a, t_b = float(hist.times[i - 1]), float(hist.times[i])
        best = None
        for j in np.flatnonzero(hot[i] | over[i]):
            if hot[i, j]:  # the temperature is linear between march points
                ta, tb = hist.hottest[i - 1, j], hist.hottest[i, j]
                t = t_a + (t_b - t_a) * (self.max_temperature - ta) / (tb - ta)
                cand = (t, int(j) + 1, "temperature")
            else:
                g = lambda t, j=j: self._use_at(model, hist, sol, i, t, j) - 1.0  # noqa: E731
                t = brentq(g, t_a, t_b, xtol=1e-9, rtol=1e-13) if g(t_a) < 0 < g(t_b) else t_b
                cand = (t, int(j) + 1, "tension")
            if best is None or cand[0] < best[0]:
                best = cand
        t = float(best[0])
        w = (t - t_a) / (t_b - t_a)
        temp = (1.0 - w) * hist.hottest[i - 1, best[1] - 1] + w * hist.hottest[i, best[1] - 1]
        return Crossing(
            t, best[1], best[2], float(model.capsule_radius(sol(t))) - model.chain.earth_radius, float(temp)
        )

    def _use_at(self, model, hist: _History, sol, i: int, t: float, j: int) -> float:
        """Share of link j's strength in use at time t inside march interval i (temperature linear there)."""
        w = (t - hist.times[i - 1]) / (hist.times[i] - hist.times[i - 1])
        temp = (1.0 - w) * hist.temp[i - 1] + w * hist.temp[i]
        lost = (1.0 - w) * hist.recession[i - 1] + w * hist.recession[i]
        one = self._march(model, sol(np.array([t])), np.array([t]), temp, hist.absorbed[i], hist.radiated[i], lost)
        return float(one.use[0, j])

    def commit(self, model, t_end: float, sol, hist: _History, crossing: Crossing | None) -> _History:
        """Accept the step's march up to t_end (s), re-marching the last interval if the step was cut short."""
        if t_end < hist.times[-1]:
            keep = hist.times < t_end
            times = np.append(hist.times[keep], t_end)
            hist = self._march(
                model, sol(times), times, self.temp, self.absorbed, self.radiated, self.recession, self._first(model)
            )
        k = self.intact * self.points
        self.temp[:k], self.absorbed[:k], self.radiated[:k] = hist.temp[-1], hist.absorbed[-1], hist.radiated[-1]
        self.recession[:k] = hist.recession[-1]
        self.t = t_end
        self.last = hist
        self._track(model, hist, crossing, sol)
        self._refine_loads(model, hist, sol)
        return hist

    def _refine_loads(self, model, hist: _History, sol):
        """Raise the peak tension and loads to their maxima between march points: where a series reaches the
        run's peak in this march, sample the dense output at REFINE_POINTS over the intervals either side."""
        if not self.intact or hist.times.size < 2:
            return
        rows = set()
        for series, peak in (
            (hist.tension.max(axis=1), self.peak_tension),
            (hist.load[:, 0], self.peak_attachment_load),
            (hist.load.max(axis=1), self.peak_load),
        ):
            i = int(np.argmax(series))
            if series[i] >= peak:
                rows.add(i)
        last = hist.times.size - 1
        for i in rows:
            times = np.linspace(hist.times[max(i - 1, 0)], hist.times[min(i + 1, last)], REFINE_POINTS)
            temp = hist.temp[i]  # the loads do not depend on it
            one = self._march(model, sol(times), times, temp, temp, temp, hist.recession[i])
            self.peak_tension = max(self.peak_tension, float(one.stats[0]))
            self.peak_attachment_load = max(self.peak_attachment_load, float(one.stats[1]))
            self.peak_load = max(self.peak_load, float(one.stats[2]))

    def _track(self, model, hist: _History, crossing: Crossing | None, state_at):
        if not self.intact:
            return
        tension, attachment, load, use, temp, i, m, _ = hist.stats
        self.peak_tension = max(self.peak_tension, tension)
        self.peak_attachment_load = max(self.peak_attachment_load, attachment)
        self.peak_load = max(self.peak_load, load)
        self.peak_use = max(self.peak_use, use)
        if hist.recession.size:
            self.peak_recession = max(self.peak_recession, float(hist.recession[-1].max()))
        if temp > self.peak_temperature:
            i, m = int(i), int(m)
            self.peak_temperature = float(temp)
            self.peak_temperature_time = float(hist.times[i])
            self.peak_temperature_altitude = self._point_altitude(model, state_at(hist.times[i]), m)
        if self.would_break is None and crossing is not None:
            self.would_break = crossing

    def _point_altitude(self, model, y: np.ndarray, m: int) -> float:
        """Altitude (m) of drag point m in state y of the model."""
        r = model.node_positions(y)
        j, p = divmod(m, self.points)
        s = model.chain.quad_s[p]
        return float(np.linalg.norm(r[j] + s * (r[j + 1] - r[j])) - model.chain.earth_radius)

    def burning(self) -> bool:
        """Whether an attached point has burnt or is at or above the fibre's oxidation onset."""
        k = self.intact * self.points
        onset = self.scenario.material.oxidation_onset_K
        return bool(k) and (self.recession[:k].max() > 0.0 or self.temp[:k].max() >= onset)

    def burnt_line(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Each attached link's mean diameter (m) and mean section as a share of its own, over its drag points, as
        burnt so far; None while nothing has burnt."""
        k, p = self.intact, self.points
        lost = self.recession[: k * p].reshape(k, p)
        if not k or not lost.any():
            return None
        d = np.asarray(self.scenario.link_diameters[:k], float)
        left = np.clip(d[:, None] - lost, BURNT_THROUGH_LEFT * d[:, None], None) / d[:, None]
        return d * left.mean(axis=1), (left * left).mean(axis=1)

    def cut(self, link: int):
        """Links ``link`` and beyond leave (1-based); their points stop being marched."""
        self.intact = link - 1
        k = self.intact * self.points
        self.temp[k:] = np.nan
        self.recession[k:] = np.nan

    def at(self, t: float, model, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per link of the run (N,) at time t inside the last march, state y of the model: hottest point (K),
        load (N), share of the strength in use, broken (bool). The temperatures are the march's, linear
        between its points; the loads are evaluated at y. Broken links have NaN temperature, 0 load and use."""
        n = self.links
        temp, load, use = np.full(n, np.nan), np.zeros(n), np.zeros(n)
        broken = np.arange(1, n + 1) > self.intact
        hist = self.last
        k = self.intact
        if hist is not None and k:
            times = hist.times
            i = int(np.searchsorted(times, t))
            if i < len(times) and times[i] == t:  # a march point: read it
                temp[:k], load[:k], use[:k] = hist.hottest[i], hist.load[i], hist.use[i]
                return temp, load, use, broken
            if len(times) > 1:
                i = int(np.clip(np.searchsorted(times, t), 1, len(times) - 1))
                w = float(np.clip((t - times[i - 1]) / (times[i] - times[i - 1]), 0.0, 1.0))
                points = (1.0 - w) * hist.temp[i - 1] + w * hist.temp[i]
                lost = (1.0 - w) * hist.recession[i - 1] + w * hist.recession[i]
            else:
                points, lost = hist.temp[0], hist.recession[0]
            one = self._march(model, y[:, None], np.array([t]), points, points, points, lost)
            temp[:k], load[:k], use[:k] = one.hottest[0], one.load[0], one.use[0]
        return temp, load, use, broken
