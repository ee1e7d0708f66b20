"""The two models of the capsule and its tether behind one interface: the paper's rigid links in the
equatorial plane (``chain``) and the elastic tether in 3-D (``elastic``), for the simulator.

Both give, at a state y of their own layout: the state the integrator steps (``to_integrator``, and back:
``from_integrator``), its right-hand side and absolute tolerances, the capsule's
radius, altitude and heat flux, the lowest node and its altitude (over a ``frames.Earth``), the forces as 3-D
arrays (``Forces3``), the energy and angular momentum, the tether march kernel, and the state after a break.
The rigid model's 3-D arrays have z = 0.
"""

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from tether_viz.physics import rigid_chain as ch
from tether_viz.physics import elastic as el
from tether_viz.physics import elastic_compiled
from tether_viz.physics import rigid_chain_compiled as chain_compiled
from tether_viz.physics import tether_heating_compiled as tether_compiled
from tether_viz.physics.stepper import StopTest
from tether_viz.physics.sutton_graves import sutton_graves


@dataclass(frozen=True)
class Forces3:
    """What a sample needs at one state (SI, inertial frame, 3-D): r, v (k+1, 3) of the attached nodes;
    tension (k,) (N); strain (k,) or None (rigid links do not stretch); capsule_drag, tether_force (3,) (N);
    density (kg/m³), knudsen, cd and relative_speed (m/s) at the capsule."""

    r: np.ndarray
    v: np.ndarray
    tension: np.ndarray
    strain: np.ndarray | None
    capsule_drag: np.ndarray
    tether_force: np.ndarray
    density: float
    knudsen: float
    cd: float
    relative_speed: float


def _stack(forces: list) -> Forces3:
    """Forces3 of many states: each field stacked along a leading axis."""
    first = forces[0]
    return Forces3(
        *(
            None if getattr(first, name) is None else np.array([getattr(f, name) for f in forces])
            for name in Forces3.__dataclass_fields__
        )
    )


def _pad3(a: np.ndarray) -> np.ndarray:
    """(…, 2) -> (…, 3) with z = 0."""
    a = np.asarray(a, float)
    return np.concatenate((a, np.zeros(a.shape[:-1] + (1,))), axis=-1)


class ReentryModel(Protocol):
    """What the stepper and the simulation use of a model (``Rigid``, ``Elastic``): states y of the model's own
    layout, (n_y,) or (n_y, n_t); SI units."""

    @property
    def links(self) -> int: ...  # links attached
    @property
    def march(self): ...  # the tether march of this model: ``tether_heating_compiled.march`` with its geometry
    @property
    def reach(self) -> float | None: ...  # the farthest a node can be from the capsule (m); None: unbounded
    @property
    def compiled_rhs(self) -> tuple | None: ...  # (compiled right-hand side, its kernel's arguments), or None
    def radius_test(self, radius: float, sign: int) -> StopTest: ...
    def derivatives(self, t: float, z: np.ndarray) -> np.ndarray: ...  # of the integrator's state
    def to_integrator(self, y: np.ndarray) -> np.ndarray: ...
    def from_integrator(self, z: np.ndarray, axis: int = -1) -> np.ndarray: ...
    def tolerances(self, y0: np.ndarray, rtol: float) -> np.ndarray: ...
    def capsule_radius(self, y): ...
    def capsule_altitude(self, y, earth): ...
    def lowest_altitude(self, y, earth): ...
    def heat_flux(self, nose_radius: float, y): ...
    def lowest_radius(self, y): ...
    def node_positions(self, y) -> np.ndarray: ...
    def evaluate(self, y) -> "Forces3": ...
    def evaluate_many(self, ys) -> "Forces3": ...
    def energy(self, f: "Forces3", y): ...
    def angular_momentum(self, f: "Forces3", y): ...
    def generalised(self, y) -> tuple[np.ndarray, np.ndarray]: ...
    def generalised_many(self, ys) -> tuple[np.ndarray, np.ndarray]: ...
    def with_atmosphere(self, atmosphere, earth_radius: float | None = None) -> "ReentryModel": ...
    def with_line(self, masses, diameters, stiffness) -> "ReentryModel": ...
    def cut(self, y, link: int) -> tuple["ReentryModel", np.ndarray]: ...


@dataclass(frozen=True, eq=False)
class Rigid:
    """The rigid chain (``chain.Chain``): state [R, θ, α_1..α_k, Ṙ, θ̇, α̇_1..α̇_k]."""

    chain: ch.Chain

    @property
    def links(self) -> int:
        return self.chain.links

    @property
    def march(self):
        return functools.partial(tether_compiled.march, chain_compiled.line_geometry, self.links)

    @property
    def reach(self) -> float:
        """The farthest a node can be from the capsule (m): the attached links' length."""
        return self.chain.link_length * self.links

    @property
    def compiled_rhs(self):
        """(the compiled right-hand side, the kernel's arguments), or None for the numpy reference."""
        return None if self.chain.kernel is None else (chain_compiled.derivatives, self.chain.kernel)

    def radius_test(self, radius: float, sign: int) -> StopTest:
        """The stepper's test of the capsule's radius (m) on the integrator's state: R is its component 0."""
        return StopTest(0, 1, radius, sign)

    def derivatives(self, t, y):
        return ch.derivatives(t, y, self.chain)

    def to_integrator(self, y):
        """The state the integrator steps: y itself."""
        return y

    def from_integrator(self, z, axis: int = -1):
        """The state of the integrator's z (along ``axis``): z itself."""
        return z

    def tolerances(self, y0: np.ndarray, rtol: float) -> np.ndarray:
        """Absolute tolerances scaled to each component: R (m), angles (rad), rates."""
        n_q = self.links + 2
        radius, speed = y0[0], np.hypot(y0[n_q], y0[0] * y0[n_q + 1])
        return rtol * np.concatenate(([radius], np.ones(n_q - 1), [speed], np.full(n_q - 1, speed / radius)))

    def capsule_radius(self, y):
        return y[0]

    def capsule_altitude(self, y, earth):
        """The capsule's altitude (m) over ``earth`` (a ``frames.Earth``): in the equatorial plane, at radius R."""
        return earth.altitude(y[0], 0.0, 0.0)

    def lowest_altitude(self, y, earth):
        """The lowest node's altitude (m): in the equatorial plane altitude grows with the radius on either shape."""
        return earth.altitude(self.lowest_radius(y), 0.0, 0.0)

    def heat_flux(self, nose_radius: float, y):
        """Sutton–Graves heat flux (W/m²) at the capsule, y (n_y,) or (n_y, n_t)."""
        chain, n = self.chain, self.links
        radius, radius_dot, theta_dot = y[0], y[n + 2], y[n + 3]
        w_t = radius * (theta_dot - chain.rotation)  # along-track wind-relative speed (eq. 12)
        density = chain.atmosphere.properties(np.asarray(radius) - chain.earth_radius)[0]
        return sutton_graves(density, np.hypot(radius_dot, w_t), nose_radius)

    def lowest_radius(self, y):
        """The smallest node radius (m): at a state (n_y,) or states (n_y, n_t)."""
        n = self.links
        z0 = y[0] * np.exp(1j * y[1])  # the capsule, as x + iy
        if not n:
            return np.abs(z0)
        z = z0 + np.cumsum(self.chain.link_length * np.exp(1j * (y[1] + y[2 : n + 2])), axis=0)
        return np.minimum(np.abs(z0), np.min(np.abs(z), axis=0))

    def node_positions(self, y) -> np.ndarray:
        """(k+1, 3) node positions (m)."""
        z = ch.node_positions(self.chain, y)
        return np.stack((z.real, z.imag, np.zeros(z.size)), axis=1)

    def evaluate(self, y) -> Forces3:
        f = ch.evaluate(self.chain, y)
        return Forces3(
            _pad3(f.r),
            _pad3(f.v),
            f.tension,
            None,
            _pad3(f.capsule_drag),
            _pad3(f.tether_force),
            f.density,
            f.knudsen,
            f.cd,
            f.relative_speed,
        )

    def evaluate_many(self, ys) -> Forces3:
        """``evaluate`` at states ys (n_y, k): every field with a leading axis k."""
        kernel = self.chain.kernel
        if kernel is None:
            return _stack([self.evaluate(ys[:, j]) for j in range(ys.shape[1])])
        n, k = self.links, ys.shape[1]
        r, v = np.zeros((k, n + 1, 3)), np.zeros((k, n + 1, 3))
        tension, diag = np.empty((k, n)), np.empty((k, 8))
        for j in range(k):
            _, tension[j], r[j, :, :2], v[j, :, :2], _, diag[j], _ = chain_compiled.evaluate(
                np.ascontiguousarray(ys[:, j]), *kernel
            )
        tether, drag = np.zeros((k, 3)), np.zeros((k, 3))
        drag[:, :2] = diag[:, :2]
        if n:  # eq. (B2): link 1's tension and its drag share
            phi = ys[1] + ys[2]
            tether[:, 0] = tension[:, 0] * np.cos(phi) + diag[:, 6]
            tether[:, 1] = tension[:, 0] * np.sin(phi) + diag[:, 7]
        return Forces3(r, v, tension, None, drag, tether, diag[:, 2], diag[:, 3], diag[:, 4], diag[:, 5])

    def energy(self, f: Forces3, y):
        """Σ ½ m v² − μ m / r (J) of the nodes (of one state, or (k,) of ``evaluate_many``'s)."""
        m = self.chain.masses
        v2, dist = np.sum(f.v * f.v, axis=-1), np.sqrt(np.sum(f.r * f.r, axis=-1))
        return 0.5 * (v2 @ m) - self.chain.mu * ((1.0 / dist) @ m)

    def angular_momentum(self, f: Forces3, y):
        """Σ m (r × v)_z (kg m²/s) about Earth's centre (of one state, or (k,))."""
        return (f.r[..., 0] * f.v[..., 1] - f.r[..., 1] * f.v[..., 0]) @ self.chain.masses

    def generalised(self, y) -> tuple[np.ndarray, np.ndarray]:
        n_q = self.links + 2
        return y[:n_q], y[n_q:]

    def generalised_many(self, ys) -> tuple[np.ndarray, np.ndarray]:
        """``generalised`` at states ys (n_y, k): (k, N+2) each."""
        n_q = self.links + 2
        return ys[:n_q].T, ys[n_q:].T

    def with_atmosphere(self, atmosphere, earth_radius: float | None = None) -> "Rigid":
        """The same model in another atmosphere (a table refreshed along the track) and, if given, with its air
        read at |r| − earth_radius (m; the datum put under the capsule)."""
        radius = self.chain.earth_radius if earth_radius is None else earth_radius
        return Rigid(dataclasses.replace(self.chain, atmosphere=atmosphere, earth_radius=radius))

    def with_line(self, masses, diameters, stiffness=None) -> "Rigid":
        """The same model with the attached line's node masses ((links+1,) kg, the capsule's first) and link
        diameters ((links,) m) changed: a line burning away. stiffness is the elastic line's (unused)."""
        chain = dataclasses.replace(self.chain, masses=np.array(masses, float), link_diameters=np.array(diameters))
        return Rigid(chain)

    def cut(self, y, link: int) -> tuple["Rigid", np.ndarray]:
        """The model and state after link ``link`` (1-based) breaks: the capsule keeps links 1..link-1."""
        kept, n = link - 1, self.links
        d = self.chain.link_diameters
        chain = dataclasses.replace(
            self.chain, masses=np.array(self.chain.masses[: kept + 1]), link_diameters=None if d is None else d[:kept]
        )
        return Rigid(chain), np.concatenate((y[: kept + 2], y[n + 2 : n + 4 + kept]))


@dataclass(frozen=True, eq=False)
class Elastic:
    """The elastic 3-D chain (``elastic.ElasticChain``): state [r_0..r_k, v_0..v_k], k the links attached; the
    integrator steps its link state [r_0, d_1..d_k, v_0, w_1..w_k] (``elastic.to_links``)."""

    chain: el.ElasticChain
    attached: int

    @property
    def links(self) -> int:
        return self.attached

    @property
    def march(self):
        return functools.partial(tether_compiled.march, elastic_compiled.line_geometry, self.attached)

    @property
    def reach(self) -> None:
        """None: a stretching line has no bound on how far a node is from the capsule."""
        return None

    @property
    def compiled_rhs(self):
        """(the compiled right-hand side of the link state, the kernel's arguments); None for the numpy
        reference."""
        return None if self.chain.kernel is None else (elastic_compiled.link_derivatives, self.chain.kernel)

    def radius_test(self, radius: float, sign: int) -> StopTest:
        """The stepper's test of the capsule's radius (m) on the integrator's state: |r_0|, its components 0-2."""
        return StopTest(0, 3, radius, sign)

    def derivatives(self, t, z):
        """ż of the link state z (``elastic.link_derivatives``)."""
        return el.link_derivatives(t, z, self.chain)

    def to_integrator(self, y):
        """The link state the integrator steps (``elastic.to_links``)."""
        return el.to_links(y)

    def from_integrator(self, z, axis: int = -1):
        """The node state of link state(s) z along ``axis`` (``elastic.from_links``)."""
        return el.from_links(z, axis)

    def tolerances(self, y0: np.ndarray, rtol: float) -> np.ndarray:
        """Absolute tolerances of the link state (``elastic.to_links``) from state y0: rtol × the capsule's radius
        |r_0| for its position (m) and × its speed |v_0| for its velocity (m/s); rtol × the natural link length ℓ
        for the link vectors d_i (m) and × ℓ |v_0| / |r_0| (a link turning at the orbital rate) for their rates
        w_i (m/s). A link vector's error is so held to about rtol ℓ in each component, whichever way the link
        points: its strain to about rtol, its tension to about rtol EA (N)."""
        r, v = el.unpack(y0)
        radius, speed = np.linalg.norm(r[0]), np.linalg.norm(v[0])
        ell, links = self.chain.link_length, 3 * (len(r) - 1)
        return rtol * np.concatenate(
            (np.full(3, radius), np.full(links, ell), np.full(3, speed), np.full(links, ell * speed / radius))
        )

    def capsule_radius(self, y):
        """(m) at a state (n_y,) or states (n_y, n_t)."""
        return np.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])

    def capsule_altitude(self, y, earth):
        """The capsule's altitude (m) over ``earth`` (a ``frames.Earth``), at a state (n_y,) or states (n_y, n_t)."""
        return earth.altitude(y[0], y[1], y[2])

    def lowest_altitude(self, y, earth):
        """The lowest node's altitude (m) over ``earth``: at a state (n_y,) or states (n_y, n_t)."""
        nodes = np.shape(y)[0] // 6
        r = np.reshape(y[: 3 * nodes], (nodes, 3) + np.shape(y)[1:])
        return np.min(earth.altitude(r[:, 0], r[:, 1], r[:, 2]), axis=0)

    def heat_flux(self, nose_radius: float, y):
        """Sutton–Graves heat flux (W/m²) at the capsule, y (n_y,) or (n_y, n_t)."""
        chain = self.chain
        nodes = np.shape(y)[0] // 6
        r, v = np.asarray(y[0:3]), np.asarray(y[3 * nodes : 3 * nodes + 3])
        w = v - chain.rotation * np.stack((-r[1], r[0], np.zeros_like(r[2])))  # v − Ω × r
        radius = np.sqrt(np.sum(r * r, axis=0))
        density = chain.atmosphere.properties(radius - chain.earth_radius)[0]
        return sutton_graves(density, np.sqrt(np.sum(w * w, axis=0)), nose_radius)

    def lowest_radius(self, y):
        """The smallest node radius (m): at a state (n_y,) or states (n_y, n_t)."""
        nodes = np.shape(y)[0] // 6
        r = np.reshape(y[: 3 * nodes], (nodes, 3) + np.shape(y)[1:])
        return np.min(np.sqrt(np.sum(r * r, axis=1)), axis=0)

    def node_positions(self, y) -> np.ndarray:
        return el.unpack(y)[0]

    def evaluate(self, y) -> Forces3:
        f = el.evaluate(self.chain, y)
        k = self.attached
        return Forces3(
            f.r,
            f.v,
            f.tension[:k],
            f.strain[:k],
            f.capsule_drag,
            f.tether_force,
            f.density,
            f.knudsen,
            f.cd,
            f.relative_speed,
        )

    def evaluate_many(self, ys) -> Forces3:
        """``evaluate`` at states ys (n_y, k): every field with a leading axis k."""
        return _stack([self.evaluate(ys[:, j]) for j in range(ys.shape[1])])

    def energy(self, f: Forces3, y):
        """(J) of a state (n_y,), or (k,) of states (n_y, k)."""
        if np.ndim(y) == 2:
            return np.array([el.energy(self.chain, y[:, j]) for j in range(y.shape[1])])
        return el.energy(self.chain, y)

    def angular_momentum(self, f: Forces3, y):
        """The component along Earth's axis (kg m²/s): the one J2 and the rotating air leave alone."""
        if np.ndim(y) == 2:
            return np.array([el.angular_momentum(self.chain, y[:, j])[2] for j in range(y.shape[1])])
        return float(el.angular_momentum(self.chain, y)[2])

    def generalised_many(self, ys) -> tuple[np.ndarray, np.ndarray]:
        """``generalised`` at states ys (n_y, k): (k, N+2) each."""
        pairs = [self.generalised(ys[:, j]) for j in range(ys.shape[1])]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def generalised(self, y) -> tuple[np.ndarray, np.ndarray]:
        """The rigid model's coordinates read off the 3-D state for display: the capsule's distance R, its
        angle θ about Earth's axis, the links' angles from its local vertical in its orbital plane (the
        plane of r_0 and v_0), and their rates (NaN: not defined for a stretching line)."""
        r, v = el.unpack(y)
        k = self.attached
        radius = np.linalg.norm(r[0])
        normal = np.cross(r[0], v[0])
        normal /= np.linalg.norm(normal)
        e_r = r[0] / radius
        e_t = np.cross(normal, e_r)
        d = np.diff(r, axis=0)
        alpha = np.arctan2(d @ e_t, d @ e_r) if k else np.zeros(0)
        q = np.concatenate(([radius, math.atan2(r[0, 1], r[0, 0])], alpha))
        q_dot = np.concatenate(([float(v[0] @ e_r), float((v[0] @ e_t) / radius)], np.full(k, np.nan)))
        return q, q_dot

    def with_atmosphere(self, atmosphere, earth_radius: float | None = None) -> "Elastic":
        """The same model in another atmosphere (a table refreshed along the track) and, if given, with its air
        read at |r| − earth_radius (m; the datum put under the capsule)."""
        radius = self.chain.earth_radius if earth_radius is None else earth_radius
        return Elastic(dataclasses.replace(self.chain, atmosphere=atmosphere, earth_radius=radius), self.attached)

    def with_line(self, masses, diameters, stiffness) -> "Elastic":
        """The same model with the attached line's node masses ((attached+1,) kg, the capsule's first), link
        diameters and EA ((attached,) m and N) changed: a line burning away. The detached links keep theirs."""
        k, c = self.attached, self.chain
        m, d, ea = np.array(c.masses, float), np.array(c.drag_diameters), np.array(c.link_stiffness)
        m[: k + 1], d[:k], ea[:k] = masses, diameters, stiffness
        return Elastic(dataclasses.replace(c, masses=m, link_diameters=d, stiffness=ea), k)

    def cut(self, y, link: int) -> tuple["Elastic", np.ndarray]:
        kept = link - 1
        return Elastic(self.chain, kept), el.detach(y, kept)
