"""Parameters of a study: naming, checking and setting them, open and closed loop.

Continuation, sweeps and brute-force diagrams all vary named parameters of a model
(through its ``with_params``, or a ``setter`` for coupled ones such as the kneed
walker's eq. (5), :class:`~hybridgait.analysis.KneedPhysical`) and, for the 7-link
biped's closed loop, of its controller: a gait parameter of the outputs, a parameter
of the law, or one of the plant.  This module is that shared vocabulary.
"""
from __future__ import annotations

import dataclasses

__all__ = ["set_params", "check_param", "closed_loop_param", "check_changeable", "system_at"]


def set_params(model, values, setter=None):
    """``model`` with the parameters ``values`` (dict) changed, through ``setter`` if given.

    A ``setter(model, values) -> model`` handles coupled parameters (for example the
    kneed walker's eq. (5), see :class:`hybridgait.analysis.KneedPhysical`); it must be
    picklable (a module-level function or class) to run on a process pool.
    """
    if setter is None:
        return model.with_params(**{k: float(v) for k, v in values.items()})
    return setter(model, {k: float(v) for k, v in values.items()})


def check_param(model, param, setter=None):
    """Validate ``param`` as a numeric parameter of ``model`` (ValueError otherwise);
    returns its current value.  With a ``setter``, its ``base(model, name)`` (if any)
    gives the value."""
    if setter is not None:
        if not callable(setter):
            raise ValueError(f"setter must be callable as setter(model, values) -> model, got "
                             f"{type(setter).__name__} {setter!r}")
        base = getattr(setter, "base", None)
        return float(base(model, param)) if base is not None else float(getattr(model, param))
    names = [f.name for f in dataclasses.fields(model)] if dataclasses.is_dataclass(model) else []
    if param not in names:
        raise ValueError(f"param must be one of {names} (the parameters of {type(model).__name__}), "
                         f"got {param!r}")
    return float(getattr(model, param))


def closed_loop_param(model, controller, param, setter):
    """``(kind, value)`` of the closed loop's parameter ``param``: ``"gait"`` for a gait
    parameter of the controller (``OUTPUT_PARAMETERS``), ``"law"`` for a parameter of
    its law (``law_parameters()``, e.g. ``alpha`` or ``k2[5]``), ``"model"`` for a
    parameter of the plant (the controller follows it, ``with_plant``); ValueError
    otherwise."""
    allowed = getattr(controller, "OUTPUT_PARAMETERS", None)
    if allowed is None or not hasattr(controller, "with_plant"):
        raise ValueError(f"controller must be a TwistingWalkingController, got {type(controller).__name__}")
    law = controller.law_parameters()
    if param in allowed or param in law:
        if setter is not None:
            raise ValueError(f"setter applies to model parameters; {param!r} is a parameter of the "
                             "controller, changed without a setter")
        if param in allowed:
            return "gait", float(getattr(controller.outputs, param))
        return "law", controller.law_parameter(param)
    try:
        return "model", check_param(model, param, setter)
    except ValueError:
        names = [f.name for f in dataclasses.fields(model)] if dataclasses.is_dataclass(model) else []
        raise ValueError(f"with a controller, param must be one of its gait parameters {list(allowed)}, "
                         f"a parameter of its law {list(law)} or a parameter of the plant "
                         f"{names}, got {param!r}") from None


def check_changeable(model, controller, param, kind, value, setter, direction=1.0):
    """Raise ``ValueError`` if ``param`` cannot move away from ``value`` on its own (a
    parameter tied to others by the model's checks, such as the kneed walker's eq. (5)
    without a ``setter``): the system is built a relative 1e-6 away."""
    probe = value + (1.0 if direction >= 0 else -1.0) * 1e-6 * max(1.0, abs(value))
    try:
        system_at(model, controller, (param,), (kind,), (probe,), setter)
    except ValueError as exc:
        raise ValueError(f"{param} cannot be changed on its own ({exc}); pass setter= to change "
                         "the parameters it is tied to (for the kneed walker's eq. (5), "
                         "hybridgait.analysis.KneedPhysical)") from None


def system_at(model, controller, names, kinds, values, setter):
    """``(model, controller)`` with the parameters ``names`` set to ``values``: open loop
    (``controller`` None) by ``set_params``; closed loop by the ``kinds`` of
    :func:`closed_loop_param`, the plant's through ``set_params`` and
    ``controller.with_plant``, the gait's through ``with_outputs``, the law's through
    ``with_law_params``."""
    if controller is None:
        return set_params(model, dict(zip(names, values)), setter), None
    plant = {n: v for n, k, v in zip(names, kinds, values) if k == "model"}
    gait = {n: float(v) for n, k, v in zip(names, kinds, values) if k == "gait"}
    law = {n: float(v) for n, k, v in zip(names, kinds, values) if k == "law"}
    m = set_params(model, plant, setter) if plant else model
    c = controller.with_plant(m) if plant else controller
    if gait:
        c = c.with_outputs(**gait)
    if law:
        c = c.with_law_params(**law)
    return m, c
