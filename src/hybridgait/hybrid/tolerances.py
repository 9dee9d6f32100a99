"""Named numerical tolerances, one value for a whole computation."""
from __future__ import annotations

from dataclasses import dataclass, replace

__all__ = ["Tolerances", "DEFAULT_TOLERANCES", "resolve_tol"]


@dataclass(frozen=True)
class Tolerances:
    """Tolerances of integration, event location and Newton iteration.

    The hierarchy matters: the Newton tolerance must sit well above the error of
    one step map (about ``rtol`` times the size of the state, accumulated over a
    step), and the finite-difference step of Jacobians is derived from ``rtol``
    (``fd_step``) so that truncation and integration noise balance.

    Attributes
    ----------
    rtol, atol : float
        Relative and absolute tolerance of the ODE integrator (per component).
    event : float
        Absolute tolerance (in time units) on the location of a guard crossing.
    arming : float
        A guard with the default arming rule is armed once its value has been at
        least this far on the pre-crossing side (see :class:`~hybridgait.hybrid.Guard`).
    newton : float
        Newton stops when the max-norm of the fixed-point residual is below this.
    max_newton : int
        Maximum number of Newton iterations.
    guard_samples : int
        Interior points of every accepted step at which guards are also evaluated
        (on the dense output), so that two crossings inside one step are not missed
        (0, the default: only the step's ends; see ``docs/numerics.md``).
    max_impacts : int
        Most impacts in one step: beyond it the simulation stops with status
        ``"invalid"`` (Zeno-like accumulation of impacts, which would otherwise
        never reach the step's time limit).
    """

    rtol: float = 1e-11
    atol: float = 1e-12
    event: float = 1e-14
    arming: float = 1e-9
    newton: float = 1e-9
    max_newton: int = 30
    guard_samples: int = 0
    max_impacts: int = 100

    def __post_init__(self):
        for name in ("rtol", "atol", "event", "arming", "newton"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 < v < 1):
                raise ValueError(f"Tolerances.{name} must be in (0, 1), got {v!r}")
        if self.rtol < 1e-14:
            raise ValueError(f"Tolerances.rtol must be >= 1e-14 (machine precision), got {self.rtol!r}")
        if not (isinstance(self.max_newton, int) and self.max_newton >= 1):
            raise ValueError(f"Tolerances.max_newton must be an integer >= 1, got {self.max_newton!r}")
        if not (isinstance(self.guard_samples, int) and not isinstance(self.guard_samples, bool)
                and self.guard_samples >= 0):
            raise ValueError(f"Tolerances.guard_samples must be an integer >= 0, got {self.guard_samples!r}")
        if not (isinstance(self.max_impacts, int) and not isinstance(self.max_impacts, bool)
                and self.max_impacts >= 1):
            raise ValueError(f"Tolerances.max_impacts must be an integer >= 1, got {self.max_impacts!r}")

    @property
    def fd_step(self) -> float:
        """Central-difference step for step-map Jacobians: ``sqrt(rtol)``.

        The error of a central difference is about ``h^2 |P3| / 6 + rtol / h`` with
        ``P3`` the third derivative of the map.  Step maps of walkers are strongly
        nonlinear (``|P3|`` of order 1e2-1e3 for the simplest walker), so the
        textbook ``rtol**(1/3)`` leaves a truncation error near 1e-3 in the
        multipliers; ``sqrt(rtol)`` keeps both terms near ``sqrt(rtol)`` (measured in
        ``docs/numerics.md``).
        """
        return self.rtol ** 0.5

    def with_(self, **changes) -> "Tolerances":
        """A copy with some tolerances changed."""
        return replace(self, **changes)


DEFAULT_TOLERANCES = Tolerances()


def resolve_tol(tol) -> Tolerances:
    """``tol``, or :data:`DEFAULT_TOLERANCES` for None; ``ValueError`` for anything that
    is not a :class:`Tolerances` (a bare number is ambiguous: ``rtol``? ``newton``?)."""
    if tol is None:
        return DEFAULT_TOLERANCES
    if not isinstance(tol, Tolerances):
        raise ValueError(f"tol must be a Tolerances (hybridgait.Tolerances(rtol=1e-9, ...)) or None, "
                         f"got {type(tol).__name__} {tol!r}")
    return tol
