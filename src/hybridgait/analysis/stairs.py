"""Gaits on a staircase: the same floor step at every footfall.

A walker whose every footfall lands ``height`` above the ramp's extension through its
stance foot (vertical, model length units; negative: down) walks on a staircase of
rise ``|height|`` whose treads, of slope ``gamma``, are as long as its steps: the
self-consistent staircase of its own gait.  Its periodic gait is a fixed point of the
terrain map with a constant floor step, ``s* = F(s*, dgamma, height)``
(:mod:`hybridgait.analysis.terrain`), in the full start-of-step state.  Unlike a
slope's gait it does not lie on the model's Poincare section (the feet land at
different heights), so it is found by Newton's method on the full state.

Physics
    On a period of the gait the impact losses pay for the descent: the kinetic energy
    lost at the footfall is the weight times the stance foot's vertical drop per step,
    ``L sin(gamma) - height cos(gamma)^2`` for a step of length ``L`` along the tread.
    On level treads (``gamma = 0``) a step down powers the walker as a slope does.

Linearization
    ``A = dF/ds`` at ``s*`` has the model's section dimension of nonzero eigenvalues
    (the multipliers: the other directions are removed by the impact's constraints,
    the feet on their levels and, for the kneed walker, the straight swing leg).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..hybrid.simulate import check_options, check_real_number, check_state
from ..hybrid.tolerances import resolve_tol
from .jacobian import fd_jacobian
from .terrain import _check_cycle_model, _check_model, check_height, stance_descent, terrain_step

__all__ = ["StaircaseGait", "find_staircase_gait", "staircase_gaits"]


@dataclass(frozen=True)
class StaircaseGait:
    """A periodic gait on a staircase (:func:`find_staircase_gait`).

    Attributes
    ----------
    success : bool
    status, message : str
        ``"converged"``, or why not: ``"not_converged"`` (Newton's iterations ran out),
        ``"singular"`` (``F - I`` singular at an iterate: a multiplier at 1, e.g. at the
        fold where the branch ends), ``"diverged"`` (an iterate's step failed: Newton
        left the gait's neighbourhood; the message keeps the step's status), or, when
        the start itself does not complete a step, that step's status (``"fell"``,
        ``"no_impact"``, ``"invalid"``, ``"failed"``).
    state : ndarray (n,)
        Start-of-step state in the frame of ``model.gamma`` (NaN if not converged).
    height : float
        Floor step of every footfall (vertical, model length units, negative down).
    dgamma : float
        The treads' slope minus ``model.gamma``, rad.
    step_time, step_length : float
        Of a step map (model units; the length along the treads).  For a stride map
        (:class:`~hybridgait.models.AsymmetricCompassGait`), of the stride.
    multipliers : ndarray
        The nonzero eigenvalues of the full-state step Jacobian, by decreasing modulus
        (NaN if a perturbed step of the Jacobian failed at the converged state).
    stable : bool
    iterations : int
    residual : float
        ``max |F(s) - s|`` at the returned state.
    footfalls : int
        Footfalls per step map (2 for a stride), each on a floor step of ``height``.
    """

    success: bool
    status: str
    message: str
    state: np.ndarray
    height: float
    dgamma: float
    step_time: float
    step_length: float
    multipliers: np.ndarray
    stable: bool
    iterations: int
    residual: float
    model: object = field(default=None, repr=False, compare=False)
    footfalls: int = 1

    @property
    def speed(self) -> float:
        """Step length over step time (along the treads)."""
        return self.step_length / self.step_time

    @property
    def descent(self) -> float:
        """Vertical drop of the stance foot per step map,
        ``L sin(gamma) - footfalls * height * cos(gamma)^2`` (model length units): the
        treads' line falls by ``L sin(gamma)`` over the map's length ``L``, and every
        footfall lands on the level ``height cos(gamma)`` off it along its normal."""
        return float(stance_descent(self.step_length, self.model.gamma + self.dgamma, self.height,
                                    self.footfalls))

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(self.multipliers))) if self.multipliers.size else math.nan

    def __repr__(self):
        if not self.success:
            return f"StaircaseGait(success=False, status={self.status!r}, message={self.message!r})"
        from .._display import units_of

        tu, lu = units_of(self.model)
        mult = ", ".join(f"{m:.4g}" for m in self.multipliers)
        return (f"StaircaseGait(height={self.height:.6g} {lu}, tread slope="
                f"{self.model.gamma + self.dgamma:.6g} rad, step_time={self.step_time:.6g} {tu}, "
                f"step_length={self.step_length:.6g} {lu}, multipliers=[{mult}], stable={self.stable})")

    def _repr_html_(self):
        from .._display import html_table, units_of

        tu, lu = units_of(self.model)
        rows = [("status", self.status, ""), ("height", self.height, lu),
                ("tread slope", self.model.gamma + self.dgamma, "rad")]
        if self.success:
            rows += [("step_time", self.step_time, tu), ("step_length", self.step_length, lu),
                     ("descent per step", self.descent, lu), ("spectral radius", self.spectral_radius, ""),
                     ("stable", str(self.stable), "")]
            rows += [(n, float(v), "") for n, v in zip(self.model.state_names, self.state)]
        name = type(self.model).__name__ if self.model is not None else "walker"
        return html_table(f"Staircase gait of {name}", rows, note=self.message)


def _check_tread(model, dgamma) -> float:
    dgamma = check_real_number("dgamma", dgamma, "tread slope minus gamma, rad")
    if not abs(model.gamma + dgamma) < math.pi / 2:
        raise ValueError(f"dgamma: the treads' slope gamma + dgamma must be in (-pi/2, pi/2) rad, "
                         f"got {model.gamma + dgamma!r}")
    return float(dgamma)


def _start_state(model, start, dgamma, tol):
    """The Newton start in the frame of ``model.gamma``: ``start``'s state, or the gait of
    the treads' slope (the staircase gait at ``height = 0``) described in that frame."""
    if start is None:
        from .limit_cycle import find_limit_cycle

        tread = model.gamma + dgamma
        if not tread > 0:
            raise ValueError(f"start: on treads of slope {tread!r} rad the walker has no slope gait "
                             "to start from; pass a start state (e.g. the gait of a slope of the "
                             "same descent per step, put on these treads with on_ramp)")
        slope = model.with_params(gamma=tread) if dgamma else model
        cycle = find_limit_cycle(slope, tol=tol)
        if not cycle.success:
            raise ValueError(f"start: no gait of the treads' slope to start from ({cycle.message}); "
                             "pass one")
        return slope.on_ramp(cycle.state, -dgamma) if dgamma else cycle.state
    _check_cycle_model(model, start, "start")
    # A staircase gait's trailing foot is off its tread's line: no one-slope check.
    return check_state(model, getattr(start, "state", start), "start", validate=False)


#: ``F - I`` with a condition number above this is singular for Newton (a multiplier at
#: 1 to about the finite-difference Jacobian's accuracy).
SINGULAR_CONDITION = 1e10


def find_staircase_gait(model, height, *, start=None, dgamma=0.0, tol=None, method="DOP853",
                        backend="scipy", max_iter=None) -> StaircaseGait:
    """Newton's method on ``F(s, dgamma, height) = s`` in the full start-of-step state.

    Parameters
    ----------
    model : passive slope walker
        Its ``gamma`` plus ``dgamma`` is the treads' slope (0 for level treads).
    height : float
        The floor step of every footfall (vertical, model length units, negative down).
    start : LimitCycle, StaircaseGait or array_like, optional
        Start-of-step state in the frame of ``model.gamma``; by default the walker's
        gait on the treads' slope (``gamma + dgamma > 0``), which is the staircase gait
        at ``height = 0``.  Continue in small steps of ``height`` for large rises
        (:func:`staircase_gaits`).
    dgamma : float
        Tread slope minus ``model.gamma``, rad.
    tol : Tolerances, optional
        ``tol.newton`` is the convergence threshold on ``max |F(s) - s|``; the Jacobian
        is a central difference of step ``tol.fd_step``.
    backend : {"scipy", "fast"}
    max_iter : int, optional
        Newton iterations; default ``tol.max_newton``.

    Returns
    -------
    StaircaseGait
        A fall or a failed step during the iteration is its status, never an exception.
    """
    _check_model(model)
    h = check_height(height)
    dgamma = _check_tread(model, dgamma)
    check_options(backend, method)
    tol = resolve_tol(tol)
    max_iter = tol.max_newton if max_iter is None else max_iter
    if not (isinstance(max_iter, (int, np.integer)) and not isinstance(max_iter, bool) and max_iter >= 1):
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    s = np.array(_start_state(model, start, dgamma, tol), dtype=float)
    return _newton(model, s, h, dgamma, tol, method, backend, int(max_iter))


class _StepFailed(Exception):
    pass


def _newton(model, s, h, dgamma, tol, method, backend, max_iter) -> StaircaseGait:
    n = s.size

    def step(u):
        return terrain_step(model, u, dgamma, height=h, tol=tol, method=method, backend=backend)

    def F(u):
        r = step(u)
        if not r.success:
            raise _StepFailed(r)
        return r.state

    def fail(status, message, k, res=math.nan):
        return StaircaseGait(False, status, message, np.full(n, np.nan), h, dgamma, math.nan, math.nan,
                             np.array([]), False, k, res, model)

    res = math.nan
    for k in range(max_iter + 1):
        r = step(s)
        if not r.success:
            if k == 0:  # the start itself: a physical outcome of that state
                return fail(r.status, f"the start's step: {r.message}", k)
            return fail("diverged", f"iteration {k}: Newton's iterate does not complete a step "
                        f"({r.status}: {r.message})", k, res)
        res = float(np.max(np.abs(r.state - s)))
        if res < tol.newton:
            return _converged(model, s, r, h, dgamma, k, res, tol, F)
        if k == max_iter:
            break
        try:
            G = fd_jacobian(F, s, step=tol.fd_step) - np.eye(n)
        except _StepFailed as exc:
            return fail("diverged", f"iteration {k}: a perturbed step of the Jacobian does not complete "
                        f"({exc.args[0].status}: {exc.args[0].message})", k, res)
        if not np.linalg.cond(G) < SINGULAR_CONDITION:
            return fail("singular", f"iteration {k}: F - I is singular (a multiplier at 1: the end "
                        "of the branch, a fold)", k, res)
        s = s - np.linalg.solve(G, r.state - s)
    return fail("not_converged", f"no convergence in {max_iter} iterations (residual {res:.3g})",
                max_iter, res)


def _converged(model, s, r, h, dgamma, k, res, tol, F) -> StaircaseGait:
    footfalls = sum(1 for i in r.impacts if i.footfall)
    dim = len(model.hybrid.section.names)
    message = f"converged in {k} iteration(s)"
    try:
        eig = np.linalg.eigvals(fd_jacobian(F, s, step=tol.fd_step))
        mult = eig[np.argsort(-np.abs(eig))][:dim]
    except _StepFailed as exc:  # the gait is there; its linearization is not
        mult = np.full(dim, np.nan)
        message += (f"; no multipliers: a perturbed step does not complete ({exc.args[0].status}: "
                    f"{exc.args[0].message})")
    return StaircaseGait(True, "converged", message, s, h, dgamma, r.step_time, r.step_length, mult,
                         bool(np.all(np.abs(mult) < 1.0)), k, res, model, footfalls)


def staircase_gaits(model, heights, *, start=None, dgamma=0.0, tol=None, **kwargs) -> list:
    """Staircase gaits along a sequence of floor steps ``heights`` (model length units),
    each found from the last converged one (natural continuation in the rise); the
    first from ``start`` (default: the treads' slope gait, found once).  Order
    ``heights`` from the start outwards (e.g. ``0, -0.002, -0.004, ...``) in steps small
    enough for Newton.

    Returns one :class:`StaircaseGait` per height; a height where Newton fails is a
    failed entry (its status says why) and the next starts again from the last
    converged gait.  ``kwargs`` go to :func:`find_staircase_gait`.
    """
    _check_model(model)
    h = np.asarray(heights, dtype=object)
    if h.ndim != 1 or h.size == 0:
        raise ValueError(f"heights must be a non-empty 1-D sequence of floor steps, got {heights!r}")
    values = [check_height(v, "heights") for v in h]
    dgamma = _check_tread(model, dgamma)
    s = _start_state(model, start, dgamma, resolve_tol(tol))
    out = []
    for v in values:
        g = find_staircase_gait(model, v, start=s, dgamma=dgamma, tol=tol, **kwargs)
        out.append(g)
        if g.success:
            s = g.state
    return out
