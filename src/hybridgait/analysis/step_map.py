"""The step map: from just after one heel strike to just after the next."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..hybrid.simulate import simulate
from ..hybrid.tolerances import resolve_tol

__all__ = ["StepResult", "step_map", "map_length"]


@dataclass(frozen=True)
class StepResult:
    """One application of the step map.

    Attributes
    ----------
    success : bool
    status, message : str
        As for :class:`~hybridgait.hybrid.Trajectory`.
    state : ndarray
        Full-layout state just after the step-ending impact (NaN if it failed).
    step_time : float
        Time from the start of the step to its ending impact (model time units).
    step_length : float
        Distance along the slope between the feet at that impact (model length units);
        for a map spanning several footfalls (a stride of
        :class:`~hybridgait.models.AsymmetricCompassGait`), the sum of their step
        lengths, so that ``speed`` is the walking speed.
    impacts : tuple of Impact
    nfev : int
    """

    success: bool
    status: str
    message: str
    state: np.ndarray
    step_time: float
    step_length: float
    impacts: tuple
    nfev: int = 0

    @property
    def speed(self) -> float:
        return self.step_length / self.step_time

    def _repr_html_(self):
        from .._display import html_table

        # A step result does not carry the model: the state is shown by index.
        names = [f"x[{i}]" for i in range(len(self.state))]
        rows = [("success", str(self.success), ""), ("status", self.status, ""),
                ("step_time", self.step_time, ""), ("step_length", self.step_length, ""),
                ("impacts", ", ".join(i.kind for i in self.impacts), ""), ("nfev", str(self.nfev), "")]
        rows += [(n, v, "") for n, v in zip(names, self.state)]
        return html_table("StepResult", rows, note=self.message)


_step_map_fast = None


def step_map(model, x, *, tol=None, method="DOP853", controller=None, backend="scipy",
             t0=0.0, validate=True) -> StepResult:
    """Apply the step map once to the start-of-step state ``x`` (full layout).

    Returns a :class:`StepResult`; a fall or a missing impact is reported in its
    ``status``, never raised.  ``validate=False`` skips the model's physical check of
    ``x`` (see :func:`~hybridgait.simulate`).
    """
    tol = resolve_tol(tol)
    if backend == "fast":
        if isinstance(model, type):
            from ..hybrid.simulate import check_model

            check_model(model)
        global _step_map_fast
        if _step_map_fast is None:  # imported once: an import statement per call costs a microsecond
            from ..fast import step_map_fast as _step_map_fast
        return _step_map_fast(model, x, tol=tol, method=method, controller=controller, t0=t0,
                              validate=validate)
    traj = simulate(model, x, steps=1, tol=tol, method=method, controller=controller,
                    record=False, backend=backend, t0=t0, validate=validate)
    n = len(model.state_names)
    if not traj.success:
        return StepResult(False, traj.status, traj.message, np.full(n, np.nan), np.nan, np.nan,
                          traj.impacts, traj.nfev)
    last = traj.heel_strikes[-1]
    return StepResult(True, "completed", traj.message, last.state_plus, last.t - t0,
                      map_length(model, traj.impacts), traj.impacts, traj.nfev)


def map_length(model, impacts) -> float:
    """Distance the walker advances in one map: the step length of its footfall (the
    sum over its footfalls for a map that spans several, e.g. a stride)."""
    return float(sum(model.step_length(i.state_minus) for i in impacts if i.footfall))
