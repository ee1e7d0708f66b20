"""scipy's RK45 and DOP853, step for step, compiled with numba: many steps per call, with dense output.

``Stepper`` integrates a model's compiled right-hand side (the rigid chain's or the elastic chain's kernel)
in chunks of up to ``CHUNK_STEPS`` steps; a chunk returns to Python only when it is full, reaches its time
bound or its stop test (a capsule radius or a coordinate passing a value), so that the per-step work in
Python (scipy's step, its dense output, the simulator's bookkeeping) is gone from the hot loop. The step
control is scipy's (``scipy.integrate._ivp.rk``: the same initial step, error norms, safety factor 0.9,
step factors 0.2-10, no growth right after a rejection) and so are the tableaus and the dense-output
polynomials, which are read from scipy itself. ``tests/test_stepper.py`` holds the first step to the bit;
after it the error estimate's round-off (a difference of nearly equal stages, summed in another order than BLAS
sums it) moves the step sizes at about 1e-9, and the test holds both solutions converging to one motion
(``docs/modelling.md``). The right-hand sides are autonomous: the stage times are not used.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.integrate import DOP853, LSODA, RK45

from tether_viz.physics import chain_compiled, elastic_compiled

SCIPY = {"RK45": RK45, "DOP853": DOP853, "LSODA": LSODA}
"""The reference path: scipy's solvers, one step at a time (LSODA has no compiled counterpart)."""
RIGID, ELASTIC = 0, 1
"""Which compiled right-hand side a stepper runs: ``chain_compiled`` or ``elastic_compiled``."""
METHODS = ("RK45", "DOP853")
CHUNK_STEPS = 256
"""Most steps in one compiled call. A break found after the chunk throws away at most this many steps."""
RUNNING, FINISHED, STOPPED, FAILED = 0, 1, 2, 3
"""A chunk's status: full (more to come), at its time bound, its stop test met, or failed (step too small)."""
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0  # scipy.integrate._ivp.rk


def subdivide(edges: np.ndarray, max_dt: float) -> np.ndarray:
    """The increasing times edges (s), each interval between them cut into equal parts of at most max_dt (s): the
    times of a march through integrator steps or samples (the edges themselves exactly; an empty interval adds
    nothing)."""
    spans = np.diff(edges)
    n = np.where(spans > 0.0, np.maximum(1, np.ceil(spans / max_dt - 1e-9)), 0).astype(int)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)  # 0..n_i-1 within interval i
    return np.append(np.repeat(edges[:-1], n) + np.repeat(spans / np.maximum(n, 1), n) * k, edges[-1])


def _tableau(method: str):
    """(A, B, E, E3, A_extra, dense, error order) of scipy's method; E3 and A_extra empty for RK45; dense is
    RK45's P (7, 4) or DOP853's D (4, 16)."""
    if method == "RK45":
        c = RK45
        return (c.A, c.B, c.E, np.zeros(0), np.zeros((0, 0)), c.P, c.error_estimator_order)
    c = DOP853
    return (c.A, c.B, c.E5, c.E3, c.A_EXTRA, c.D, c.error_estimator_order)


@njit(cache=True)
def _rhs(kind, y, prm, masses, quad_s, quad_w, intercept, slope):
    if kind == RIGID:
        return chain_compiled.derivatives(y, prm, masses, quad_s, quad_w, intercept, slope)
    return elastic_compiled.derivatives(y, prm, masses, quad_s, quad_w, intercept, slope)


@njit(cache=True)
def _rms(x):
    return math.sqrt(np.sum(x * x) / x.size)


@njit(cache=True)
def initial_step(kind, y0, f0, t_span, order, rtol, atol, prm, masses, quad_s, quad_w, intercept, slope):
    """scipy's ``select_initial_step`` (forward, no largest step) over an interval of t_span (s)."""
    if y0.size == 0:
        return math.inf
    if t_span == 0.0:
        return 0.0
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, t_span)
    f1 = _rhs(kind, y0 + h0 * f0, prm, masses, quad_s, quad_w, intercept, slope)
    d2 = _rms((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    return min(100.0 * h0, h1, t_span)


@njit(cache=True, inline="always")
def _combine(K, w, count):
    """Σ_{s < count} w[s] K[s] (n,), summed in that order, without temporaries."""
    n = K.shape[1]
    out = np.zeros(n)
    for s in range(count):
        ws = w[s]
        if ws != 0.0:
            for i in range(n):
                out[i] += ws * K[s, i]
    return out


@njit(cache=True, inline="always")
def _stage(y, K, w, count, h):
    """y + (Σ_{s < count} w[s] K[s]) h: a stage's state (scipy: y + np.dot(K[:s].T, a[:s]) * h)."""
    out = _combine(K, w, count)
    for i in range(y.shape[0]):
        out[i] = y[i] + out[i] * h
    return out


@njit(cache=True)
def _error_norm(dop853, K, h, y, y_new, rtol, atol, e, e3):
    """scipy's error norm of the step, with scale = atol + max(|y|, |y_new|) rtol: RK45's RMS of h K·E / scale;
    DOP853's blend of its 5th and 3rd order estimates."""
    n = y.shape[0]
    n5 = n3 = 0.0
    for i in range(n):
        scale = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
        err5 = 0.0
        for s in range(e.shape[0]):
            err5 += K[s, i] * e[s]
        if dop853:
            err3 = 0.0
            for s in range(e3.shape[0]):
                err3 += K[s, i] * e3[s]
            err5, err3 = err5 / scale, err3 / scale
            n3 += err3 * err3
        else:
            err5 = err5 / scale * h
        n5 += err5 * err5
    if not dop853:
        return math.sqrt(n5 / n)
    if n5 == 0.0 and n3 == 0.0:
        return 0.0
    return abs(h) * n5 / math.sqrt((n5 + 0.01 * n3) * n)


@njit(cache=True)
def advance(kind, dop853, t, y, f, h_abs, t_bound, rtol, atol, max_steps, stop_index, stop_value, stop_sign,
            a, b, e, e3, a_extra, dense, order, prm, masses, quad_s, quad_w, intercept, slope):
    """Up to max_steps accepted steps from (t, y), ẏ = f, next step size h_abs (s), towards t_bound (s).

    Stops after the first step whose end state meets the stop test: stop_sign · (value − stop_value) ≥ 0, the
    value being y[stop_index], or the capsule's radius (m) when stop_index < 0 (stop_sign 0: no test).
    Returns (status, steps m, times (m+1,), states (m+1, n), dense coefficients (m, 4 or 7, n), f and h_abs
    at the end, right-hand-side evaluations)."""
    n = y.shape[0]
    n_stages = b.shape[0]
    K = np.empty((n_stages + 1 + a_extra.shape[0], n))
    n_coef = 7 if dop853 else 4
    ts = np.empty(max_steps + 1)
    ys = np.empty((max_steps + 1, n))
    coef = np.empty((max_steps, n_coef, n))
    ts[0] = t
    ys[0] = y
    exponent = -1.0 / (order + 1)
    evals = 0
    m = 0
    status = RUNNING
    while m < max_steps:
        min_step = 10.0 * abs(np.nextafter(t, math.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if not h_abs >= min_step:  # also a NaN step (a state that is not finite)
                return FAILED, m, ts[: m + 1], ys[: m + 1], coef[:m], f, h_abs, evals
            t_new = min(t + h_abs, t_bound)
            h = t_new - t
            h_abs = abs(h)
            K[0] = f
            for s in range(1, n_stages):
                K[s] = _rhs(kind, _stage(y, K, a[s], s, h), prm, masses, quad_s, quad_w, intercept, slope)
            y_new = _combine(K, b, n_stages)
            for i in range(n):
                y_new[i] = y[i] + h * y_new[i]
            f_new = _rhs(kind, y_new, prm, masses, quad_s, quad_w, intercept, slope)
            K[n_stages] = f_new
            evals += n_stages
            err = _error_norm(dop853, K, h, y, y_new, rtol, atol, e, e3)
            if err < 1.0:
                factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err ** exponent)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            factor = _SAFETY * err ** exponent
            h_abs *= factor if factor > _MIN_FACTOR else _MIN_FACTOR  # NaN: the smallest factor, as scipy
            rejected = True
        if dop853:  # the extra stages and the 7th-degree interpolant (scipy's Dop853DenseOutput)
            for s in range(n_stages + 1, K.shape[0]):
                row = a_extra[s - n_stages - 1]
                K[s] = _rhs(kind, _stage(y, K, row, s, h), prm, masses, quad_s, quad_w, intercept, slope)
                evals += 1
            delta = y_new - y
            coef[m, 0] = delta
            coef[m, 1] = h * K[0] - delta
            coef[m, 2] = 2.0 * delta - h * (f_new + K[0])
            for r in range(dense.shape[0]):
                coef[m, 3 + r] = h * _combine(K, dense[r], K.shape[0])
        else:  # scipy's RkDenseOutput: Q = Kᵀ P
            for r in range(dense.shape[1]):
                coef[m, r] = _combine(K, dense[:, r], K.shape[0])
        t, y, f = t_new, y_new, f_new
        m += 1
        ts[m] = t
        ys[m] = y
        if t >= t_bound:
            status = FINISHED
            break
        if stop_sign != 0:
            value = y[stop_index] if stop_index >= 0 else (
                y[0] if kind == RIGID else math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]))
            if stop_sign * (value - stop_value) >= 0.0:
                status = STOPPED
                break
    return status, m, ts[: m + 1], ys[: m + 1], coef[:m], f, h_abs, evals


@njit(cache=True)
def dense_values(dop853, ts, ys, coef, times):
    """The dense output at times (k,) inside [ts[0], ts[-1]] (s): states (n, k)."""
    m = coef.shape[0]
    n = ys.shape[1]
    out = np.empty((n, times.shape[0]))
    for j in range(times.shape[0]):
        t = times[j]
        i = min(max(np.searchsorted(ts, t) - 1, 0), m - 1)  # step i spans ts[i]..ts[i+1]
        h = ts[i + 1] - ts[i]
        x = (t - ts[i]) / h
        c = coef[i]
        if dop853:
            acc = np.zeros(n)
            for r in range(c.shape[0]):
                acc += c[c.shape[0] - 1 - r]
                acc *= x if r % 2 == 0 else 1.0 - x
            out[:, j] = acc + ys[i]
        else:
            out[:, j] = h * (c[0] * x + c[1] * x ** 2 + c[2] * x ** 3 + c[3] * x ** 4) + ys[i]
    return out


@dataclass(frozen=True, eq=False)
class Chunk:
    """Accepted steps: times ts (m+1,) (s) and states ys (n, m+1) at their ends, and the dense output
    (``chunk(t)``: (n,) at a float t, (n, k) at times (k,), as scipy's dense output)."""

    ts: np.ndarray
    states: np.ndarray  # (m+1, n)
    coef: np.ndarray
    dop853: bool

    @property
    def ys(self) -> np.ndarray:
        return self.states.T

    def __call__(self, t):
        times = np.ascontiguousarray(np.atleast_1d(np.asarray(t, float)))
        out = dense_values(self.dop853, self.ts, self.states, self.coef, times)
        return out[:, 0] if np.ndim(t) == 0 else out


class Stepper:
    """Integrate ẏ = f(y) (the kernel ``kind``: RIGID or ELASTIC, with its packed arguments) with scipy's
    ``method`` from (t0, y0) to t_bound (s), with scipy's rtol and atol (scalar or (n,)), a chunk at a time.

    ``stop`` = (index, value, sign): end a chunk after the first step whose end state has
    sign · (y[index] − value) ≥ 0 (index −1: the capsule's radius, m); sign 0: no test."""

    def __init__(self, kind: int, method: str, kernel, t0: float, y0: np.ndarray, t_bound: float, rtol: float,
                 atol, stop=(-1, 0.0, 0)):
        self.kind, self.kernel = kind, tuple(kernel)
        self.dop853 = method == "DOP853"
        self.tableau = _tableau(method)
        self.t, self.y, self.t_bound = float(t0), np.ascontiguousarray(y0, float), float(t_bound)
        self.rtol = float(rtol)
        self.atol = np.ascontiguousarray(np.broadcast_to(atol, self.y.shape), float)
        self.stop = (int(stop[0]), float(stop[1]), int(stop[2]))
        self.f = _rhs(kind, self.y, *self.kernel)
        self.h_abs = initial_step(kind, self.y, self.f, self.t_bound - self.t, self.tableau[-1], self.rtol,
                                  self.atol, *self.kernel)
        self.evaluations = 2
        self.status = FINISHED if self.t >= self.t_bound else RUNNING

    def chunk(self, max_steps: int = CHUNK_STEPS) -> Chunk:
        """The next chunk of steps; sets ``status`` (RUNNING, FINISHED, STOPPED or FAILED)."""
        status, m, ts, ys, coef, f, h_abs, evals = advance(
            self.kind, self.dop853, self.t, self.y, self.f, self.h_abs, self.t_bound, self.rtol, self.atol,
            max_steps, *self.stop, *self.tableau, *self.kernel)
        self.status, self.f, self.h_abs = status, f, h_abs
        self.t, self.y = float(ts[-1]), ys[-1].copy()
        self.evaluations += evals
        return Chunk(ts, ys, coef, self.dop853)


@dataclass(frozen=True, eq=False)
class _ScipyStep:
    """One scipy step as a chunk: times (2,), states (2, n) and scipy's dense output."""

    ts: np.ndarray
    states: np.ndarray
    sol: object

    @property
    def ys(self) -> np.ndarray:
        return self.states.T

    def __call__(self, t):
        return self.sol(t)


def steps(model, method: str, compiled: bool, t0: float, y0: np.ndarray, t_bound: float, rtol: float,
          stop=(-1, 0.0, 0)):
    """Integrate the model (``physics.reentry``) from (t0, y0) to t_bound (s): yield (chunk, status, message)
    until the status is FINISHED or FAILED (then chunk may be None, and message says why).

    ``compiled`` and a model with a compiled right-hand side (``model.compiled_rhs``) and a method in METHODS:
    ``Stepper`` chunks; otherwise scipy's solver, one step a chunk. ``stop`` as in ``Stepper``."""
    atol = model.tolerances(y0, rtol)
    rhs = model.compiled_rhs
    if compiled and rhs is not None and method in METHODS:
        stepper = Stepper(rhs[0], method, rhs[1], t0, y0, t_bound, rtol, atol, stop)
        while stepper.status in (RUNNING, STOPPED):
            chunk = stepper.chunk()
            failed = stepper.status == FAILED
            yield chunk, stepper.status, "Required step size is less than spacing between numbers." if failed else ""
        return
    solver = SCIPY[method](model.derivatives, t0, y0, t_bound, rtol=rtol, atol=atol)
    while True:
        t_old, y_old = solver.t, solver.y
        try:
            message = solver.step()
        except (np.linalg.LinAlgError, FloatingPointError, ValueError) as err:
            message, solver.status = str(err), "failed"
        if solver.status == "failed":
            yield None, FAILED, str(message)
            return
        chunk = _ScipyStep(np.array([t_old, solver.t]), np.stack((y_old, solver.y)), solver.dense_output())
        yield chunk, FINISHED if solver.status == "finished" else RUNNING, ""
        if solver.status == "finished":
            return
