"""How accurate is a step map?  The map at a tolerance against the same map integrated
with tighter tolerances.

An adaptive integrator's tolerance bounds the local error estimate, not the error of
the map, and the estimate can fail where the vector field is stiff or not smooth (the
7-link biped's finite-time law inside its smoothing layer, ``docs/biped7.md``).
:func:`step_map_error` measures instead of assuming: it reruns the map with ``rtol``
and ``atol`` divided by ``factor`` and reports the differences.  For a well-behaved
map the error falls with the tolerance, so the difference estimates the error of the
coarser map; a difference much larger than ``rtol`` flags an unreliable tolerance.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..hybrid.tolerances import Tolerances, resolve_tol
from .step_map import StepResult, step_map

__all__ = ["MapError", "step_map_error"]

_MIN_RTOL = 100 * np.finfo(float).eps  # scipy's floor for rtol


@dataclass(frozen=True)
class MapError:
    """The step map at ``tol`` against the map at tighter tolerances.

    Attributes
    ----------
    success : bool
        Both maps completed (otherwise the errors are NaN; ``message`` says which failed).
    message : str
    state_error : float
        Largest absolute difference of the post-impact states (model units).
    step_time_error, step_length_error : float
        Absolute differences of the step times and lengths.
    relative_state_error : float
        ``state_error / max(1, |x_tight|_inf)``: comparable with ``rtol``.
    rtol, tight_rtol : float
        The two relative tolerances compared.
    result, tight : StepResult
        The map at ``tol`` and at the tighter tolerances.
    """

    success: bool
    message: str
    state_error: float
    step_time_error: float
    step_length_error: float
    relative_state_error: float
    rtol: float
    tight_rtol: float
    result: StepResult
    tight: StepResult


def step_map_error(model, x, *, tol=None, factor=100.0, controller=None, backend="scipy",
                   method="DOP853") -> MapError:
    """Estimate the integration error of one step map from ``x``.

    Parameters
    ----------
    model, x, controller, backend, method
        As for :func:`~hybridgait.step_map`.
    tol : Tolerances, optional
        The tolerances whose accuracy is estimated (default: the library's).
    factor : float
        ``rtol`` and ``atol`` of the reference map are ``factor`` times smaller (> 1;
        ``rtol`` is kept at or above ``100 eps``, about 2.2e-14, scipy's floor).

    Returns
    -------
    MapError
        A failed map (a fall, or a different outcome at the two tolerances) is reported
        in ``success`` and ``message``, not raised.
    """
    tol = resolve_tol(tol)
    if not isinstance(tol, Tolerances):
        raise ValueError(f"tol must be a Tolerances, got {type(tol).__name__}")
    if not (isinstance(factor, (int, float, np.integer, np.floating)) and not isinstance(factor, bool)
            and factor > 1 and np.isfinite(factor)):
        raise ValueError(f"factor must be a finite number > 1, got {factor!r}")
    if not tol.rtol > 2 * _MIN_RTOL:
        raise ValueError(f"tol.rtol must be > {2 * _MIN_RTOL:.3g} for an error estimate: the reference map "
                         f"needs a tighter rtol, and scipy's floor is {_MIN_RTOL:.3g} (got {tol.rtol!r})")
    rtol = max(tol.rtol / float(factor), _MIN_RTOL)
    tight_tol = tol.with_(rtol=rtol, atol=tol.atol * rtol / tol.rtol)
    kw = dict(controller=controller, backend=backend, method=method)
    coarse = step_map(model, x, tol=tol, **kw)
    tight = step_map(model, x, tol=tight_tol, **kw)
    nan = float("nan")
    if not (coarse.success and tight.success):
        which = " and ".join(n for n, r in (("at tol", coarse), ("at the tighter tol", tight))
                             if not r.success)
        reasons = list(dict.fromkeys(r.message for r in (coarse, tight) if not r.success))
        msg = f"the map failed {which}: " + "; ".join(reasons)
        return MapError(False, msg, nan, nan, nan, nan, tol.rtol, rtol, coarse, tight)
    err = float(np.max(np.abs(coarse.state - tight.state)))
    rel = err / max(1.0, float(np.max(np.abs(tight.state))))
    return MapError(True, f"state error {err:.3g} (relative {rel:.3g}) at rtol {tol.rtol:g}, "
                    f"against rtol {rtol:g}", err, abs(coarse.step_time - tight.step_time),
                    abs(coarse.step_length - tight.step_length), rel, tol.rtol, rtol, coarse, tight)
