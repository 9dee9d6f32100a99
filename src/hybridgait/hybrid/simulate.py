"""The hybrid simulation driver."""
from __future__ import annotations

import math

import numpy as np

from .integrate import integrate_phase
from .model import DomainError, InvalidStateError
from .tolerances import Tolerances, resolve_tol
from .trajectory import Impact, Trajectory

__all__ = ["simulate", "check_state", "check_model", "check_options", "prepare_run"]


def check_model(model, name="model"):
    """Raise ``ValueError`` unless ``model`` is a walker instance (a class, e.g.
    ``CompassGait`` instead of ``CompassGait()``, is the common slip)."""
    if isinstance(model, type):
        raise ValueError(f"{name} must be a walker instance, e.g. {model.__name__}(), got the class "
                         f"{model.__name__} itself")
    if not (hasattr(model, "state_names") and (hasattr(model, "hybrid_system") or hasattr(model, "hybrid"))):
        raise ValueError(f"{name} must be a walker model (CompassGait(), KneedWalker(), ...), got "
                         f"{type(model).__name__}")
    return model


def check_options(backend="scipy", method="DOP853", method_name="method"):
    """Raise ``ValueError`` for an unknown ``backend`` or integration ``method``, before
    any computation (a typo must not become a failed result).  ``method_name`` is the
    caller's name for the integration method (``continue_cycles`` calls it
    ``integrator``)."""
    from .integrate import METHODS

    if backend not in ("scipy", "fast"):
        raise ValueError(f"backend must be 'scipy' or 'fast', got {backend!r}")
    if method not in METHODS:
        raise ValueError(f"{method_name} must be one of {sorted(METHODS)}, got {method!r}")
    if backend == "fast" and method != "DOP853":
        raise ValueError(f"backend='fast' integrates with DOP853 only, got {method_name}={method!r}")


def check_start_time(t0) -> float:
    """``t0`` as a float; ``ValueError`` unless it is a finite real number (a NaN start
    time would never reach a step's time limit)."""
    if (isinstance(t0, bool) or not isinstance(t0, (int, float, np.integer, np.floating))
            or not math.isfinite(t0)):
        raise ValueError(f"t0 must be a finite real number (start time, model time units), "
                         f"got {t0!r}")
    return float(t0)


def check_real_number(name, value, meaning) -> float:
    """``value`` as a float; ``ValueError`` naming ``name`` and what it means unless it
    is a finite real number (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number ({meaning}), got {value!r}")
    return float(value)


def check_positive_number(name, value, meaning) -> float:
    """``value`` as a float; ``ValueError`` naming ``name`` and what it means unless it
    is a finite real number > 0 (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0 ({meaning}), got {value!r}")
    return float(value)


def state_check(model):
    """The model's physical start-state check ``validate_state(x, name)`` with its
    ``ValueError`` raised as :class:`InvalidStateError`; None if it has none."""
    check = getattr(model, "validate_state", None)
    if check is None:
        return None

    def validate_state(x, name="x0"):
        try:
            check(x, name)
        except InvalidStateError:
            raise
        except ValueError as exc:
            raise InvalidStateError(str(exc)) from None

    return validate_state


def check_state(model, x0, name="x0", validate=True):
    """Validate a full-layout state: shape (``ValueError``), finiteness, then
    (``validate``) the model's physical check ``validate_state``
    (:class:`InvalidStateError`, a ``ValueError``)."""
    check_model(model)
    try:
        x = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of {len(model.state_names)} numbers "
                         f"{tuple(model.state_names)}, got {x0!r}") from None
    n = len(model.state_names)
    if x.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) = {model.state_names}, got {x.shape}")
    if not np.isfinite(x).all():
        raise InvalidStateError(f"{name} must be finite, got {x}")
    check = state_check(model) if validate else None
    if check is not None:
        check(x, name)
    return x


def prepare_run(model, hs, x0, steps, tol, phase, max_step_time, validate=True, t0=0.0):
    """Validate the arguments of a simulation (shared by both backends).

    Returns ``(tol, x0, phase_names, initial_phase, step_time_limit)``, the initial
    phase ``phase`` or, if None, the one the system starts in at ``t0``
    (:meth:`HybridSystem.start_phase`); raises ``ValueError`` naming the bad argument.
    """
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    tol = resolve_tol(tol)
    x0 = check_state(model, x0, validate=validate)
    phase_names = tuple(hs.phases)
    check_start_time(t0)
    name = hs.start_phase(t0) if phase is None else phase
    if name not in hs.phases:
        raise ValueError(f"phase must be one of {phase_names}, got {name!r}")
    limit = model.max_step_time if max_step_time is None else float(max_step_time)
    if not limit > 0:
        raise ValueError(f"max_step_time must be > 0, got {max_step_time!r}")
    return tol, x0, phase_names, name, limit


def start_refusal(model, hs, t0, x0, x_phase, name):
    """The one-sample ``"invalid"`` trajectory of a start state that fails the system's
    :attr:`~hybridgait.hybrid.HybridSystem.start_check`, or None (both backends)."""
    if hs.start_check is None:
        return None
    ok, reason = hs.start_check(t0, x_phase, name)
    if ok:
        return None
    t_arr, x_arr = np.array([t0]), np.asarray(x0, float).reshape(1, -1)
    p_arr = np.array([tuple(hs.phases).index(name)])
    signals = hs.signals(t_arr, x_arr, p_arr) if hs.signals is not None else {}
    return Trajectory(t_arr, x_arr, p_arr, tuple(hs.phases), tuple(model.state_names), (), "invalid",
                      f"{reason} (the start state, t = {t0:.6g}, phase {name!r})", 0, 0, signals, model)


def _system(model, controller, disturbances):
    if controller is None and not disturbances:
        return model.hybrid
    return model.hybrid_system(controller=controller, disturbances=tuple(disturbances))


def simulate(model, x0, *, steps=1, tol: Tolerances | None = None, method="DOP853", t0=0.0,
             phase=None, controller=None, disturbances=(), record=True, max_step=np.inf,
             max_step_time=None, backend="scipy", validate=True) -> Trajectory:
    """Simulate ``steps`` steps of a walker from the full-layout state ``x0``.

    Parameters
    ----------
    model : walker model (e.g. :class:`~hybridgait.models.CompassGait`)
    x0 : array_like
        Initial state in ``model.state_names`` order, normally just after a heel
        strike (the start of a step).
    steps : int
        Number of step-ending impacts to simulate.
    tol : Tolerances, optional
    method : str
        scipy ``OdeSolver`` name; DOP853 by default.
    t0 : float
        Initial time.
    phase : str, optional
        Phase to start in (default: the model's first phase of a step).
    controller, disturbances :
        For actuated models: a controller object and external forces (see
        :mod:`hybridgait.control`); passive models reject them.
    record : bool
        Keep every integration step (False keeps only impacts; used by step maps).
    max_step : float
        Largest integration step.
    max_step_time : float, optional
        Time limit of one step (default: the model's ``max_step_time``).
    backend : {"scipy", "fast"}
        ``"scipy"``: the reference backend.  ``"fast"``: the compiled backend
        (:mod:`hybridgait.fast`, the optional extra ``fast``; DOP853 only, no
        ``max_step``), same numbers to rounding; see ``docs/performance.md``.
    validate : bool
        Run the model's physical start-state check (``validate_state``: no foot below
        the ground in front, ...).  ``False`` keeps only the shape and finiteness
        checks, for start states that are physical on ground the model does not
        describe: :mod:`hybridgait.analysis.terrain` starts steps on a new ramp, where
        the trailing foot lies below the new ramp's extension behind the stance foot.

    Returns
    -------
    Trajectory
        With ``status`` ``"completed"``, ``"fell"``, ``"no_impact"``,
        ``"invalid"`` or ``"failed"``; a fall is a result, never an exception.
    """
    check_model(model)
    if tol is not None and not isinstance(tol, Tolerances):
        raise ValueError(f"tol must be a Tolerances, got {type(tol).__name__} {tol!r}")
    if not isinstance(record, (bool, np.bool_)):
        raise ValueError(f"record must be True or False, got {record!r}")
    if isinstance(max_step, bool) or not isinstance(max_step, (int, float, np.integer, np.floating)) \
            or not max_step > 0:
        raise ValueError(f"max_step must be a number > 0 (inf: no limit), got {max_step!r}")
    if isinstance(disturbances, (str, bytes)) or not hasattr(disturbances, "__iter__"):
        raise ValueError(f"disturbances must be a sequence of ExternalForce objects, got {disturbances!r}")
    if backend == "fast":
        from ..fast import simulate_fast

        if tol is not None and tol.guard_samples:
            raise ValueError("backend='fast' does not sample guards inside steps "
                             f"(tol.guard_samples = {tol.guard_samples}); use backend='scipy'")

        return simulate_fast(model, x0, steps=steps, tol=tol, method=method, t0=t0, phase=phase,
                             controller=controller, disturbances=disturbances, record=record,
                             max_step=max_step, max_step_time=max_step_time, validate=validate)
    if backend != "scipy":
        raise ValueError(f"backend must be 'scipy' or 'fast', got {backend!r}")
    hs = _system(model, controller, disturbances)
    tol, x0, phase_names, name, limit = prepare_run(model, hs, x0, steps, tol, phase, max_step_time,
                                                    validate, t0)

    ts, xs, ps, impacts = [], [], [], []
    start_phase = phase_names.index(name)
    t, x_phase = float(t0), hs.phases[name].from_full(x0)
    refused = start_refusal(model, hs, float(t0), x0, x_phase, name)
    if refused is not None:
        return refused
    step_start, done, nfev = t, 0, 0
    in_step = 0  # impacts since the step began that did not end it (Zeno guard)
    status, message = "completed", f"{steps} step(s) completed"
    while done < steps:
        ph = hs.phases[name]
        res = integrate_phase(ph.rhs, t, x_phase, ph.guards, step_start + limit, tol,
                              method=method, record=record, max_step=max_step)
        nfev += res.nfev
        if record:
            # After an impact the post-impact sample is already stored.
            first = 1 if impacts else 0
            idx = phase_names.index(name)
            ts.extend(res.t[first:])
            xs.extend(ph.to_full(xi) for xi in res.x[first:])
            ps.extend([idx] * (len(res.t) - first))
        if res.status == "failed":
            status, message = "failed", res.message
            break
        if res.status == "invalid":
            status = "invalid"
            message = f"{res.message} (near t = {res.t_end:.6g}, step {done}, phase {name!r})"
            break
        if res.status == "time_limit":
            status = "no_impact"
            message = (f"no impact within {limit:g} time units of step {done} "
                       f"(phase {name!r})")
            break
        g = res.guard
        if g.kind != "transition":
            status = "fell" if g.kind == "fall" else "invalid"
            message = f"{g.reason or g.name} at t = {res.t_end:.6g} (step {done}, phase {name!r})"
            break
        tr = hs.transition_for(name, g.name)
        try:
            reset = tr.reset(res.t_end, res.x_end)
        except DomainError as exc:  # e.g. a controller singular at the impact state
            status = "invalid"
            message = f"{exc} at t = {res.t_end:.6g} ({g.name}, step {done})"
            break
        target = hs.phases[tr.target]
        impacts.append(Impact(res.t_end, g.name, name, tr.target, ph.to_full(res.x_end),
                              target.to_full(reset.state), np.asarray(reset.impulse, float),
                              done, tr.ends_step, tr.footfall))
        if record:
            ts.append(res.t_end)
            xs.append(target.to_full(reset.state))
            ps.append(phase_names.index(tr.target))
        if not reset.ok:
            status = "invalid"
            message = f"{reset.reason} at t = {res.t_end:.6g} ({g.name}, step {done})"
            break
        in_step = 0 if tr.ends_step else in_step + 1
        if in_step >= tol.max_impacts:
            # Impacts accumulating (each flight shorter than the last) would never
            # reach the step's time limit: stop with the reason instead of looping.
            gap = res.t_end - (impacts[-2].t if len(impacts) > 1 else step_start)
            status = "invalid"
            message = (f"Zeno-like impacts: {in_step} impacts without ending step {done} "
                       f"(tol.max_impacts = {tol.max_impacts}); the last, {g.name} at "
                       f"t = {res.t_end:.9g}, {gap:.3g} after the previous one")
            break
        t, x_phase, name = res.t_end, np.asarray(reset.state, float), tr.target
        if tr.ends_step:
            done += 1
            step_start = t
    if not record:
        last = impacts[-1].state_plus if impacts and status == "completed" else hs.phases[name].to_full(
            res.x_end)
        ts, xs, ps = [float(t0), res.t_end], [x0, last], [start_phase, phase_names.index(name)]
    n = len(model.state_names)
    t_arr, x_arr, p_arr = np.asarray(ts, float), np.asarray(xs, float).reshape(-1, n), np.asarray(ps, int)
    signals = hs.signals(t_arr, x_arr, p_arr) if (record and hs.signals is not None) else {}
    return Trajectory(t_arr, x_arr, p_arr, phase_names, tuple(model.state_names), tuple(impacts),
                      status, message, done, nfev, signals, model)
