"""Run a scenario: swing, release, reentry; hand each sample to the sinks as the integration goes.

``simulate(scenario, sinks)`` integrates the swing (DOP853) and the reentry (``[run] method``) on the rigid model
or the elastic one (``physics.reentry``), in chunks of steps from ``physics.stepper`` (compiled, up to 256 steps a
chunk; or one scipy step a chunk with ``[run] stepping = "scipy"``). For every chunk it locates the events
(brentq on the dense output), marches the tether and the heat shield, and emits the samples that fall on the
output grid (``t = k · output_step``, on the dense output), so a sink sees the run as it is integrated. A sink is
any object with the methods of ``Sink``.
"""

import dataclasses
import math
from dataclasses import dataclass
from collections.abc import Iterable
from typing import Protocol

import numpy as np
from scipy.optimize import brentq

from tether_viz.physics import rigid_chain as ch
from tether_viz.physics import elastic as el
from tether_viz.physics import motion_models as reentry_lib
from tether_viz.physics import stepper
from tether_viz.physics.motion_models import ReentryModel
from tether_viz.physics.stepper import StopTest
from tether_viz.physics import swing
from tether_viz.physics.atmosphere import Scaled, atmosphere_model
from tether_viz.physics.frames import WGS84_A_M, Earth, earth_rotation_angle, geocentric
from tether_viz.physics.heat_shield import HeatShield, PeakSearch
from tether_viz.physics.orbits import apsides, kepler_steps
from tether_viz.run.result import Event, Result, Sample, Stop, build_result
from tether_viz.run.samples import make_samples
from tether_viz.scenario.case import Scenario
from tether_viz.run.summary import summarise
from tether_viz.run.tether_state import TetherState


class Sink(Protocol):
    """What a recorder, viewer or progress bar implements to follow a run.

    ``start`` comes first, then ``sample`` and ``event`` in the order the run produces them, then
    ``finish`` with the Result (also for a failed or interrupted run), and ``close`` last, always, even
    when the run raised: a recorder finalises its file there (``close`` must tolerate a missing
    ``finish``).
    """

    def start(self, scenario: Scenario) -> None: ...
    def sample(self, sample: Sample) -> None: ...
    def event(self, event: Event) -> None: ...
    def finish(self, result: Result) -> None: ...
    def close(self) -> None: ...


@dataclass(frozen=True)
class _Phase:
    """A phase of the run: its name ("swing" or "reentry"), its model, the run's N links (the samples keep
    them all), and ``plane``: the rotation (3, 3) from the model's frame to the inertial one (the orbit's
    plane for the swing of a 3-D run; the identity otherwise)."""

    name: str
    model: ReentryModel
    links: int
    plane: np.ndarray


def reentry_chain(scenario: Scenario, atmosphere) -> ch.Chain:
    """The capsule and its N tether masses; each tether mass carries its link's mass (1/N of a uniform tether)."""
    n = scenario.links
    masses = np.concatenate(([scenario.capsule_mass], scenario.link_masses))
    s, w = ch.gauss_points(scenario.drag_points_per_link)
    return ch.Chain(
        masses=masses,
        link_length=scenario.tether_length / n if n else scenario.tether_length,
        mu=scenario.mu,
        earth_radius=scenario.earth_radius,
        rotation=scenario.earth_rotation,
        atmosphere=atmosphere,
        capsule_diameter=scenario.capsule_diameter,
        capsule_cd=scenario.capsule_cd,
        tether_diameter=scenario.tether_diameter,
        skin_friction=scenario.skin_friction,
        quad_s=s,
        quad_w=w,
        capsule_cd_scale=scenario.capsule_cd_scale,
        link_diameters=scenario.link_diameters if scenario.tapered else None,
    )


def reentry_model(scenario: Scenario, chain: ch.Chain):
    """The reentry model: the rigid chain itself, or its elastic 3-D counterpart (same masses, links, drag)."""
    if not scenario.three_d:
        return reentry_lib.Rigid(chain)
    elastic = el.ElasticChain.from_chain(chain, scenario.link_stiffness, scenario.damping_ratio, scenario.j2)
    return reentry_lib.Elastic(elastic, scenario.links)


NRLMSIS_REFRESH_S = 5.0
"""How often (s) NRLMSIS's altitude table is remade where the capsule is, and on WGS 84 the datum under a 3-D
chain. Along circular ground tracks a table 5 s old is within 0.54 % of pymsis at 80-150 km
(benchmarks/bench_msis.py); on a 51.6° entry the logged density is within 0.19 % of pymsis on the sphere and
0.61 % on WGS 84 (10 s: 0.37 % and 1.27 %; tests/test_simulate_msis.py holds it under 2 %)."""
NRLMSIS_BAND_FACTOR, NRLMSIS_SPEED_BOUND_M_S, NRLMSIS_MARGIN_M = 1.5, 12e3, 20e3
"""A refresh remakes the table within ±(1.5 tether lengths + 5 s × 12 km/s + 20 km) of the capsule's altitude:
no node of the chain (a line stretched 50 %, faster than escape speed) leaves that band before the next one."""
BURN_REFRESH_S, BURN_WATCH_S = 1.0, 10.0
"""How often (s) a line that burns (``material = "carbon"``) has its drag diameters, masses and stiffness remade from
the diameter its points have burnt away: every BURN_REFRESH_S once a point is at its oxidation onset or has burnt,
every BURN_WATCH_S before (docs/materials.md, "High-temperature fibres", measures the effect)."""
SWING_RTOL = 1e-10
"""Relative tolerance of the swing phase (a few dozen steps; it sets the release state)."""


class _Run:
    """State of one run: the sinks, the heat-flux peak search, the station after release."""

    def __init__(self, scenario: Scenario, sinks):
        self.scenario = scenario
        self.sinks = sinks
        self.samples: list[Sample] = []
        self.events: list[Event] = []
        self.peak = PeakSearch(scenario.nose_radius)
        self.station: tuple | None = None  # (t, r, v) of the station at release, in the swing's plane (2,)
        self.crossing = None  # the tether break that ended the last phase integrated
        self.tether_breaks: list[dict] = []  # time, altitude, link, cause and node altitude of each break
        self.tether_cut: dict = {}  # time and altitude where the capsule let the tether go
        self.heat: HeatShield | None = None
        self.tether: TetherState | None = None
        self.phase: _Phase | None = None  # the phase being integrated
        self.era0 = float(earth_rotation_angle(scenario.epoch))  # Earth rotation angle at t = 0 (rad)
        self.earth = Earth(scenario.earth_shape, scenario.earth_radius)  # what altitudes are measured from

    def emit_event(self, event: Event):
        self.events.append(event)
        for sink in self.sinks:
            sink.event(event)

    def emit(self, phase: _Phase, t: float, y: np.ndarray):
        """Emit the sample at time t (s), state y."""
        self.emit_all(phase, np.array([t]), lambda _: y[:, None])

    def emit_all(self, phase: _Phase, times: np.ndarray, sol):
        """Emit the samples at the times (k,) (s) of the dense output sol (states (n_y, k))."""
        if not times.size:
            return
        heat, reentry = self.heat, phase.name == "reentry"
        if reentry and heat.t is not None:
            profiles, absorbed, radiated = heat.advance_through(times)
        else:
            profiles = np.repeat(heat.u[None], times.size, axis=0)
            absorbed, radiated = np.full(times.size, heat.absorbed), np.full(times.size, heat.radiated)
        ys = sol(times)
        stations = self.stations_at(times) if reentry else None
        tether = [self.tether.at(t, phase.model, ys[:, j]) for j, t in enumerate(times)] if reentry else None
        for sample in make_samples(
            self.scenario, phase, times, ys, stations, (profiles, absorbed, radiated), tether, self.era0
        ):
            self.samples.append(sample)
            for sink in self.sinks:
                sink.sample(sample)

    def stations_at(self, times: np.ndarray):
        """The station's (r, v) (3,) at each time (s) on its Kepler orbit after the release; None before it."""
        if self.station is None:
            return [None] * times.size
        t0, r0, v0, plane = self.station
        r, v = kepler_steps(r0, v0, self.scenario.mu, times - t0)
        r3, v3 = np.pad(r, ((0, 0), (0, 1))) @ plane.T, np.pad(v, ((0, 0), (0, 1))) @ plane.T
        return list(zip(r3, v3))


def _integrate(
    run: _Run, phase: _Phase, t0: float, y0: np.ndarray, events: dict, stop_test: StopTest, until: float = math.inf
) -> tuple[Stop, str, float, np.ndarray]:
    """Integrate one phase from (t0, y0) until an event in ``events`` (Stop -> g(y), g taking a state (n_y,)
    or states (n_y, n_t)), a tether break or the time limit.

    The integrator hands over chunks of steps (``stepper.steps``; stop_test ends a chunk early, as there);
    each chunk's samples on the output grid, events, tether march, heat-shield steps and peak search are
    handled together. Returns (stop, detail, t, y) at the stop; a break returns Stop.TETHER_BREAK with the
    crossing in ``run.crossing``, reaching ``until`` (s) Stop.REFRESH.
    """
    scenario = run.scenario
    run.phase = phase
    model = phase.model
    if phase.name == "swing":  # short and smooth: integrate it tightly, its end is the release state
        method, rtol = "DOP853", SWING_RTOL
    else:
        method, rtol = scenario.method, scenario.rtol
    t_bound = min(scenario.max_time, until)
    step = scenario.output_step
    next_k = int(np.floor(t0 / step)) + 1
    g_old = {name: float(g(y0)) for name, g in events.items()}
    reentry = phase.name == "reentry"
    breakable = reentry and scenario.failure == "break"
    t_last, y_last = t0, y0
    for chunk, status, message in stepper.steps(
        model, method, scenario.stepping == "compiled", t0, y0, t_bound, rtol, stop_test
    ):
        if chunk is None:
            return Stop.INTEGRATOR_FAILURE, message, t_last, y_last
        ts, ys = chunk.ts, chunk.ys
        if ts.size > 1:
            stop = _first_event(events, g_old, chunk)
            crossing = None
            if reentry:
                hist = run.tether.advance(model, ts, chunk, step * _output_ks(next_k, float(ts[-1]), step))
                if breakable or run.tether.would_break is None:
                    crossing = run.tether.crossing(model, hist, chunk)
                if crossing is not None and stop is not None and crossing.t > stop[1]:
                    crossing = None
                if breakable and crossing is not None:
                    stop = (Stop.TETHER_BREAK, crossing.t)
            t_end = stop[1] if stop else float(ts[-1])
            if reentry:
                # up to the stop only: after a break the chunk's later steps are thrown away
                run.heat.add_steps(float(ts[0]), t_end, chunk, model)
                run.tether.commit(model, t_end, chunk, hist, crossing)
            ks = _output_ks(next_k, t_end, step)
            run.emit_all(phase, ks * step, chunk)
            next_k += ks.size
            if reentry:
                last = max(int(np.searchsorted(ts, t_end)), 1) if stop else ts.size - 1  # steps 1..last
                ends = ts[1 : last + 1].copy()
                states = ys[:, 1 : last + 1].copy()
                if stop:
                    ends[-1], states[:, -1] = t_end, chunk(t_end)
                run.peak.observe_steps(model, ts[:last], ends, chunk, model.heat_flux(scenario.nose_radius, states))
            if stop:
                run.crossing = crossing
                return stop[0], "", stop[1], chunk(stop[1])
            t_last, y_last = float(ts[-1]), ys[:, -1]
        if status == stepper.FAILED:
            return Stop.INTEGRATOR_FAILURE, message, t_last, y_last
        if status == stepper.FINISHED:
            return (Stop.REFRESH if t_bound < scenario.max_time else Stop.TIME_LIMIT), "", t_last, y_last
    raise AssertionError("the integrator ended without a status")  # stepper.steps always ends with one


def _output_ks(first: int, t: float, step: float) -> np.ndarray:
    """The output grid's indices k ≥ first with k · step ≤ t (s) (t / step may round either way)."""
    ks = np.arange(first, int(t / step) + 2)
    return ks[ks * step <= t]


def _events(model, earth: Earth, end_altitude: float, cut_altitude: float | None) -> dict:
    """The reentry's events, Stop -> g(y): the capsule down through the end altitude (m), a node at the ground,
    and, with a tether and a cut altitude (m), the capsule down through that. On the sphere in radii, as they always
    were (the same round-off)."""
    if earth.shape == "sphere":
        below = lambda altitude: lambda y: model.capsule_radius(y) - (earth.radius + altitude)  # noqa: E731
    else:
        below = lambda altitude: lambda y: model.capsule_altitude(y, earth) - altitude  # noqa: E731
    events = {Stop.END_ALTITUDE: below(end_altitude)}
    if model.links:
        events[Stop.GROUND] = lambda y: _above_ground(model, y, earth)
        if cut_altitude is not None:
            events[Stop.TETHER_CUT] = below(cut_altitude)
    return events


def _above_ground(model, y, earth: Earth):
    """The lowest node's altitude (m) at a state (n_y,); at states (n_y, k), where no node can reach the ground
    (capsule radius > the model's ``reach`` + the largest radius of the ground at every one), that bound instead
    (only its sign is used; on WGS 84 a node's height is at least its radius − a)."""
    sphere = earth.shape == "sphere"
    if np.ndim(y) == 2 and model.reach is not None:
        bound = model.capsule_radius(y) - (earth.radius if sphere else WGS84_A_M) - model.reach
        if np.min(bound) > 0.0:
            return bound
    return model.lowest_radius(y) - earth.radius if sphere else model.lowest_altitude(y, earth)


def _first_event(events: dict, g_old: dict, chunk) -> tuple | None:
    """(Stop, t) of the earliest event whose g changes sign (or reaches zero) over the chunk's steps, located by
    brentq on the dense output; None. Updates g_old to the values at the chunk's end."""
    stop = None
    for name, g in events.items():
        values = np.atleast_1d(g(chunk.ys)).astype(float)
        values[0] = g_old[name]
        before, after = values[:-1], values[1:]
        hit = np.flatnonzero((before != 0) & (np.sign(after) != np.sign(before)))
        if hit.size:
            i = int(hit[0])
            t_ev = brentq(lambda t: g(chunk(t)), chunk.ts[i], chunk.ts[i + 1], xtol=1e-9, rtol=1e-13)
            if stop is None or t_ev < stop[1]:
                stop = (name, t_ev)
        g_old[name] = float(values[-1])
    return stop


def simulate(scenario: Scenario, sinks: Iterable[Sink] = (), member: int = 0) -> Result:
    """Run the scenario: swing (unless the release state is given), release, reentry to the end altitude.

    ``member`` j > 0 runs member j of the scenario's ensemble: its release state (right after the swing's cut, or
    the given one) has the capsule's radius j ulps larger (``swing.member_release_state``); member 0 is the plain
    run, bit for bit. ``ensemble.run_ensemble`` runs all ``[run] ensemble`` members.

    Each sink's ``start`` is called first, then ``sample`` and ``event`` as the run is integrated, and
    ``finish`` with the Result, also when the run fails or is interrupted (KeyboardInterrupt: the
    result's stop_reason is "interrupted"), then ``close``, always.
    """
    sinks = tuple(sinks)
    try:
        for sink in sinks:
            sink.start(scenario)
        return _simulate(scenario, sinks, member)
    finally:
        for sink in sinks:
            sink.close()


def _simulate(scenario: Scenario, sinks: tuple, member: int = 0) -> Result:
    # NRLMSIS is tabulated where the capsule is from the release on (_Air); US 1976 stands in before it
    atmosphere = atmosphere_model(
        "us1976" if scenario.atmosphere == "nrlmsis2.1" else scenario.atmosphere, scenario.density_scale
    )
    run = _Run(scenario, sinks)
    chain = reentry_chain(scenario, atmosphere)
    model = reentry_model(scenario, chain)
    # the swing runs in its orbit's plane: a 3-D run turns it into the inertial frame; the rigid model
    # stays in the equatorial plane, turned about Earth's axis by the node and the argument of latitude
    turn = scenario.raan + scenario.argument_of_latitude
    plane = (
        el.rotation(scenario.inclination, scenario.raan, scenario.argument_of_latitude)
        if scenario.three_d
        else np.eye(3)
    )
    reentry = _Phase("reentry", model, scenario.links, np.eye(3))
    run.heat = HeatShield(scenario)
    run.tether = TetherState(scenario, scenario.links)
    release = {}
    stop, detail, t_stop, y_stop = Stop.INTERRUPTED, "", 0.0, None
    try:
        if scenario.swing:
            dumbbell = swing.dumbbell(
                scenario.mu,
                scenario.earth_radius,
                scenario.tether_length,
                scenario.capsule_mass,
                scenario.station_mass,
                atmosphere_model("none"),
            )
            phase = _Phase("swing", reentry_lib.Rigid(dumbbell), scenario.links, plane)
            y0 = swing.swing_start_state(
                scenario.mu,
                scenario.earth_radius + scenario.orbit_altitude,
                scenario.tether_length,
                scenario.capsule_mass,
                scenario.station_mass,
                scenario.swing_start,
            )
            if not scenario.three_d:
                y0[1] += turn
            run.emit_event(Event(0.0, "swing_start", "tether at swing_start_deg from the local vertical"))
            run.emit(phase, 0.0, y0)
            # the capsule starts ahead, α < 0 in its frame, and swings up through α = 0 (the vertical)
            cut = scenario.cut_angle
            stop, detail, t_stop, y_stop = _integrate(
                run, phase, 0.0, y0, {Stop.RELEASE: lambda y: y[2] - cut}, StopTest(2, 1, cut, 1)
            )  # α, component 2
            if stop != Stop.RELEASE:
                return _finish(run, reentry, stop, detail, t_stop, y_stop, release)
            f = ch.evaluate(dumbbell, y_stop)
            run.station = (t_stop, f.r[1].copy(), f.v[1].copy(), plane)
            release["station_apsides"] = apsides(f.r[1], f.v[1], scenario.mu)
            release["capsule_apsides"] = apsides(f.r[0], f.v[0], scenario.mu)
            release["swing_duration"] = t_stop
            y_rigid = swing.tether_at_release(y_stop, scenario.links)
        else:
            t_stop = 0.0
            y_rigid = swing.given_release_state(
                scenario.earth_radius,
                scenario.release_altitude,
                scenario.release_speed,
                scenario.release_flight_path_angle,
                scenario.links,
            )
            if not scenario.three_d:
                y_rigid[1] += turn
        y_rigid = swing.member_release_state(y_rigid, member)  # member 0: y_rigid itself
        y_release = (
            y_rigid
            if not scenario.three_d
            else el.from_rigid(
                chain,
                y_rigid,
                scenario.inclination,
                scenario.raan,
                y_rigid[1] + scenario.argument_of_latitude,
                stiffness=model.chain.link_stiffness,
            )
        )
        air = _Air(scenario, run.era0)
        if air.changes:
            model = air.apply(model, t_stop, y_release)
            reentry = _Phase("reentry", model, scenario.links, np.eye(3))
        run.heat.start(t_stop, model, y_release)
        run.tether.start(t_stop, model, y_release)
        run.emit(reentry, t_stop, y_release)
        release["sample"] = run.samples[-1]
        run.emit_event(
            Event(
                t_stop,
                "release",
                "tether cut at the station" if scenario.swing else "release state given in the scenario",
            )
        )
        y_start = y_release
        cut_now = _events(reentry.model, run.earth, scenario.end_altitude, scenario.cut_altitude).get(Stop.TETHER_CUT)
        if cut_now is not None and cut_now(y_start) <= 0.0:  # released at or below the cut altitude: let go now
            reentry, y_start = _cut_loose(run, reentry, t_stop, y_start)
        burns = scenario.links > 0 and scenario.material.oxidation_onset_K < math.inf
        next_air = t_stop + air.refresh_s if air.refreshed else math.inf
        while True:
            events = _events(reentry.model, run.earth, scenario.end_altitude, scenario.cut_altitude)
            # a chunk ends where the capsule passes the end altitude over the model's datum (the sphere's: exact)
            end_radius = reentry.model.chain.earth_radius + scenario.end_altitude
            next_burn = t_stop + (BURN_REFRESH_S if run.tether.burning() else BURN_WATCH_S) if burns else math.inf
            stop, detail, t_stop, y_stop = _integrate(
                run,
                reentry,
                t_stop,
                y_start,
                events,
                reentry.model.radius_test(end_radius, -1),
                min(next_air, next_burn),
            )
            air_due = next_air <= next_burn
            if stop in (Stop.TETHER_BREAK, Stop.TETHER_CUT) or stop == Stop.REFRESH and air_due:
                next_air = t_stop + air.refresh_s if air.refreshed else math.inf
            if stop == Stop.TETHER_BREAK:
                reentry, y_start = _break(run, reentry, t_stop, y_stop)
            elif stop == Stop.TETHER_CUT:
                reentry, y_start = _cut_loose(run, reentry, t_stop, y_stop)
            elif stop == Stop.REFRESH:
                y_start = y_stop
                model = air.apply(reentry.model, t_stop, y_stop) if air_due else reentry.model
                reentry = dataclasses.replace(reentry, model=_burnt(model, run.tether) if burns else model)
            else:
                break
        if stop == Stop.END_ALTITUDE and scenario.end_altitude == 0.0:
            stop = Stop.GROUND
        return _finish(run, reentry, stop, detail, t_stop, y_stop, release)
    except KeyboardInterrupt:
        return _finish(run, reentry, Stop.INTERRUPTED, "", t_stop, None, release)


class _Air:
    """The reentry's atmosphere and the datum its altitude is read from. The models read the air at |r| − R, R
    their chain's earth_radius: the sphere's radius, or on WGS 84 the datum under the capsule (``Earth.datum_radius``:
    the equatorial radius for the rigid chain, which stays on the equator; along a 3-D track remade every
    ``NRLMSIS_REFRESH_S`` of simulated time). US 1976 and vacuum stay as they are; NRLMSIS 2.1 is tabulated in
    altitude where the capsule is, at the shape's latitude, and remade as often (the integrator restarts there)."""

    def __init__(self, scenario: Scenario, era0: float):
        self.scenario, self.era0 = scenario, era0
        self.earth = Earth(scenario.earth_shape, scenario.earth_radius)
        nrlmsis, wgs84 = scenario.atmosphere == "nrlmsis2.1", scenario.earth_shape == "wgs84"
        self.refreshed = nrlmsis or wgs84 and scenario.three_d and scenario.atmosphere != "none"
        self.changes = nrlmsis or wgs84  # the model from the release on is not the one made before it
        self.refresh_s = NRLMSIS_REFRESH_S
        self.table = None
        if nrlmsis:
            from tether_viz.physics import msis  # pymsis only when this model is asked for

            f107, f107a, ap = scenario.space_weather
            self.table = msis.Msis(f107, f107a, ap, scenario.epoch)
            self.first = True

    def apply(self, model, t: float, y: np.ndarray):
        """The model from time t (s), state y on: its datum under the capsule (where it will be half-way to the next
        refresh, so that the datum is off by half as much as the capsule moves in latitude), NRLMSIS tabulated over
        the point under it (the whole table at the first call, then the band of altitudes the chain can reach
        before the next refresh; geodetic latitude on WGS 84, geocentric on the sphere, altitude offset 0)."""
        sc = self.scenario
        f = model.evaluate(y)
        x, y_, z = (float(c) for c in f.r[0])
        ahead = f.r[0] + (0.5 * self.refresh_s if self.refreshed else 0.0) * f.v[0]
        radius = self.earth.datum_radius(*(float(c) for c in ahead))
        if self.table is None:
            return model.with_atmosphere(model.chain.atmosphere, radius)
        lat = math.degrees(float(self.earth.latitude(x, y_, z)))
        lon = math.degrees(geocentric(x, y_, z, self.era0 + sc.earth_rotation * t)[1])
        altitude = math.sqrt(x * x + y_ * y_ + z * z) - radius
        reach = NRLMSIS_BAND_FACTOR * sc.tether_length + NRLMSIS_REFRESH_S * NRLMSIS_SPEED_BOUND_M_S + NRLMSIS_MARGIN_M
        self.table = self.table.at(
            t, lat, lon, altitude_offset_m=0.0, band_m=None if self.first else (altitude - reach, altitude + reach)
        )
        self.first = False
        return model.with_atmosphere(
            self.table if sc.density_scale == 1.0 else Scaled(self.table, sc.density_scale), radius
        )


def _burnt(model, tether: TetherState):
    """The model with its attached links' drag diameters, masses and stiffness as the line has burnt so far (their
    mean over each link's drag points); the model itself while nothing has burnt."""
    burnt = tether.burnt_line()
    if burnt is None:
        return model
    diameters, sections = burnt
    sc, k = tether.scenario, tether.intact
    masses = np.concatenate(([sc.capsule_mass], np.asarray(sc.link_masses[:k]) * sections))
    return model.with_line(masses, diameters, np.asarray(sc.link_stiffness[:k]) * sections)


def _break(run: _Run, reentry: _Phase, t: float, y: np.ndarray) -> tuple[_Phase, np.ndarray]:
    """Cut the chain at the crossing's link: the capsule keeps the links inside it, the rest leaves.

    Returns the new reentry phase and its state at t (the kept coordinates and rates are unchanged)."""
    crossing = run.crossing
    model = reentry.model
    kept = crossing.link - 1
    r = model.node_positions(y)
    sphere = run.earth.shape == "sphere"
    altitude = (
        model.capsule_radius(y) - run.scenario.earth_radius if sphere else float(model.capsule_altitude(y, run.earth))
    )
    run.tether_breaks.append(
        {
            "time": t,
            "altitude": altitude,
            "link": crossing.link,
            "cause": crossing.cause,
            "point_altitude": float(np.linalg.norm(r[kept])) - run.scenario.earth_radius
            if sphere
            else float(run.earth.altitude(*r[kept])),
        }
    )
    left = float(run.scenario.material.strength_fraction(crossing.temperature))
    run.emit_event(
        Event(
            t,
            "tether_break",
            f"link {crossing.link} broke ({crossing.cause}) at "
            f"{altitude / 1e3:.2f} km, {crossing.temperature:.0f} K, "
            f"{100 * left:.0f} % of its strength left; {kept} of {reentry.links} links remain",
        )
    )
    run.tether.cut(crossing.link)
    new_model, y_new = model.cut(y, crossing.link)
    return _Phase("reentry", new_model, reentry.links, reentry.plane), y_new


def _cut_loose(run: _Run, reentry: _Phase, t: float, y: np.ndarray) -> tuple[_Phase, np.ndarray]:
    """The capsule lets the whole tether go at [tether] cut_altitude_km: link 1 detached, the capsule goes on alone.

    Returns the new reentry phase and its state at t (the capsule's coordinates and rates unchanged)."""
    model = reentry.model
    altitude = (
        model.capsule_radius(y) - run.scenario.earth_radius
        if run.earth.shape == "sphere"
        else float(model.capsule_altitude(y, run.earth))
    )
    run.tether_cut = {"time": t, "altitude": altitude}
    run.emit_event(
        Event(t, "tether_cut", f"the capsule let the tether go at {altitude / 1e3:.2f} km ({model.links} links)")
    )
    run.tether.cut(1)
    new_model, y_new = model.cut(y, 1)
    return _Phase("reentry", new_model, reentry.links, reentry.plane), y_new


def _finish(run: _Run, reentry: _Phase, stop: Stop, detail: str, t_stop: float, y_stop, release: dict) -> Result:
    """Emit the last sample and the end events, build the Result and hand it to the sinks."""
    scenario = run.scenario
    if y_stop is not None and run.samples and t_stop > run.samples[-1].t:
        run.emit(run.phase, t_stop, y_stop)
    peak = run.peak.refine()
    if peak is not None:  # (t, W/m², the capsule's altitude over the scenario's Earth)
        sphere = run.earth.shape == "sphere"
        peak = (peak[0], peak[1], peak[2] - scenario.earth_radius if sphere else float(run.earth.altitude(*peak[3])))
        run.emit_event(Event(peak[0], "peak_heat_flux", f"{peak[1]:.6g} W/m²"))
    run.emit_event(
        Event(run.samples[-1].t if run.samples else 0.0, "end", f"{stop.value}: {detail}" if detail else stop.value)
    )
    summary = summarise(
        scenario, run.samples, release, peak, stop, detail, run.tether, run.tether_breaks, run.tether_cut
    )
    result = build_result(scenario, run.samples, run.events, summary, run.heat.grid.x)
    for sink in run.sinks:
        sink.finish(result)
    return result
