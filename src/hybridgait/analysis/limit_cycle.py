"""Periodic gaits: fixed points of the (k-times iterated) step map.

The unknowns live on the Poincaré section just after the step-ending impact.  The
section constraint (for two-legged walkers ``th_sw = -th_st``) is solved by the
model's :class:`~hybridgait.hybrid.Section`, which maps a full state to independent
coordinates ``z`` and back.  The map ``P(z) = reduce(step(lift(z)))`` then has
only the non-trivial multipliers: the trivial one (+1 along the flow, or 0 across
the impact surface) belongs to the removed direction.  Newton's method solves
``P^k(z) - z = 0`` with a damped step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Optional

import numpy as np

from ..hybrid.model import DomainError, InvalidStateError
from ..hybrid.tolerances import resolve_tol
from .step_map import StepResult, step_map

__all__ = ["LimitCycle", "SectionMapResult", "find_limit_cycle", "section_map", "section_jacobian"]

#: Newton's damped step: accepted when the residual falls by the factor
#: ``1 - ARMIJO * lam`` (Armijo's sufficient decrease); halved down to ``MIN_DAMPING``.
ARMIJO, MIN_DAMPING = 1e-4, 1e-4


@dataclass(frozen=True)
class LimitCycle:
    """A periodic gait (or the record of a failed search).

    Attributes
    ----------
    state : ndarray
        Full-layout state just after the step-ending impact (start of a step).
    step_time, step_length, speed : float
        Mean over the ``period`` steps (model units: s and m for SI models).
    jacobian : ndarray
        Jacobian of the ``period``-times iterated section map, ``(d, d)``.
    multipliers : ndarray
        Its eigenvalues (the non-trivial Floquet multipliers), by decreasing modulus.
    stable : bool
        All multipliers strictly inside the unit circle.
    success : bool
        Newton converged (residual below ``tol.newton``) on a map that completed.
    message : str
    iterations : int
    period : int
    residual : float
        Max-norm of ``P^k(z) - z`` at ``state``.
    steps : tuple of StepResult
        The ``period`` steps of the cycle.
    least_period : int
        The smallest number of steps after which the gait repeats (a divisor of
        ``period``: a period-2 search can land on a period-1 gait, also a fixed point
        of ``P^2``); 0 where not determined (a failed search, a hand-built cycle).
    """

    state: np.ndarray
    step_time: float
    step_length: float
    speed: float
    jacobian: np.ndarray
    multipliers: np.ndarray
    stable: bool
    success: bool
    message: str
    iterations: int
    period: int = 1
    residual: float = np.nan
    steps: tuple = field(default=(), repr=False)
    state_names: tuple = ()
    #: The walker this is a gait of (units, plots, saving); None for hand-built cycles.
    model: object = field(default=None, repr=False, compare=False)
    least_period: int = 0

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(self.multipliers))) if self.multipliers.size else np.nan

    def __repr__(self):
        if not self.success:
            return f"LimitCycle(success=False, message={self.message!r}, iterations={self.iterations})"
        st = ", ".join(f"{n}={v:.6g}" for n, v in zip(self.state_names, self.state))
        mult = ", ".join(f"{m:.4g}" for m in self.multipliers)
        tu, lu = ((f" {self.model.time_unit}", f" {self.model.length_unit}")
                  if hasattr(self.model, "time_unit") else ("", ""))
        speed = f" {lu.strip()}/{tu.strip()}" if tu else ""
        return (f"LimitCycle(period={self.period}, {st}, step_time={self.step_time:.6g}{tu}, "
                f"step_length={self.step_length:.6g}{lu}, speed={self.speed:.6g}{speed}, "
                f"multipliers=[{mult}], stable={self.stable})")

    def _repr_html_(self):
        from .._display import html_table, state_units, units_of

        name = type(self.model).__name__ if self.model is not None else "walker"
        if not self.success:
            return html_table(f"LimitCycle of {name}: not found", [], note=self.message)
        tu, lu = units_of(self.model)
        rows = list(zip(self.state_names, self.state, state_units(self.model, self.state_names)))
        rows += [("step_time", self.step_time, tu), ("step_length", self.step_length, lu),
                 ("speed", self.speed, f"{lu}/{tu}"), ("period", str(self.period), "steps")]
        rows += [(f"multiplier {i}", m, f"|.| = {abs(m):.4g}") for i, m in enumerate(self.multipliers)]
        rows += [("stable", str(self.stable), ""), ("residual", self.residual, "")]
        return html_table(f"LimitCycle of {name}", rows, note=self.message)

    def plot(self, *, axes=None, **kwargs):
        """Phase portraits over one period and the multipliers on the unit circle;
        see :func:`hybridgait.plotting.plot_cycle`."""
        from ..plotting.cycle import plot_cycle

        return plot_cycle(self, axes=axes, **kwargs)


def section_success(result) -> bool:
    """A section map's result (:class:`SectionMapResult`, :class:`SectionMapJacobian`)
    succeeded: every step did, and ``z`` is set."""
    return result.z is not None


def section_message(result) -> str:
    """The failed step's ``"status: reason"`` of a section map's result ("" on success)."""
    if section_success(result) or not result.steps:
        return ""
    last = result.steps[-1]
    return f"{last.status}: {last.message}"


class SectionMapResult(NamedTuple):
    """``P^period(z)`` on the Poincare section (:func:`section_map`); unpacks as
    ``z_next, steps = section_map(...)``.

    Attributes
    ----------
    z : ndarray or None
        The image on the section (section coordinates); None if a step failed.
    steps : tuple of StepResult
        The step maps taken, the failed one last.
    """

    z: Optional[np.ndarray]
    steps: tuple

    success = property(section_success, doc="True when every step succeeded (``z`` is set).")
    message = property(section_message, doc='The failed step\'s status and reason ("" on success).')


def check_period(period):
    """Refuse a period that is not an integer >= 1 (steps per cycle)."""
    if not (isinstance(period, (int, np.integer)) and not isinstance(period, bool) and period >= 1):
        raise ValueError(f"period must be an integer >= 1, got {period!r}")


def section_map(model, z, *, period=1, tol=None, method="DOP853", controller=None,
                backend="scipy") -> SectionMapResult:
    """``P^period(z)`` on the section: a :class:`SectionMapResult` ``(z_next, steps)``,
    ``z_next`` None if a step fails."""
    check_period(period)
    sec = model.hybrid.section if controller is None else model.hybrid_system(controller=controller).section
    x = sec.lift(np.asarray(z, float))
    steps = []
    for _ in range(period):
        try:
            r = step_map(model, x, tol=tol, method=method, controller=controller, backend=backend)
        except (InvalidStateError, DomainError) as exc:
            # A Newton or continuation iterate outside the model's state domain (the
            # model's validate_state): a failed map.  Any other error propagates.
            n = len(model.state_names)
            steps.append(StepResult(False, "invalid", str(exc), np.full(n, np.nan), np.nan, np.nan, ()))
            return SectionMapResult(None, tuple(steps))
        steps.append(r)
        if not r.success:
            return SectionMapResult(None, tuple(steps))
        x = r.state
    return SectionMapResult(sec.reduce(x), tuple(steps))


def section_jacobian(model, z, *, period=1, tol=None, method="DOP853", controller=None,
                     backend="scipy"):
    """Central-difference Jacobian of ``P^period`` at ``z``, step ``tol.fd_step``, of
    the section maps of ``backend`` (the exact Jacobian, variational equations and
    saltation, is ``find_limit_cycle``'s default, ``jacobian="variational"``).

    Returns None if a perturbed map fails (the gait is at the edge of existence).
    """
    check_period(period)
    tol = resolve_tol(tol)
    z = np.asarray(z, float)
    d = z.size
    Jac = np.empty((d, d))
    for j in range(d):
        h = tol.fd_step * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        fp, _ = section_map(model, zp, period=period, tol=tol, method=method,
                            controller=controller, backend=backend)
        fm, _ = section_map(model, zm, period=period, tol=tol, method=method,
                            controller=controller, backend=backend)
        if fp is None or fm is None:
            return None
        Jac[:, j] = (fp - fm) / (2 * h)
    return Jac


def _failed(message, iterations, d, period, names, x=None, model=None):
    n = len(names)
    return LimitCycle(np.full(n, np.nan) if x is None else x, np.nan, np.nan, np.nan,
                      np.full((d, d), np.nan), np.full(d, np.nan), False, False, message,
                      iterations, period, np.nan, (), names, model)


def _jacobian(model, z, jacobian, kw):
    """Jacobian of ``P^period`` at ``z`` by the chosen method (None if a step fails)."""
    if jacobian == "fd":
        return section_jacobian(model, z, **kw)
    if kw.get("backend") == "fast":
        # The same variational equations and saltation, compiled with the map itself.
        from ..fast import section_jacobian_fast

        return section_jacobian_fast(model, z, period=kw["period"], tol=kw["tol"],
                                     controller=kw["controller"])
    from .jacobian import section_map_jacobian

    _, Jac, _ = section_map_jacobian(model, z, period=kw["period"], tol=kw["tol"],
                                     method=kw["method"], controller=kw["controller"])
    return Jac


def find_limit_cycle(model, guess=None, *, period=1, tol=None, method="DOP853", controller=None,
                     backend="scipy", max_iter=None, jacobian="variational") -> LimitCycle:
    """Find a periodic gait by damped Newton iteration on the section map.

    Parameters
    ----------
    model : walker model
    guess : array_like, optional
        Full-layout start-of-step state; ``model.default_guess()`` if None.
    period : int
        Number of steps of the cycle (``P^period(z) = z``).
    tol : Tolerances, optional
        ``tol.newton`` is the convergence threshold on the residual max-norm,
        ``tol.fd_step`` the finite-difference step.
    method, controller, backend :
        Passed to :func:`~hybridgait.analysis.step_map`.
    max_iter : int, optional
        Default ``tol.max_newton``.
    jacobian : {"variational", "fd"}
        How the Jacobian of the section map is formed: ``"variational"`` (default)
        integrates the variational equations with saltation matrices at every guard
        (:func:`~hybridgait.analysis.section_map_jacobian`; multipliers accurate to
        about 1e-9, see ``docs/analysis.md``); ``"fd"`` takes central differences of
        the map with step ``tol.fd_step`` (error about 1e-4 to 1e-3 on the walkers,
        from the truncation error of the large step).

    Returns
    -------
    LimitCycle
        ``success=False`` with the reason if the search fails; a failed search
        never returns a cycle marked as converged.
    """
    from ..hybrid.simulate import check_model, check_options, check_state

    check_model(model)
    check_options(backend, method)
    tol = resolve_tol(tol)
    check_period(period)
    if jacobian not in ("variational", "fd"):
        raise ValueError(f"jacobian must be 'variational' or 'fd', got {jacobian!r}")
    if max_iter is not None and not (isinstance(max_iter, (int, np.integer)) and not isinstance(max_iter, bool)
                                     and max_iter >= 1):
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    max_iter = tol.max_newton if max_iter is None else int(max_iter)
    hs = model.hybrid if controller is None else model.hybrid_system(controller=controller)
    sec = hs.section
    names = tuple(model.state_names)
    d = sec.dim
    if controller is None and getattr(model, "slope_powered", False) and not model.gamma > 0:
        return _failed(f"no passive gait on level or uphill ground (gamma = {model.gamma:g} rad): the "
                       "impacts dissipate energy that only a downhill slope restores", 0, d, period,
                       names, model=model)
    x0 = model.default_guess() if guess is None else check_state(model, guess, "guess")
    kw = dict(period=period, tol=tol, method=method, controller=controller, backend=backend)
    z = sec.reduce(x0)
    fz, steps = section_map(model, z, **kw)
    if fz is None:
        return _failed(f"the guess does not complete {period} step(s): {steps[-1].message}", 0, d,
                       period, names, model=model)
    F = fz - z
    it = 0
    while True:
        res = float(np.max(np.abs(F)))
        if res < tol.newton:
            break
        if it >= max_iter:
            return _failed(f"Newton did not converge in {max_iter} iterations (residual {res:.3g})",
                           it, d, period, names, model=model)
        Jac = _jacobian(model, z, jacobian, kw)
        if Jac is None:
            return _failed("a perturbed step failed while forming the Jacobian", it, d, period, names, model=model)
        try:
            dz = np.linalg.solve(Jac - np.eye(d), -F)
        except np.linalg.LinAlgError:
            return _failed("singular Newton matrix J - I (a fold: multiplier at +1)", it, d, period,
                           names, model=model)
        # Damped step: halve until the residual decreases and every step completes.
        lam = 1.0
        while True:
            z_try = z + lam * dz
            f_try, steps_try = section_map(model, z_try, **kw)
            if f_try is not None and np.max(np.abs(f_try - z_try)) < (1 - ARMIJO * lam) * res:
                break
            lam *= 0.5
            if lam < MIN_DAMPING:
                return _failed(f"line search failed at residual {res:.3g}", it, d, period, names, model=model)
        z, F, steps = z_try, f_try - z_try, steps_try
        it += 1
    Jac = _jacobian(model, z, jacobian, kw)
    if Jac is None:
        return _failed("converged, but a perturbed step fails: the gait is at the edge of existence",
                       it, d, period, names, model=model)
    mult = np.linalg.eigvals(Jac)
    mult = mult[np.argsort(-np.abs(mult))]
    step_time = float(np.mean([s.step_time for s in steps]))
    step_length = float(np.mean([s.step_length for s in steps]))
    msg = f"converged in {it} Newton iteration(s), residual {float(np.max(np.abs(F))):.2e}"
    least = period
    for k in range(1, period):
        # A period-n search can land on a gait of a divisor period (a period-1 gait is
        # also a fixed point of P^2): say so, rather than label it period n silently.
        if period % k == 0 and np.max(np.abs(sec.reduce(steps[k - 1].state) - z)) < 100 * tol.newton:
            msg += (f"; the gait repeats after {k} step(s): a period-{k} gait (search for "
                    f"period {k}, or start nearer a period-{period} gait)")
            least = k
            break
    return LimitCycle(sec.lift(z), step_time, step_length, step_length / step_time, Jac, mult,
                      bool(np.all(np.abs(mult) < 1.0)), True, msg, it, period,
                      float(np.max(np.abs(F))), steps, names, model, least)
