"""Integration of one phase up to the first armed guard crossing.

This is the loop of :func:`scipy.integrate.solve_ivp` (scipy's ``OdeSolver``
classes, DOP853 by default, stepping and dense output untouched) with an event
layer of our own: guards are found by sign changes between accepted steps and
located by Brent's method on the solver's dense output, exactly as ``solve_ivp``
does, but each crossing is then checked against the guard's *arming rule*.
``solve_ivp``'s event API has no notion of arming, and emulating it with
discontinuous event functions breaks its root finder; see ``docs/numerics.md``.

Two shortcuts keep the arithmetic and save Python time (``docs/performance.md``):
scipy's DOP853 interpolant is evaluated in Python floats (:func:`_dop853_evaluator`),
and the generated right-hand sides' tuples reach scipy's Runge-Kutta stages without
a conversion to arrays (:func:`_lean_rhs`).  Both are checked bitwise against scipy's
public calls once per process and fall back to them otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import DOP853, LSODA, RK23, RK45, Radau, BDF
from scipy.optimize import brentq

from .model import DomainError

try:  # scipy's DOP853 interpolant: a private class, evaluated in Python floats by _dop853_evaluator
    from scipy.integrate._ivp.rk import Dop853DenseOutput as _Dop853DenseOutput
except ImportError:  # pragma: no cover - a scipy without it: the public call is used
    _Dop853DenseOutput = None

__all__ = ["PhaseResult", "integrate_phase", "METHODS"]

METHODS = {"DOP853": DOP853, "RK45": RK45, "RK23": RK23, "Radau": Radau, "BDF": BDF,
           "LSODA": LSODA}


@dataclass
class PhaseResult:
    """What happened in one phase.

    ``status`` is ``"event"`` (``guard`` fired at ``t_event``), ``"time_limit"``
    (``t_max`` reached), ``"failed"`` (integrator failure, ``message``) or
    ``"invalid"`` (the vector field or a guard raised :class:`DomainError`; ``t_end``,
    ``x_end`` are the last accepted step and ``message`` the error's).
    ``t``/``x`` hold the accepted steps (and the event point) when recorded.
    """

    status: str
    t_end: float
    x_end: np.ndarray
    guard: object = None
    message: str = ""
    t: list = None
    x: list = None
    nfev: int = 0


#: Explicit Runge-Kutta solvers call only ``self.fun`` (never the vectorized or
#: Jacobian wrappers), so their wrapper chain can be shortened safely.
_EXPLICIT = (DOP853, RK45, RK23)


def _lean_rhs(solver, rhs, tuples=False):
    """Replace the solver's two-level wrapper of ``rhs`` by one.

    scipy wraps ``rhs`` twice (an ``nfev`` counter around a dtype conversion),
    about a microsecond per call, and a DOP853 step makes twelve calls: with
    generated scalar right-hand sides the wrappers cost as much as the model.
    With ``tuples`` a tuple returned by ``rhs`` (what the generated modules return) is
    passed on unconverted: scipy's Runge-Kutta code only stores it into its stage
    array (``K[s] = f``, the same float64 values ``np.asarray`` would make) and adds
    it to an array; :func:`_tuples_ok` checks that per solver class once per process.
    Anything else is converted as scipy converts it.  The arithmetic is unchanged:
    results are bitwise identical.
    """
    asarray = np.asarray
    if tuples:
        def fun(t, y):
            solver.nfev += 1
            f = rhs(t, y)
            return f if type(f) is tuple else asarray(f, dtype=float)
    else:
        def fun(t, y):
            solver.nfev += 1
            return asarray(rhs(t, y), dtype=float)

    solver.fun = fun


_TUPLES_OK = {}  # solver class -> bool (see _tuples_ok)


def _tuples_ok(solver_cls):
    """Whether ``solver_cls`` steps bitwise alike on tuples and on arrays (checked once).

    Integrates a small test system both ways (a rejected first step, steps up to the
    end of the interval, a dense output in every step) and compares times, states,
    derivatives, ``nfev`` and interpolated values bitwise; any difference or error
    keeps the conversion to arrays.
    """
    ok = _TUPLES_OK.get(solver_cls)
    if ok is None:
        import math

        def f(t, y):
            a, b, c = y.tolist()
            return (b, -math.sin(a) + 0.1 * c * math.cos(t), -c * b)

        try:
            runs = []
            for tuples in (False, True):
                s = solver_cls(f, 0.0, np.array([1.0, 0.0, 0.5]), 7.5, rtol=1e-6, atol=1e-6,
                               first_step=2.0)
                _lean_rhs(s, f, tuples)
                out = []
                while s.status == "running":
                    s.step()
                    d = s.dense_output()
                    tm = 0.5 * (s.t_old + s.t)
                    out.append((s.status, s.t, s.y.tobytes(), np.asarray(s.f, dtype=float).tobytes(),
                                s.nfev, np.asarray(d(tm), dtype=float).tobytes()))
                runs.append(out)
            ok = runs[0] == runs[1] and len(runs[0]) > 1
        except Exception:  # noqa: BLE001 - any surprise: keep scipy's conversion
            ok = False
        _TUPLES_OK[solver_cls] = ok = bool(ok)
    return ok


def _dop853_evaluator(dense):
    """``dense(t)`` for a scalar ``t`` in Python floats, or None if ``dense`` is not as expected.

    scipy's ``Dop853DenseOutput._call_impl`` evaluates ``y = 0``, then for the rows
    ``F[6], F[5], ..., F[0]`` in turn ``y += F[k]`` and ``y *= x`` or ``y *= 1 - x``
    (alternating, starting with ``x = (t - t_old) / h``), and ``y += y_old``: elementwise
    IEEE additions and multiplications on small arrays.  The same operations in the
    same order on Python floats give the same bits at a fraction of the cost of the
    array operations (a dense evaluation is most of one Brent iteration).  The
    attributes read (``F``, ``y_old``, ``t_old``, ``h``) are scipy's private ones: their
    absence or another layout returns None (the caller then uses the public call),
    and :func:`_fast_dense_ok` checks once per process that the two agree bitwise.
    """
    F = getattr(dense, "F", None)
    y_old = getattr(dense, "y_old", None)
    t_old = getattr(dense, "t_old", None)
    h = getattr(dense, "h", None)
    if not (isinstance(F, np.ndarray) and isinstance(y_old, np.ndarray) and F.dtype == np.float64
            and y_old.dtype == np.float64 and F.ndim == 2 and F.shape[0] == 7
            and y_old.shape == (F.shape[1],) and t_old is not None and h is not None):
        return None
    cols = tuple(zip(*F.tolist(), y_old.tolist()))  # per component: F[0..6], y_old
    t_old, h = float(t_old), float(h)
    array = np.array

    def evaluate(t):
        x = (t - t_old) / h
        x1 = 1 - x
        return array([(((((((0.0 + f6) * x + f5) * x1 + f4) * x + f3) * x1 + f2) * x + f1) * x1
                       + f0) * x + y0 for f0, f1, f2, f3, f4, f5, f6, y0 in cols])

    return evaluate


_FAST_DENSE = None  # None: not checked yet; then True/False (see _fast_dense_ok)


def _fast_dense_ok():
    """Whether :func:`_dop853_evaluator` reproduces scipy's interpolant bitwise here.

    Checked once per process on a random interpolant (several sizes, points inside
    and outside the step); any difference or error disables the Python-float path.
    """
    global _FAST_DENSE
    if _FAST_DENSE is None:
        ok = _Dop853DenseOutput is not None
        try:
            rng = np.random.default_rng(20261212)
            for n in (1, 4, 7):
                t_old, t1 = 0.3 + rng.random(), 1.7 + rng.random()
                F = rng.standard_normal((7, n)) * 10.0 ** rng.integers(-12, 3, (7, n))
                dense = _Dop853DenseOutput(t_old, t1, rng.standard_normal(n), F)
                ev = _dop853_evaluator(dense)
                ts = [t_old, t1, 0.5 * (t_old + t1), t_old - 0.1, t1 + 0.1,
                      *(t_old + (t1 - t_old) * rng.random(12))]
                ok = ok and ev is not None and all(
                    ev(t).tobytes() == np.asarray(dense(t), dtype=float).tobytes() for t in ts)
        except Exception:  # noqa: BLE001 - any surprise: use the public call
            ok = False
        _FAST_DENSE = bool(ok)
    return _FAST_DENSE


def _dense(solver):
    """The solver's dense output over its last step, as a callable of a scalar time.

    scipy's DOP853 interpolant is evaluated in Python floats (:func:`_dop853_evaluator`,
    bitwise the same values); every other solver's through its public ``__call__``.
    """
    dense = solver.dense_output()
    if type(dense) is _Dop853DenseOutput and _fast_dense_ok():
        ev = _dop853_evaluator(dense)
        if ev is not None:
            return ev
    return dense


_BRENT_RTOL = 4 * np.finfo(float).eps


def integrate_phase(rhs, t0, x0, guards, t_max, tol, *, method="DOP853", record=True,
                    max_step=np.inf):
    """Integrate ``dx/dt = rhs(t, x)`` from ``(t0, x0)`` until an armed guard fires.

    Parameters
    ----------
    rhs : callable
    t0, x0 : float, array
    guards : sequence of Guard
    t_max : float
        Absolute time limit of the phase.
    tol : Tolerances
    method : str
        A scipy ``OdeSolver`` name (``"DOP853"``, ``"RK45"``, ``"Radau"``, ...).
    record : bool
        Keep every accepted step (for trajectories); False for step maps.
    max_step : float
        Largest step the solver may take (smaller values make plotted curves
        smoother and protect against two guard crossings inside one step).

    Notes
    -----
    A guard is tested for a sign change between consecutive evaluation points of
    each accepted step: its two ends and, with ``tol.guard_samples = n > 0``, ``n``
    equally spaced interior points evaluated on the step's dense output.  Two
    crossings inside one step cancel in the sign test at the ends; the interior
    points find them whenever the excursion beyond the guard lasts longer than
    ``h / (n + 1)`` (``h`` the step, at most ``max_step``).  Subintervals are
    examined in time order, so the earliest armed crossing ends the phase, and
    with ``n = 0`` the test is the plain end-point one (see ``docs/numerics.md``).
    """
    try:
        solver_cls = METHODS[method]
    except KeyError:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}") from None
    x0 = np.asarray(x0, dtype=float)
    solver = solver_cls(rhs, t0, x0, t_max, rtol=tol.rtol, atol=tol.atol, max_step=max_step)
    explicit = solver_cls in _EXPLICIT
    if explicit:
        _lean_rhs(solver, rhs, _tuples_ok(solver_cls))
    ts, xs = ([t0], [x0.copy()]) if record else (None, None)
    funs = [g.fun for g in guards]
    dirs = [g.direction for g in guards]
    armed = [g.armed for g in guards]
    try:
        g_old = [float(f(t0, x0)) for f in funs]
    except DomainError as exc:
        return PhaseResult("invalid", t0, x0.copy(), message=str(exc), t=ts, x=xs, nfev=solver.nfev)
    # Default arming: the guard must first sit strictly on its pre-crossing side.  Guards
    # with their own arming rule never consult it: they count as on their side from the start.
    arming = tol.arming
    pre_side = [True if a is not None else (d * v < -arming) if d else (abs(v) > arming)
                for d, a, v in zip(dirs, armed, g_old)]
    all_pre = all(pre_side)
    n_guards = range(len(guards))
    t_old, x_prev = t0, x0
    n_samples = tol.guard_samples
    while True:
        try:
            msg = solver.step()
            t_new, x_new = solver.t, solver.y
            g_new = [float(f(t_new, x_new)) for f in funs]
        except DomainError as exc:
            # A trial stage (or a guard) outside the vector field's domain: a result, not a
            # crash; the last accepted step is where the trajectory is known to be valid.
            return PhaseResult("invalid", t_old, np.array(x_prev), message=str(exc), t=ts, x=xs,
                               nfev=solver.nfev)
        if solver.status == "failed":
            return PhaseResult("failed", solver.t, solver.y.copy(), message=f"integrator failed: {msg}",
                               t=ts, x=xs, nfev=solver.nfev)
        try:
            dense = None
            # Evaluation points of the guards in this step: its ends, and with
            # guard_samples the interior points on the dense output (in time order).
            if n_samples and guards and t_new > t_old:
                dense = _dense(solver)
                t_pts = [t_old + (t_new - t_old) * k / (n_samples + 1) for k in range(1, n_samples + 1)]
                g_pts = [[float(f(tk, xk)) for f in funs] for tk, xk in
                         ((tk, dense(tk)) for tk in t_pts)]
                t_pts, g_pts = t_pts + [t_new], g_pts + [g_new]
            else:
                t_pts, g_pts = (t_new,), (g_new,)
            hits = []
            t_a, g_a = t_old, g_old
            for t_b, g_b in zip(t_pts, g_pts):
                for i in n_guards:
                    # A crossing in the guard's direction (either, for direction 0).
                    a, b, d = g_a[i], g_b[i], dirs[i]
                    if not ((a < 0.0 <= b) if d > 0 else (a > 0.0 >= b) if d < 0
                            else ((a < 0.0 <= b) or (a > 0.0 >= b))):
                        continue
                    if armed[i] is None and not pre_side[i]:
                        continue
                    if dense is None:
                        dense = _dense(solver)
                    fi = lambda t, f=funs[i]: float(f(t, dense(t)))  # noqa: E731
                    te = brentq(fi, t_a, t_b, xtol=tol.event, rtol=_BRENT_RTOL)
                    xe = dense(te)
                    if armed[i] is not None and not armed[i](te, xe):
                        continue
                    hits.append((te, i, xe))
                if not all_pre:
                    for i in n_guards:
                        if not pre_side[i]:
                            d = dirs[i]
                            pre_side[i] = d * g_b[i] < -arming if d else abs(g_b[i]) > arming
                    all_pre = all(pre_side)
                if hits:
                    break
                t_a, g_a = t_b, g_b
        except DomainError as exc:
            # A guard evaluated inside the step (interior samples, Brent on the dense
            # output) outside the domain: as above, invalid from the last accepted step.
            return PhaseResult("invalid", t_old, np.array(x_prev), message=str(exc), t=ts, x=xs,
                               nfev=solver.nfev)
        if hits:
            te, i, xe = min(hits, key=lambda h: h[0])
            if record:
                ts.append(te)
                xs.append(np.array(xe))
            return PhaseResult("event", te, np.array(xe), guard=guards[i], t=ts, x=xs,
                               nfev=solver.nfev)
        if record:
            ts.append(t_new)
            xs.append(x_new.copy())
        if solver.status == "finished":
            return PhaseResult("time_limit", t_new, x_new.copy(), t=ts, x=xs, nfev=solver.nfev,
                               message=f"no guard fired before t = {t_max:g}")
        # scipy's explicit Runge-Kutta solvers make a new array for every accepted state
        # and never write into it: keeping the reference is safe (copied when returned).
        g_old, t_old, x_prev = g_new, t_new, (x_new if explicit else x_new.copy())
