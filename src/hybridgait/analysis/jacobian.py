"""Exact step-map Jacobians: variational equations plus saltation matrices.

Within a phase the sensitivity ``Phi = dx(t)/dx0`` obeys the variational equation
``dPhi/dt = A(t, x) Phi`` with ``A = df/dx`` (the generated ``rhs_jacobian``, given
to :class:`~hybridgait.hybrid.Phase` as ``jacobian``); it is integrated together with
the state by the same solver, event layer and tolerances as the step map itself.

At a guard ``g(t, x) = 0`` reached with vector field ``f-`` and reset ``R`` (Jacobian
``DR``, post-impact field ``f+``) the sensitivity jumps by the saltation matrix
(Leine & Nijmeijer 2004, eq. 7.31; Aizerman & Gantmacher 1958)::

    S = DR + (f+ - DR f-) dg/dx / (dg/dx f- + dg/dt)

which accounts for the perturbed trajectory reaching the guard earlier or later.
At the *last* guard of a step the map stops at the impact instead of continuing for
a fixed time, so only the event-time correction of the pre-impact state is applied::

    dx+/dx0 = DR (I - f- dg/dx / (dg/dx f- + dg/dt)) Phi

(without it the Jacobian has a spurious direction along the flow and Newton on the
section map diverges).  The step time's gradient is ``-dg/dx Phi / (dg/dx f- + dg/dt)``.

What is not generated is differentiated by central differences with the step
``eps**(1/3) max(1, |x_j|)``: the guard gradients (the guards are simple, mostly
linear, functions), the embed/restrict maps of reduced phases and the section's
``reduce``/``lift`` (linear in every model, so exact to rounding, about 1e-11), and
the reset of a transition that supplies no ``reset_jacobian``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np

from ..hybrid.integrate import integrate_phase
from ..hybrid.simulate import check_start_time, check_state
from ..hybrid.model import DomainError, InvalidStateError
from ..hybrid.tolerances import resolve_tol
from .limit_cycle import check_period, section_message, section_success

__all__ = ["StepJacobian", "SectionMapJacobian", "step_jacobian", "section_map_jacobian", "fd_jacobian"]

_FD = np.finfo(float).eps ** (1.0 / 3.0)


def fd_jacobian(fun, x, *, step=None):
    """Central-difference Jacobian of ``fun`` (array -> array) at ``x``.

    The step of component ``j`` is ``step * max(1, |x_j|)`` with ``step`` defaulting
    to ``eps**(1/3)``, which balances the truncation error ``O(h^2)`` against
    rounding ``O(eps/h)`` for functions evaluated to machine precision.
    """
    x = np.asarray(x, float)
    step = _FD if step is None else step
    cols = []
    for j in range(x.size):
        h = step * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((np.asarray(fun(xp), float) - np.asarray(fun(xm), float)) / (2 * h))
    return np.column_stack(cols) if cols else np.zeros((0, 0))


def _guard_gradient(guard, t, x):
    gx = fd_jacobian(lambda y: np.atleast_1d(guard.fun(t, y)), x)[0]
    h = _FD * max(1.0, abs(t))
    gt = (float(guard.fun(t + h, x)) - float(guard.fun(t - h, x))) / (2 * h)
    return gx, gt


def _phase_jacobian(phase):
    if phase.jacobian is not None:
        return lambda t, x: np.asarray(phase.jacobian(t, x), float).reshape(phase.dim, phase.dim)
    return lambda t, x: fd_jacobian(lambda y: np.asarray(phase.rhs(t, y), float), x)


def _reset_jacobian(tr, t, x):
    if tr.reset_jacobian is not None:
        return np.asarray(tr.reset_jacobian(t, x), float)
    return fd_jacobian(lambda y: np.asarray(tr.reset(t, y).state, float), x)


def _augmented(phase, ncol):
    """``(x, Phi)`` flattened, with ``dPhi/dt = A Phi``; guards see only ``x``."""
    m = phase.dim
    f, A = phase.rhs, _phase_jacobian(phase)

    def rhs(t, y):
        x = y[:m]
        Phi = y[m:].reshape(m, ncol)
        return np.concatenate([np.asarray(f(t, x), float), (A(t, x) @ Phi).ravel()])

    def wrap(g):
        armed = None if g.armed is None else (lambda t, y, a=g.armed: a(t, y[:m]))
        return dataclasses.replace(g, fun=lambda t, y, fn=g.fun: fn(t, y[:m]), armed=armed)

    return rhs, tuple(wrap(g) for g in phase.guards)


@dataclass(frozen=True)
class StepJacobian:
    """One step map with its derivative.

    Attributes
    ----------
    success : bool
    status, message : str
        As for :class:`~hybridgait.analysis.StepResult`.
    state : ndarray (n,)
        Full-layout state just after the step-ending impact.
    jacobian : ndarray (n, c)
        ``d state / d x0`` times the ``seed`` directions (``c = n`` for the identity).
    step_time : float
    time_gradient : ndarray (c,)
        ``d step_time / d x0`` along the seed directions.
    step_length : float
    nfev : int
    """

    success: bool
    status: str
    message: str
    state: np.ndarray
    jacobian: np.ndarray
    step_time: float
    time_gradient: np.ndarray
    step_length: float
    nfev: int = 0

    @property
    def speed(self) -> float:
        return self.step_length / self.step_time


def step_jacobian(model, x, *, seed=None, tol=None, method="DOP853", controller=None,
                  t0=0.0, max_step_time=None) -> StepJacobian:
    """The step map and its exact Jacobian at the start-of-step state ``x``.

    Parameters
    ----------
    model : walker model
    x : array_like (n,)
        Full-layout state just after a step-ending impact.
    seed : array_like (n, c), optional
        Directions of the initial perturbation (identity if None); the section map
        uses the columns of ``D lift``, which saves integrating ``n - c`` columns.
    tol : Tolerances, optional
    method : str
        scipy ``OdeSolver`` name.
    controller : optional
        For actuated models (see :meth:`hybrid_system`).
    t0 : float
    max_step_time : float, optional
        Time limit of the step (default the model's ``max_step_time``), as in
        :func:`~hybridgait.simulate`; so is ``tol.max_impacts``, the cap on impacts
        that do not end the step.

    Returns
    -------
    StepJacobian
        A fall or failure is reported in ``status``; ``jacobian`` is NaN then.
    """
    tol = resolve_tol(tol)
    x = check_state(model, x, "x")
    n = x.size
    seed = np.eye(n) if seed is None else np.asarray(seed, float).reshape(n, -1)
    ncol = seed.shape[1]
    hs = model.hybrid if controller is None else model.hybrid_system(controller=controller)
    name = hs.initial_phase
    ph = hs.phases[name]
    xp = ph.from_full(x)
    Phi = fd_jacobian(ph.from_full, x) @ seed if ph.restrict is not None else seed.copy()
    t, nfev = check_start_time(t0), 0
    limit = model.max_step_time if max_step_time is None else float(max_step_time)
    if not limit > 0:
        raise ValueError(f"max_step_time must be > 0, got {max_step_time!r}")
    impacts = 0  # inside the step, not ending it (the Zeno guard of simulate)
    length = 0.0  # advanced by the footfalls inside the step (a stride's first heel strike)

    def fail(status, message):
        return StepJacobian(False, status, message, np.full(n, np.nan), np.full((n, ncol), np.nan),
                            np.nan, np.full(ncol, np.nan), np.nan, nfev)

    while True:
        m = ph.dim
        rhs, guards = _augmented(ph, ncol)
        y0 = np.concatenate([xp, Phi.ravel()])
        res = integrate_phase(rhs, t, y0, guards, t0 + limit, tol, method=method, record=False)
        nfev += res.nfev
        if res.status == "failed":
            return fail("failed", res.message)
        if res.status == "invalid":
            return fail("invalid", res.message)
        if res.status == "time_limit":
            return fail("no_impact", f"no impact within {limit:g} time units (phase {name!r})")
        g = res.guard
        if g.kind != "transition":
            return fail("fell" if g.kind == "fall" else "invalid",
                        f"{g.reason or g.name} at t = {res.t_end:.6g} (phase {name!r})")
        te, xm = res.t_end, res.x_end[:m]
        Phi = res.x_end[m:].reshape(m, ncol)
        tr = hs.transition_for(name, g.name)
        try:
            reset = tr.reset(te, xm)
        except DomainError as exc:
            return fail("invalid", f"{exc} at t = {te:.6g} ({g.name})")
        if not reset.ok:
            return fail("invalid", f"{reset.reason} at t = {te:.6g} ({g.name})")
        target = hs.phases[tr.target]
        fm = np.asarray(ph.rhs(te, xm), float)
        gx, gt = _guard_gradient(res.guard, te, xm)
        gdot = float(gx @ fm) + gt
        DR = _reset_jacobian(tr, te, xm)
        x_plus = np.asarray(reset.state, float)
        dT = -(gx @ Phi) / gdot
        if tr.footfall:
            length += float(model.step_length(ph.to_full(xm)))
        if tr.ends_step:
            Phi_plus = DR @ (Phi + np.outer(fm, dT))
            E = fd_jacobian(target.to_full, x_plus) if target.embed is not None else np.eye(n)
            x_full = target.to_full(x_plus)
            return StepJacobian(True, "completed", "1 step(s) completed", x_full, E @ Phi_plus,
                                te - t0, dT, length, nfev)
        impacts += 1
        if impacts >= tol.max_impacts:
            return fail("invalid", f"Zeno-like impacts: {impacts} impacts without ending the step "
                                   f"(tol.max_impacts = {tol.max_impacts}); the last, {g.name} at "
                                   f"t = {te:.9g}")
        fp = np.asarray(target.rhs(te, x_plus), float)
        S = DR + np.outer(fp - DR @ fm, gx) / gdot
        Phi = S @ Phi
        t, xp, name, ph = te, x_plus, tr.target, target


class SectionMapJacobian(NamedTuple):
    """``P^period(z)`` on the Poincare section and its exact Jacobian
    (:func:`section_map_jacobian`); unpacks as ``z_next, J, steps = ...``.

    Attributes
    ----------
    z : ndarray or None
        The image on the section; None if a step failed.
    jacobian : ndarray or None
        ``dP^period/dz`` (d x d); None if a step failed.
    steps : tuple of StepJacobian
        The steps taken, the failed one last.
    """

    z: Optional[np.ndarray]
    jacobian: Optional[np.ndarray]
    steps: tuple

    success = property(section_success, doc="True when every step succeeded (``z`` is set).")
    message = property(section_message, doc='The failed step\'s status and reason ("" on success).')


def section_map_jacobian(model, z, *, period=1, tol=None, method="DOP853", controller=None) -> SectionMapJacobian:
    """``P^period(z)`` on the section and its exact Jacobian: a
    :class:`SectionMapJacobian` ``(z_next, J, steps)`` with ``steps`` a tuple of
    :class:`StepJacobian`; ``z_next`` and ``J`` are None if a step fails.
    """
    check_period(period)
    hs = model.hybrid if controller is None else model.hybrid_system(controller=controller)
    sec = hs.section
    z = np.asarray(z, float)
    x = sec.lift(z)
    L = fd_jacobian(sec.lift, z)
    Jac = np.eye(z.size)
    steps = []
    for _ in range(period):
        try:
            r = step_jacobian(model, x, seed=L, tol=tol, method=method, controller=controller)
        except (InvalidStateError, DomainError) as exc:  # an iterate outside the model's domain
            n = len(x)
            steps.append(StepJacobian(False, "invalid", str(exc), np.full(n, np.nan),
                                      np.full((n, z.size), np.nan), np.nan, np.full(z.size, np.nan), np.nan))
            return SectionMapJacobian(None, None, tuple(steps))
        steps.append(r)
        if not r.success:
            return SectionMapJacobian(None, None, tuple(steps))
        Jr = fd_jacobian(sec.reduce, r.state)
        Jac = (Jr @ r.jacobian) @ Jac
        x = r.state
        L = fd_jacobian(sec.lift, sec.reduce(x))
    return SectionMapJacobian(sec.reduce(x), Jac, tuple(steps))
