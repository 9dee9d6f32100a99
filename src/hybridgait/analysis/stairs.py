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

from ..hybrid.simulate import check_options, check_state
from ..hybrid.tolerances import resolve_tol
from .jacobian import fd_jacobian
from .terrain import _check_cycle_model, _check_model, check_height, terrain_step

__all__ = ["StaircaseGait", "find_staircase_gait", "staircase_gaits"]


@dataclass(frozen=True)
class StaircaseGait:
    """A periodic gait on a staircase (:func:`find_staircase_gait`).

    Attributes
    ----------
    success : bool
    status, message : str
        ``"converged"``, or why not: ``"not_converged"`` (Newton's iterations ran out),
        ``"singular"`` (a multiplier at 1), or a failing step's status (``"fell"``,
        ``"no_impact"``, ``"invalid"``, ``"failed"``).
    state : ndarray (n,)
        Start-of-step state in the frame of ``model.gamma`` (NaN if not converged).
    height : float
        Floor step of every footfall (vertical, model length units, negative down).
    dgamma : float
        The treads' slope minus ``model.gamma``, rad.
    step_time, step_length : float
        Of a step (model units; the length along the tread).
    multipliers : ndarray
        The nonzero eigenvalues of the full-state step Jacobian, by decreasing modulus.
    stable : bool
    iterations : int
    residual : float
        ``max |F(s) - s|`` at the returned state.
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

    @property
    def speed(self) -> float:
        """Step length over step time (along the treads)."""
        return self.step_length / self.step_time

    @property
    def descent(self) -> float:
        """Vertical drop of the stance foot per step, ``L sin(gamma) - height cos(gamma)^2``
        (model length units; the ground line of the treads falls by ``L sin(gamma)``, and
        the foot lands on the level ``height cos(gamma)`` off it along its normal)."""
        g = self.model.gamma + self.dgamma
        return self.step_length * math.sin(g) - self.height * math.cos(g) ** 2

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


def _start_state(model, start):
    if start is None:
        from .limit_cycle import find_limit_cycle

        if not model.gamma > 0:
            raise ValueError(f"start: on treads of slope {model.gamma!r} rad the walker has no slope "
                             "gait to start from; pass a start state (e.g. the gait of a slope of "
                             "the same descent per step, put on these treads with on_ramp)")
        cycle = find_limit_cycle(model)
        if not cycle.success:
            raise ValueError(f"start: no gait of the slope to start from ({cycle.message}); pass one")
        return cycle.state
    _check_cycle_model(model, start, "start")
    return check_state(model, getattr(start, "state", start), "start")


def find_staircase_gait(model, height, *, start=None, dgamma=0.0, tol=None, method="DOP853",
                        backend="scipy", max_iter=30) -> StaircaseGait:
    """Newton's method on ``F(s, dgamma, height) = s`` in the full start-of-step state.

    Parameters
    ----------
    model : passive slope walker
        Its ``gamma`` plus ``dgamma`` is the treads' slope (0 for level treads).
    height : float
        The floor step of every footfall (vertical, model length units, negative down).
    start : LimitCycle or array_like, optional
        Start-of-step state in the frame of ``model.gamma``; by default the walker's
        gait on its slope (``model.gamma > 0``), which is the staircase gait at
        ``height = 0``.  Continue in small ``height`` steps from there for large rises.
    dgamma : float
        Tread slope minus ``model.gamma``, rad.
    tol : Tolerances, optional
        ``tol.newton`` is the convergence threshold on ``max |F(s) - s|``; the Jacobian
        is a central difference of step ``tol.fd_step``.
    backend : {"scipy", "fast"}

    Returns
    -------
    StaircaseGait
        A fall or a failed step during the iteration is its status, never an exception.
    """
    _check_model(model)
    h = check_height(height)
    dgamma = check_height(dgamma, "dgamma")
    if not abs(model.gamma + dgamma) < math.pi / 2:
        raise ValueError(f"dgamma: the treads' slope gamma + dgamma must be in (-pi/2, pi/2) rad, "
                         f"got {model.gamma + dgamma!r}")
    if not (isinstance(max_iter, (int, np.integer)) and not isinstance(max_iter, bool) and max_iter >= 1):
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    check_options(backend, method)
    tol = resolve_tol(tol)
    s = np.array(_start_state(model, start), dtype=float)
    n = s.size
    kw = dict(tol=tol, method=method, backend=backend)

    def step(u):
        return terrain_step(model, u, dgamma, height=h, **kw)

    def fail(status, message, k, res=math.nan):
        return StaircaseGait(False, status, message, np.full(n, np.nan), h, dgamma, math.nan, math.nan,
                             np.array([]), False, k, res, model)

    class _StepFailed(Exception):
        pass

    def F(u):
        r = step(u)
        if not r.success:
            raise _StepFailed(r)
        return r.state

    for k in range(max_iter + 1):
        r = step(s)
        if not r.success:
            return fail(r.status, f"iteration {k}: {r.message}", k)
        res = float(np.max(np.abs(r.state - s)))
        try:
            A = fd_jacobian(F, s, step=tol.fd_step)
        except _StepFailed as exc:
            return fail(exc.args[0].status, f"iteration {k}, a perturbed step: {exc.args[0].message}",
                        k, res)
        if res < tol.newton:
            eig = np.linalg.eigvals(A)
            dim = len(model.hybrid.section.names)
            mult = eig[np.argsort(-np.abs(eig))][:dim]
            return StaircaseGait(True, "converged", f"converged in {k} iteration(s)", s, h, dgamma,
                                 r.step_time, r.step_length, mult, bool(np.all(np.abs(mult) < 1.0)),
                                 k, res, model)
        if k == max_iter:
            break
        try:
            s = s - np.linalg.solve(A - np.eye(n), r.state - s)
        except np.linalg.LinAlgError:
            return fail("singular", f"iteration {k}: F - I is singular (a multiplier at 1)", k, res)
        if not np.all(np.isfinite(s)):
            return fail("singular", f"iteration {k}: the Newton step is not finite", k, res)
    return fail("not_converged", f"no convergence in {max_iter} iterations (residual {res:.3g})",
                max_iter, res)


def staircase_gaits(model, heights, *, start=None, **kwargs) -> list:
    """Staircase gaits along a sequence of floor steps ``heights`` (model length units),
    each found from the last converged one (natural continuation in the rise); the
    first from ``start`` (default: the slope's gait).  Order ``heights`` from the start
    outwards (e.g. ``0, -0.002, -0.004, ...``) in steps small enough for Newton.

    Returns one :class:`StaircaseGait` per height; a height where Newton fails is a
    failed entry (its status says why) and the next starts again from the last
    converged gait.  ``kwargs`` go to :func:`find_staircase_gait`.
    """
    h = np.asarray(heights, dtype=object)
    if h.ndim != 1 or h.size == 0:
        raise ValueError(f"heights must be a non-empty 1-D sequence of floor steps, got {heights!r}")
    values = [check_height(v, "heights") for v in h]
    s = start
    out = []
    for v in values:
        g = find_staircase_gait(model, v, start=s, **kwargs)
        out.append(g)
        if g.success:
            s = g.state
    return out
