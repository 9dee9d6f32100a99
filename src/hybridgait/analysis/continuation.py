"""Continuation of periodic gaits in one parameter, with bifurcation detection.

The unknowns are ``u = (z, p)``: the section coordinates of a start-of-step state
and the parameter.  A branch is the solution curve of ``F(z, p) = P^k(z; p) - z = 0``.

* **Natural** continuation steps ``p`` and corrects ``z`` by Newton at fixed ``p``
  (it stops at a fold, where ``dp/ds`` vanishes).
* **Pseudo-arclength** continuation (Keller 1977) predicts along the unit tangent
  ``t`` of the curve and corrects on the hyperplane ``t . (u - u_pred) = 0``; the
  extended system ``[[J - I, dP/dp], [t']]`` stays regular through folds, so the
  branch turns around them.

``J = dP/dz`` comes from the variational equations with saltation matrices
(:mod:`hybridgait.analysis.jacobian`, or with ``backend="fast"`` the compiled ones
of :func:`hybridgait.fast.section_map_jacobian_fast`, integrated in the same run as
the map); ``dP/dp`` is a central difference in the
parameter with step ``tol.fd_step * max(1, |p|)`` (it only steers the predictor and
the corrector's direction: the converged points solve ``F = 0`` to ``tol.newton``).

Step control: the arclength step grows by 1.5 after a corrector that converged in
at most three iterations and halves after a failure, between ``min_step`` and
``max_step``.

Bifurcations are detected by sign changes of test functions between consecutive
points and located by Brent's method on the arclength between them (each trial point
corrected onto the branch):

* fold: ``det(J - I)`` (a real multiplier through +1); not "the multiplier nearest
  +1", which jumps when a complex pair turns real;
* period doubling: ``det(J + I)`` (a real multiplier through -1);
* Neimark-Sacker: ``prod_{i<j} (l_i l_j - 1)`` (the bialternate-product test,
  Kuznetsov 2004, section 10.2), accepted only if a complex pair sits on the unit
  circle there (the test also vanishes for real pairs with ``l_i l_j = 1``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .._progress import progress_bar
from ..hybrid.model import DomainError, InvalidStateError
from ..hybrid.tolerances import resolve_tol
from .jacobian import section_map_jacobian
from .limit_cycle import LimitCycle, find_limit_cycle, section_map
from .params import check_changeable, check_param, closed_loop_param, set_params, system_at

__all__ = ["Bifurcation", "Branch", "continue_cycles", "switch_branch"]

#: A corrected point farther than this many steps from the last one jumped to another
#: part of the solution curve: rejected, the step halved.
MAX_CORRECTOR_JUMP = 3.0
#: A located Neimark-Sacker point needs a complex pair (|imag| above the first) on the
#: unit circle (|modulus - 1| below the second); the bialternate test also vanishes for
#: real pairs with l_i l_j = 1, which these reject.
NS_MIN_IMAG, NS_CIRCLE_TOL = 1e-6, 1e-4


@dataclass(frozen=True)
class Bifurcation:
    """A located bifurcation of a branch.

    Attributes
    ----------
    kind : {"fold", "period_doubling", "neimark_sacker"}
    value : float
        Parameter value at the bifurcation.
    cycle : LimitCycle
        The cycle there (its multipliers show the critical one(s)).
    index : int
        The bifurcation lies between branch points ``index`` and ``index + 1``.
    test : float
        Value of the test function at the located point (near 0).
    bracket : float
        Arclength width of the final bracket: the location tolerance.
    located : bool
        False when the test function changed sign between the two branch points but
        the search for the zero failed (a corrector did not converge inside the
        bracket): ``value`` and ``cycle`` are then those of the end point with the
        smaller test value, and ``bracket`` the whole chord.  The crossing is reported
        rather than dropped.
    """

    kind: str
    value: float
    cycle: LimitCycle
    index: int
    test: float = np.nan
    bracket: float = np.nan
    located: bool = True

    def __repr__(self):
        mult = ", ".join(f"{m:.4g}" for m in self.cycle.multipliers)
        where = "" if self.located else f", not located (between points {self.index} and {self.index + 1})"
        return f"Bifurcation({self.kind!r}, value={self.value:.10g}, multipliers=[{mult}]{where})"


@dataclass(frozen=True)
class Branch:
    """A continued branch of period-``period`` gaits.

    Attributes
    ----------
    param : str
        The continuation parameter.
    period : int
    values : ndarray (N,)
        Parameter at each point.
    cycles : tuple of LimitCycle (N,)
    bifurcations : tuple of Bifurcation
    success : bool
        True if the branch reached ``stop``.
    status : str
        ``"reached_stop"``, ``"max_points"``, ``"step_too_small"`` (the corrector
        failed with the smallest step: the gait ceases to exist, e.g. it falls),
        ``"parameter_limit"`` (the branch reached the edge of the parameter's valid
        range, e.g. a mass going to zero; the message names the check),
        ``"interrupted"`` (stopped by the user, Ctrl-C: the points so far, no
        bifurcations located) or ``"failed_start"``.
    message : str
    model : walker model at the start
    """

    param: str
    period: int
    values: np.ndarray
    cycles: tuple
    bifurcations: tuple
    success: bool
    status: str
    message: str
    model: object = field(default=None, repr=False)

    def __len__(self):
        return len(self.cycles)

    def _get(self, name):
        return np.array([getattr(c, name) for c in self.cycles], float)

    @property
    def step_time(self):
        return self._get("step_time")

    @property
    def step_length(self):
        return self._get("step_length")

    @property
    def speed(self):
        return self._get("speed")

    @property
    def stable(self):
        return np.array([c.stable for c in self.cycles], bool)

    @property
    def states(self):
        return np.array([c.state for c in self.cycles], float)

    @property
    def multipliers(self):
        """(N, d) complex array, each row by decreasing modulus."""
        return np.array([c.multipliers for c in self.cycles])

    @property
    def spectral_radius(self):
        return np.array([c.spectral_radius for c in self.cycles], float)

    def to_dataframe(self):
        """The branch as a :class:`pandas.DataFrame` (one row per point): the parameter,
        the gait measures, the cycle state and the multipliers; a measure named like the
        parameter is suffixed ``_cycle`` (``step_length_cycle``: the walked step length
        of a branch in the controller's commanded ``step_length``)."""
        from .._optional import pandas

        pd = pandas("Branch.to_dataframe")

        measures = {"step_time": self.step_time, "step_length": self.step_length, "speed": self.speed,
                    "stable": self.stable, "spectral_radius": self.spectral_radius}
        for i, name in enumerate(self.cycles[0].state_names if self.cycles else ()):
            measures[name] = self.states[:, i]
        for i in range(self.multipliers.shape[1] if self.cycles else 0):
            measures[f"multiplier_{i}"] = self.multipliers[:, i]
        # A measure named like the parameter (the closed loop's commanded step_length
        # against the walked one) is suffixed, as in sweep's tables.
        data = {self.param: self.values}
        data.update({(f"{k}_cycle" if k == self.param else k): v for k, v in measures.items()})
        return pd.DataFrame(data)

    def __repr__(self):
        rng = f"{self.values.min():.6g}..{self.values.max():.6g}" if len(self) else "empty"
        return (f"Branch({self.param}={rng}, period={self.period}, points={len(self)}, "
                f"bifurcations={list(self.bifurcations)}, status={self.status!r})")

    def _repr_html_(self):
        from .._display import html_table

        rng = (f"{self.values.min():.6g} .. {self.values.max():.6g}" if len(self) else "empty")
        n_stable = int(self.stable.sum()) if len(self) else 0
        rows = [(self.param, rng, ""), ("points", str(len(self)), ""),
                ("stable points", str(n_stable), ""), ("period", str(self.period), "steps"),
                ("status", self.status, "")]
        rows += [(f"{b.kind}", b.value, self.param) for b in self.bifurcations]
        name = type(self.model).__name__ if self.model is not None else "walker"
        return html_table(f"Branch of {name} in {self.param}", rows, note=self.message)

    def plot(self, measure="step_time", *, ax=None, **kwargs):
        """Plot ``measure`` against the parameter (see :func:`hybridgait.plotting.plot_branch`)."""
        from ..plotting.bifurcation import plot_branch

        return plot_branch(self, measure, ax=ax, **kwargs)


class _InvalidParameter(ValueError):
    """A parameter value the model (or controller) rejects, met during continuation."""


class _NoGait(_InvalidParameter):
    """A valid model at which no gait can exist (a slope-powered walker at gamma <= 0)."""


class _Problem:
    """``F(z, p)`` and its derivatives for one model, parameter and period.

    With a ``controller`` (the 7-link biped's closed loop) ``param`` is a gait parameter
    of it, a scalar parameter of its law (the model is fixed) or a parameter of the
    plant (the controller closes the loop of the plant at ``p``): see
    :func:`~hybridgait.analysis.params.closed_loop_param`.
    """

    def __init__(self, model, param, period, tol, method, setter=None, backend="scipy",
                 controller=None):
        self.model, self.param, self.period, self.tol, self.method = model, param, period, tol, method
        self.setter, self.backend, self.controller = setter, backend, controller
        self.kind = None if controller is None else closed_loop_param(model, controller, param, setter)[0]
        self.d = self.section_at(None).dim
        self._at = {}

    def _cached(self, key, make):
        # The same objects for the same value, so that compiled bindings are reused and
        # a closed loop's hybrid system is built once per value.
        e = self._at.get(key)
        if e is None:
            if len(self._at) >= 64:
                self._at.clear()
            e = self._at[key] = make()
        return e

    def system_at(self, p):
        """``(model, controller)`` at parameter value ``p`` (controller None for open-loop
        models), see :func:`~hybridgait.analysis.params.system_at`."""
        def make():
            try:
                m, c = system_at(self.model, self.controller, (self.param,), (self.kind,), (p,),
                                  self.setter)
            except ValueError as exc:
                raise _InvalidParameter(str(exc)) from None
            if c is None and getattr(m, "slope_powered", False) and not m.gamma > 0:
                raise _NoGait(f"no passive gait at gamma = {m.gamma:g} rad <= 0 (level or uphill "
                              "ground)")
            return m, c

        return self._cached(("system", float(p)), make)

    def at(self, p):
        """The model at parameter value ``p``."""
        return self.system_at(p)[0]

    def controller_at(self, p):
        """The controller at parameter value ``p`` (None for open-loop models)."""
        return self.system_at(p)[1]

    def section_at(self, p):
        """The Poincare section of the system at ``p`` (``None``: the start model's).
        It can depend on the parameter (the biped's lift on its link lengths, the
        rimless wheel's on its spoke angle)."""
        if p is None:
            return self.model.hybrid_system(controller=self.controller).section
        return self._cached(("section", float(p)), lambda: self.at(p).hybrid_system(
            controller=self.controller_at(p)).section)

    def residual(self, z, p):
        fz, _ = section_map(self.at(p), z, period=self.period, tol=self.tol, method=self.method,
                            backend=self.backend, controller=self.controller_at(p))
        return None if fz is None else fz - z

    def map_jacobian(self, z, p):
        """``(P^period(z), J)`` at parameter value ``p``; ``(None, None)`` if a map fails."""
        m, controller = self.at(p), self.controller_at(p)
        if self.backend == "fast":
            from ..fast import section_map_jacobian_fast

            from ..hybrid.simulate import check_state

            try:
                # The reference path validates the lifted state (model.validate_state) too.
                check_state(m, self.section_at(p).lift(np.asarray(z, float)))
                return section_map_jacobian_fast(m, z, period=self.period, tol=self.tol,
                                                 controller=controller)
            except (InvalidStateError, DomainError):  # an iterate outside the model's state domain
                return None, None
        fz, J, _ = section_map_jacobian(m, z, period=self.period, tol=self.tol, method=self.method,
                                        controller=controller)
        return fz, J

    def extended(self, u, one_sided=False):
        """``(F, [J - I, dF/dp])`` at ``u = (z, p)``; None if a map fails.  ``one_sided``
        (the start point only): at the edge of the parameter's range take ``dF/dp``
        into the range; otherwise a neighbour outside it raises ``_InvalidParameter``,
        which the continuation reads as the branch reaching the edge."""
        z, p = u[:-1], u[-1]
        fz, J = self.map_jacobian(z, p)
        if fz is None:
            return None
        dFdp = self._parameter_derivative(z, p, fz - z, one_sided)
        if dFdp is None:
            return None
        return fz - z, np.column_stack([J - np.eye(self.d), dFdp]), J

    def _parameter_derivative(self, z, p, r0, one_sided):
        """``dF/dp`` at ``(z, p)`` (``r0 = F(z, p)``): a central difference, or with
        ``one_sided`` at the edge of the parameter's valid range (``p - h`` or ``p + h``
        outside it, or without a gait) the one-sided second-order difference into the
        range.  None if a map fails; ``_InvalidParameter`` if a side is not valid and
        no one-sided difference is allowed or possible."""
        h = self.tol.fd_step * max(1.0, abs(p))

        def r(q):
            try:
                return self.residual(z, q), None
            except _InvalidParameter as exc:  # also _NoGait
                return None, exc

        (fp, bad_p), (fm, bad_m) = r(p + h), r(p - h)
        if bad_p is None and bad_m is None:
            return None if fp is None or fm is None else (fp - fm) / (2 * h)
        if bad_p is not None and (bad_m is not None or not one_sided):
            raise bad_p
        if bad_m is not None and not one_sided:
            raise bad_m
        side = 1.0 if bad_p is None else -1.0
        f1 = fp if bad_p is None else fm
        f2, bad2 = r(p + 2 * side * h)
        if f1 is None or bad2 is not None or f2 is None:
            return None
        return side * (-3.0 * r0 + 4.0 * f1 - f2) / (2 * h)

    def tangent(self, A, t_old=None, direction=1.0):
        if t_old is None:
            t = np.linalg.svd(A)[2][-1]
            return t * (np.sign(t[-1]) * direction if t[-1] != 0 else 1.0)
        t = np.linalg.solve(np.vstack([A, t_old]), np.r_[np.zeros(self.d), 1.0])
        return t / np.linalg.norm(t)

    def correct(self, u_pred, t, max_iter=8):
        """Newton on ``F = 0``, ``t . (u - u_pred) = 0``: (u, data, iterations) or None."""
        u = u_pred.copy()
        for it in range(max_iter + 1):
            ext = self.extended(u)
            if ext is None:
                return None
            F, A, J = ext
            res = float(np.max(np.abs(F)))
            if res < self.tol.newton and it > 0:
                return u, (F, A, J), it
            try:
                du = np.linalg.solve(np.vstack([A, t]), -np.r_[F, t @ (u - u_pred)])
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(du)):
                return None
            u = u + du
            if res < self.tol.newton and np.max(np.abs(du)) < self.tol.newton:
                ext = self.extended(u)
                return (u, ext, it + 1) if ext is not None else None
        return None

    def cycle(self, u):
        """The :class:`LimitCycle` at ``u`` (Newton at fixed p polishes it)."""
        return self.solve(u[-1], self.section_at(u[-1]).lift(u[:-1]))

    def solve(self, p, guess):
        """:func:`find_limit_cycle` at parameter value ``p`` from the full-layout ``guess``."""
        return _solve(self.at(p), guess, self.period, self.tol, self.method, self.backend,
                      self.controller_at(p))


def _solve(model, guess, period, tol, method, backend="scipy", controller=None):
    """:func:`find_limit_cycle`, with a guess outside the state domain a failed search."""
    try:
        return find_limit_cycle(model, guess, period=period, tol=tol, method=method, backend=backend,
                                controller=controller)
    except (InvalidStateError, DomainError) as exc:
        d = model.hybrid.section.dim
        n = len(model.state_names)
        return LimitCycle(np.full(n, np.nan), np.nan, np.nan, np.nan, np.full((d, d), np.nan),
                          np.full(d, np.nan), False, False, f"invalid guess: {exc}", 0, period,
                          state_names=tuple(model.state_names))


def _tests(J):
    d = J.shape[0]
    lam = np.linalg.eigvals(J)
    ns = 1.0 + 0j
    for i in range(d):
        for j in range(i + 1, d):
            ns *= lam[i] * lam[j] - 1.0
    return {"fold": float(np.linalg.det(J - np.eye(d))),
            "period_doubling": float(np.linalg.det(J + np.eye(d))),
            "neimark_sacker": float(ns.real)}


def continue_cycles(model, param, *, start, stop, method="pseudo-arclength", step=None,
                    min_step=None, max_step=None, max_points=400, tol=None, detect=True,
                    locate_tol=1e-10, integrator="DOP853", setter=None, progress=False,
                    backend="scipy", controller=None) -> Branch:
    """Follow a periodic gait in the parameter ``param`` from ``start`` toward ``stop``.

    Parameters
    ----------
    model : walker model
        The model at the start (its ``param`` is the start value).
    param : str
        Name of a parameter of ``model`` (for example ``"gamma"``).
    start : LimitCycle
        A converged cycle of ``model`` (its ``period`` is the branch's period).
    stop : float
        Parameter value at which to stop.
    method : {"pseudo-arclength", "natural"}
    step : float, optional
        Initial step (arclength in ``(z, p)``, or ``|dp|`` for natural);
        default ``|stop - p0| / 50``.
    min_step, max_step : float, optional
        Step bounds; defaults ``step / 1000`` and ``4 * step``.
    max_points : int
    tol : Tolerances, optional
    detect : bool
        Detect and locate folds, period doublings and Neimark-Sacker points.
    locate_tol : float
        Arclength tolerance of the bracket in which a bifurcation is located.
    integrator : str
        scipy ``OdeSolver`` name.
    setter : callable, optional
        ``setter(model, {param: value}) -> model`` for coupled parameters
        (see :func:`set_params`).
    progress : bool
        Show a progress bar over branch points (tqdm, if installed; see
        :func:`hybridgait._progress.progress_bar`).
    backend : {"scipy", "fast"}
        ``"fast"``: maps, Jacobians (compiled variational equations) and the Newton
        polish of :func:`find_limit_cycle` on the compiled backend (DOP853 only);
        the branch agrees with the reference one to within the integration tolerance.
    controller : TwistingWalkingController, optional
        Close the 7-link biped's loop with it (``start`` a cycle of the closed loop).
        ``param`` is then one of its gait parameters (``step_length``, ``hip_ratio``,
        ``foot_height``, ``target_offset``), changed by ``controller.with_outputs``; a
        parameter of its law (``controller.law_parameters()``, e.g. ``alpha`` of
        eq. 20, or ``k2[5]``, one output's component of a per-output gain), changed by
        ``controller.with_law_params``; or a parameter of the
        plant (``m3``, ``l1``, ...; with ``setter`` if given), closed by
        ``controller.with_plant``: an exact-model controller follows the plant, a
        controller with its own ``controller_model`` keeps it.

    Returns
    -------
    Branch
    """
    from ..hybrid.simulate import check_model, check_options, check_positive_number

    check_model(model)
    tol = resolve_tol(tol)
    if controller is None:
        p0 = check_param(model, param, setter)
    else:
        p0 = closed_loop_param(model, controller, param, setter)[1]
    check_options(backend, integrator, method_name="integrator")
    if backend == "fast":
        from ..fast import require

        require()
    if method not in ("pseudo-arclength", "natural"):
        raise ValueError(f"method must be 'pseudo-arclength' or 'natural', got {method!r}")
    _check_start(model, start)
    if not (isinstance(max_points, (int, np.integer)) and not isinstance(max_points, bool)
            and max_points >= 2):
        raise ValueError(f"max_points must be an integer >= 2, got {max_points!r}")
    stop = _check_stop(param, p0, stop)
    check_positive_number("locate_tol", locate_tol, "arclength")
    direction = np.sign(stop - p0)
    step, min_step, max_step = _check_steps(abs(stop - p0), step, min_step, max_step)
    prob = _Problem(model, param, start.period, tol, integrator, setter, backend, controller)
    check_changeable(model, controller, param, prob.kind, p0, setter, direction)
    try:
        prob.system_at(stop)
    except _NoGait:  # a valid model without a gait: the branch ends before it, a result
        pass
    except _InvalidParameter as exc:
        raise ValueError(f"stop = {stop!r} is not a valid value of {param}: {exc}") from None
    u = np.r_[prob.section_at(p0).reduce(start.state), p0]
    try:
        ext = prob.extended(u, one_sided=True)  # the start may sit on the range's edge
    except _InvalidParameter as exc:  # no valid value on either side of the start
        ext, why = None, f": {exc}"
    else:
        why = ""
    if ext is None:
        return Branch(param, start.period, np.array([p0]), (start,), (), False, "failed_start",
                      f"the start cycle's map fails at its own parameter{why}", model)
    _, A, J = ext
    t = prob.tangent(A, direction=direction) if method == "pseudo-arclength" else None
    us, Js, cycles = [u], [J], [start]
    status, message, ds = "max_points", f"stopped after {max_points} points", step
    bar = progress_bar(total=max_points, desc=f"continuation in {param}", unit="pt", enabled=progress)
    bar.update()
    invalid = None  # the parameter check that failed since the last accepted point
    try:
        while len(us) < max_points:
            try:
                new, iters, t_new = _advance(prob, method, us, t, ds, direction, stop)
            except _InvalidParameter as exc:  # the step left the parameter's valid range
                new, invalid = None, exc
            if new is None:
                ds *= 0.5
                if ds < min_step:
                    if invalid is not None:
                        status = "parameter_limit"
                        message = (f"the branch reached the edge of the valid range of {param} at "
                                   f"{param} = {u[-1]:.8g}: {invalid}")
                    else:
                        status = "step_too_small"
                        message = (f"the corrector failed with step {ds * 2:.3g} at {param} = {u[-1]:.8g}: "
                                   "the gait ceases to exist or the branch is singular here")
                    break
                continue
            invalid = None
            u_new, J_new, c = new
            crossed = direction * (u_new[-1] - stop) >= 0
            if method == "pseudo-arclength" and crossed:
                u_new, J_new, c = _land_on_stop(prob, u, u_new, J_new, stop)
                landed = c is not None
            if c is None:
                c = prob.cycle(u_new)
                if not c.success:
                    ds *= 0.5
                    if ds < min_step:
                        status, message = "step_too_small", f"no cycle found near {param} = {u_new[-1]:.8g}"
                        break
                    continue
                J_new = c.jacobian
            if c.least_period != prob.period:
                # The period-k gait has merged with a gait of a divisor period (a period
                # doubling, from the doubled side): that gait is not on this branch.
                ds *= 0.5
                if ds < min_step:
                    status = "step_too_small"
                    message = (f"the period-{prob.period} gait merges with a period-{c.least_period} gait "
                               f"near {param} = {u[-1]:.8g} (a period doubling): the branch ends there")
                    break
                continue
            us.append(u_new)
            Js.append(J_new)
            cycles.append(c)
            bar.update()
            bar.set_postfix_str(f"{param}={u_new[-1]:.6g}")
            if method == "pseudo-arclength" and not crossed:
                t = t_new
            u = u_new
            if crossed:
                status, message = "reached_stop", f"reached {param} = {stop:g}"
                if method == "pseudo-arclength" and not landed:  # the last point is past stop
                    message = (f"reached {param} = {u[-1]:.8g}, past stop = {stop:g} (Newton at stop "
                               "itself did not converge)")
                break
            if iters <= 3:
                ds = min(ds * 1.5, max_step)
    except KeyboardInterrupt:
        # Stopped by the user: the points so far are the result (an interrupt between
        # the appends of one point is cut back to the last complete point).
        n = min(len(us), len(Js), len(cycles))
        del us[n:], Js[n:], cycles[n:]
        status = "interrupted"
        message = (f"interrupted by the user after {n} points, at {param} = {us[-1][-1]:.8g}; "
                   "bifurcations not located (continue from the last cycle to resume)")
    bar.close()
    bifs = _locate_all(prob, us, Js, locate_tol, method) if detect and status != "interrupted" else ()
    values = np.array([x[-1] for x in us])
    return Branch(param, prob.period, values, tuple(cycles), tuple(bifs),
                  status == "reached_stop", status, message, model)


def _check_start(model, start):
    """Refuse a start that is not a converged cycle of ``model``."""
    if not isinstance(start, LimitCycle):
        raise ValueError(f"start must be a LimitCycle, got {type(start).__name__}")
    if not start.success:
        raise ValueError(f"start must be a converged LimitCycle, got one that failed: {start.message}")
    if start.model is not None and start.model != model:
        raise ValueError(f"start is a cycle of {start.model!r}, not of the model continued, {model!r}; "
                         "find the start cycle of this model first")
    if start.least_period not in (0, start.period):
        raise ValueError(f"start is a period-{start.least_period} gait found by a period-{start.period} "
                         f"search: continue it with period {start.least_period} (find_limit_cycle(..., "
                         f"period={start.least_period}))")


def _check_stop(param, p0, stop):
    """``stop`` as a float, refused unless finite and away from the start value ``p0``."""
    if isinstance(stop, bool) or not isinstance(stop, (int, float, np.integer, np.floating)) \
            or not np.isfinite(stop):
        raise ValueError(f"stop must be a finite value of {param}, got {stop!r}")
    if float(stop) == p0:
        raise ValueError(f"stop must differ from the start value {param} = {p0!r}")
    return float(stop)


def _check_steps(span, step, min_step, max_step):
    """``(step, min_step, max_step)`` with their defaults (``span / 50``, ``step / 1000``,
    ``4 step``; ``span = |stop - p0|``), refused unless ``0 < min <= step <= max``."""
    def number(name, v):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        return float(v)

    step = span / 50 if step is None else number("step", step)
    if not (step > 0 and np.isfinite(step)):
        raise ValueError(f"step must be > 0 and finite, got {step!r}")
    min_step = step / 1000 if min_step is None else number("min_step", min_step)
    max_step = 4 * step if max_step is None else number("max_step", max_step)
    if not 0 < min_step <= step <= max_step:
        raise ValueError(f"the steps must satisfy 0 < min_step <= step <= max_step, got min_step="
                         f"{min_step!r}, step={step!r}, max_step={max_step!r}")
    return step, min_step, max_step


def _advance(prob, method, us, t, ds, direction, stop):
    """One predictor-corrector step of size ``ds`` from the last point ``us[-1]``.

    Returns ``(new, iterations, tangent)``; ``new`` is ``(u, J, cycle or None)`` or
    ``None`` when the corrector failed.  Natural: the parameter moves by ``ds`` (not
    past ``stop``), ``z`` is predicted by the secant once two points exist, and Newton
    solves at the new parameter.  Pseudo-arclength: the Euler predictor along the
    tangent ``t`` and the corrector orthogonal to it; a corrector that jumps farther
    than ``MAX_CORRECTOR_JUMP * ds`` (to another part of the curve) is rejected.
    Raises ``_InvalidParameter`` when the step leaves the parameter's valid range.
    """
    u = us[-1]
    if method == "natural":
        p_new = u[-1] + direction * ds
        if direction * (p_new - stop) > 0:
            p_new = stop
        z_pred = u[:-1] if len(us) < 2 else u[:-1] + (us[-1][:-1] - us[-2][:-1]) * (
            (p_new - u[-1]) / (us[-1][-1] - us[-2][-1]))
        c = prob.solve(p_new, prob.section_at(p_new).lift(z_pred))
        if not (c.success and c.least_period == prob.period):  # also a collapse to a divisor period
            return None, 99, None
        return (np.r_[prob.section_at(p_new).reduce(c.state), p_new], c.jacobian, c), c.iterations, None
    r = prob.correct(u + ds * t, t)
    if r is None:
        return None, 99, None
    u_new, (_, A, J), iters = r
    if np.linalg.norm(u_new - u) >= MAX_CORRECTOR_JUMP * ds:
        return None, iters, None
    return (u_new, J, None), iters, prob.tangent(A, t)


def _land_on_stop(prob, u, u_new, J_new, stop):
    """A pseudo-arclength point past ``stop`` moved exactly onto it: a natural corrector
    at ``p = stop`` from the secant between ``u`` and ``u_new``.  Returns
    ``(u, J, cycle)``, with the point past ``stop`` and no cycle where it fails."""
    frac = (stop - u[-1]) / (u_new[-1] - u[-1])
    z_pred = u[:-1] + frac * (u_new[:-1] - u[:-1])
    c = prob.solve(stop, prob.section_at(stop).lift(z_pred))
    if not c.success:
        return u_new, J_new, None
    return np.r_[prob.section_at(stop).reduce(c.state), stop], c.jacobian, c


def _locate_all(prob, us, Js, locate_tol, method):
    tests = [_tests(J) for J in Js]
    found = []
    for i in range(len(us) - 1):
        for kind in ("fold", "period_doubling", "neimark_sacker"):
            a, b = tests[i][kind], tests[i + 1][kind]
            if not (np.isfinite(a) and np.isfinite(b)) or a * b > 0 or a == b:
                continue
            bif = _locate(prob, kind, i, us[i], us[i + 1], a, b, locate_tol, method)
            if bif is not None:
                found.append(bif)
    return found


def _locate(prob, kind, i, ua, ub, fa, fb, locate_tol, method):
    """Brent on the chord between two points, each trial corrected onto the branch."""
    chord = ub - ua
    s_len = float(np.linalg.norm(chord))
    e = chord / s_len
    cache = {}

    def point(s):
        if s in cache:
            return cache[s]
        if s <= 0:
            return ua, None
        pred = ua + s * e
        if method == "natural":
            c = prob.cycle(pred)
            out = (np.r_[prob.section_at(pred[-1]).reduce(c.state), pred[-1]], c) if c.success else (None, None)
        else:
            r = prob.correct(pred, e)
            out = (r[0], None) if r is not None else (None, None)
        cache[s] = out
        return out

    def f(s):
        if s <= 0:
            return fa
        if s >= s_len:
            return fb
        u, c = point(s)
        if u is None:
            raise RuntimeError("corrector failed")
        if c is None:
            c = prob.cycle(u)
            cache[s] = (u, c)
        return _tests(c.jacobian)[kind]

    def unlocated():
        # The sign change is real (the branch's own points): report it at the end point
        # nearer the zero rather than drop it; a Neimark-Sacker test only if a complex
        # pair is there (the test also changes sign for real pairs through l_i l_j = 1).
        u_end = ua if abs(fa) <= abs(fb) else ub
        c_end = prob.cycle(u_end)
        if kind == "neimark_sacker" and not any(abs(m.imag) > NS_MIN_IMAG for m in c_end.multipliers):
            return None
        return Bifurcation(kind, float(u_end[-1]), c_end, i, float(min(fa, fb, key=abs)), s_len,
                           located=False)

    try:
        s_star = brentq(f, 0.0, s_len, xtol=locate_tol, rtol=4 * np.finfo(float).eps)
    except (RuntimeError, _InvalidParameter, np.linalg.LinAlgError):
        # A corrector inside the bracket failed, left the parameter's range, or gave a
        # Jacobian the test functions cannot use.
        return unlocated()
    u, c = point(s_star)
    if u is None:
        return unlocated()
    if c is None:
        c = prob.cycle(u)
    if not c.success:
        return unlocated()
    test = _tests(c.jacobian)[kind]
    if kind == "neimark_sacker":
        lam = c.multipliers
        on_circle = [m for m in lam if abs(m.imag) > NS_MIN_IMAG and abs(abs(m) - 1.0) < NS_CIRCLE_TOL]
        if not on_circle:
            return None
    return Bifurcation(kind, float(u[-1]), c, i, float(test), locate_tol)


def switch_branch(model, param, bifurcation, *, stop, amplitudes=(1e-3, 3e-3, 1e-2, 3e-2),
                  offset=None, tol=None, **kwargs) -> Branch:
    """Switch at a period doubling onto the period-doubled branch and continue it.

    The critical eigenvector ``v`` (multiplier -1) of the cycle at the bifurcation
    gives guesses ``z* + a v`` for Newton on the twice-iterated map at the parameter
    ``value + offset`` (default: 1e-3 of the distance to ``stop``, toward ``stop``);
    the first amplitude ``a`` that converges to a cycle whose two steps differ is
    continued toward ``stop`` with :func:`continue_cycles` (``kwargs`` passed on).

    Returns
    -------
    Branch
        Of period ``2 * bifurcation.cycle.period``; ``status="failed_start"`` and no
        points beyond the bifurcation if no period-doubled cycle is found.
    """
    if not isinstance(bifurcation, Bifurcation):
        raise ValueError(f"bifurcation must be a Bifurcation of a Branch (branch.bifurcations), "
                         f"got {type(bifurcation).__name__}")
    if bifurcation.kind != "period_doubling":
        raise ValueError(f"bifurcation must be a period doubling, got {bifurcation.kind!r}")
    if kwargs.get("controller") is not None:
        raise ValueError("switch_branch switches the branches of passive walkers: its period-doubled "
                         "Newton has no closed loop; continue a closed loop's period-2 cycle with "
                         "continue_cycles(..., controller=...) from find_limit_cycle(period=2)")
    tol = resolve_tol(tol)
    setter = kwargs.get("setter")
    check_param(model, param, setter)
    c0 = bifurcation.cycle
    k = 2 * c0.period
    lam, vec = np.linalg.eig(c0.jacobian)
    v = np.real(vec[:, np.argmin(np.abs(lam + 1.0))])
    v /= np.linalg.norm(v)
    offset = 1e-3 * (stop - bifurcation.value) if offset is None else float(offset)
    p = bifurcation.value + offset
    m = set_params(model, {param: p}, setter)
    # The section can depend on the parameter: reduce at the bifurcation, lift at p.
    z0 = set_params(model, {param: bifurcation.value}, setter).hybrid.section.reduce(c0.state)
    sec = m.hybrid.section
    for a in amplitudes:
        for sgn in (1.0, -1.0):
            c = _solve(m, sec.lift(z0 + sgn * a * v), k, tol, kwargs.get("integrator", "DOP853"),
                       kwargs.get("backend", "scipy"))
            if not c.success:
                continue
            z1 = sec.reduce(c.steps[0].state)
            if np.max(np.abs(z1 - sec.reduce(c.state))) > 100 * tol.newton:
                return continue_cycles(m, param, start=c, stop=stop, tol=tol, **kwargs)
    return Branch(param, k, np.array([]), (), (), False, "failed_start",
                  f"no period-{k} cycle found near {param} = {p:.8g}", m)
