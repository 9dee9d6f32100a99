"""The walking controller of Machado, Becerra & Moreno: outputs (eq. 16), input-output
linearization (eq. 17-18) and an auxiliary law, by default their eq. (20)."""
from __future__ import annotations

import copy
import dataclasses
import re
from typing import Callable, NamedTuple

import numpy as np

from ..models._generated import biped7 as _gen
from ..models.biped7 import Biped7, relabel
from .laws import FiniteTimeLaw
from .outputs import (SINGULAR_DETERMINANT, SingularDecouplingError, WalkingOutputs, reduced_determinant,
                      reduced_solve)

__all__ = ["TwistingWalkingController", "PAPER_GAINS", "linearizing_torques", "ScalarClosedLoop"]

#: k1 = k2 = diag(2.5, 2.5, 2.5, 6.25, 2.5, 25) of section 4.
PAPER_GAINS = (2.5, 2.5, 2.5, 6.25, 2.5, 25.0)


def _singular(det, q0, q3, q4):
    return SingularDecouplingError(
        f"decoupling matrix J_h B^-1 is singular: det J_h = {det:.3g} "
        f"(8 l1 l4 l5 cos q1 sin(q4 - q5); q1 = {q0:.4f}, q4 - q5 = {q3 - q4:.4f} rad)")


def _reduced_commanded(J0, J1, J2, r, limit, q):
    """``ddq`` with ``J_h ddq = r`` for ``J_h`` with first rows ``J0, J1, J2`` and the unit
    rows ``e2, e3, e6`` (:func:`~hybridgait.control.outputs.reduced_solve`); raises
    :class:`SingularDecouplingError` where ``|det J_h| <= limit``."""
    det = reduced_determinant(J0, J1, J2)
    if not abs(det) > limit:
        raise _singular(det, q[0], q[3], q[4])
    return reduced_solve(J0, J1, J2, r, det)


_UNIT_ROWS = [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]


def linearizing_torques(model, outputs, x, v, evaluated=None):
    """Joint torques that give ``ddy = v`` on ``model`` (eq. 18).

    ``u = (L_g L_f h)^{-1} (v - L_f^2 h)`` with ``L_g L_f h = J_h B^{-1}`` and
    ``L_f^2 h = J_h B^{-1} (-C dq - G) + dJ_h/dt dq`` simplifies, without inverting
    ``B``, to ``u = B J_h^{-1} (v - dJ_h/dt dq) + C dq + G``; then ``tau = A^{-1} u``.
    With the unit rows ``e2, e3, e6`` of eq. (16) in ``J_h``, ``J_h ddq = r`` is a 3 x 3
    system in ``(ddq1, ddq4, ddq5)`` and ``det J_h`` its determinant
    (:func:`~hybridgait.control.outputs.reduced_solve`); any other ``J_h`` is solved by
    LAPACK.

    ``evaluated`` may pass ``outputs.evaluate(model, q, dq)`` already computed.
    Returns ``(tau, y, dy)``.  Raises :class:`SingularDecouplingError` where ``J_h`` is
    singular.
    """
    q, dq = x[:6], x[6:12]
    y, dy, Jh, bias = outputs.evaluate(model, q, dq) if evaluated is None else evaluated
    scale = 8.0 * model.l1 * model.l4 * model.l5
    Jl = Jh.tolist() if isinstance(Jh, np.ndarray) and Jh.shape == (6, 6) else None
    if Jl is not None and Jl[3:] == _UNIT_ROWS:
        ddq = np.array(_reduced_commanded(Jl[0], Jl[1], Jl[2], (np.asarray(v, float) - bias).tolist(),
                                          SINGULAR_DETERMINANT * scale, q))
    else:
        det = np.linalg.det(Jh)
        if not abs(det) > SINGULAR_DETERMINANT * scale:
            raise _singular(det, q[0], q[3], q[4])
        ddq = np.linalg.solve(Jh, np.asarray(v, float) - bias)
    u = model.mass_matrix(q) @ ddq + model.bias(q, dq)
    return model.joint_torques(u), y, dy


class ScalarClosedLoop(NamedTuple):
    """The closed loop in Python floats (:meth:`TwistingWalkingController.scalar_closed_loop`).

    ``commanded(x)``: the accelerations the linearization commands on the controller
    model, ``ddq_c = J_h^{-1} (v - dJ_h/dt dq)`` (list; raises
    :class:`SingularDecouplingError` like :func:`linearizing_torques`);
    ``torques(x, ddq_c)``: the joint torques of eq. (18), ``A^{-1} (B ddq_c + C dq + G)``
    (tuple); ``accelerations(x, tau)``: the plant's response (eq. 3).  ``exact``: the
    plant has the controller model's parameters, so ``accelerations(x, torques(x,
    ddq_c))`` is ``ddq_c`` up to rounding (``B ddq_c + C dq + G = A tau``) and the
    plant's accelerations may be taken as ``ddq_c`` (``docs/biped7.md``).
    """

    commanded: Callable
    torques: Callable
    accelerations: Callable
    exact: bool


def _is_pair(gains) -> bool:
    """Whether ``gains`` is a pair ``(k1, k2)`` (of scalars or per-output gains, mixed)."""
    if isinstance(gains, (str, bytes, dict)) or (isinstance(gains, np.ndarray) and gains.ndim == 0):
        return False
    try:
        return len(gains) == 2
    except TypeError:  # no length: a number
        return False


class TwistingWalkingController:
    """Feedback linearization of the walking outputs closed by a finite-time law.

    Parameters
    ----------
    model : Biped7
        The plant (used for the rest pose and as the default controller model).
    step_length : float
        ``s``, m (0.15, section 4).
    hip_ratio : float
        ``mu`` (0.7, section 4).
    foot_height : float
        ``d``, m, apex of the swing ankle's parabola (not given in the paper; 0.03:
        see ``docs/biped7.md``).
    target_offset : float
        ``delta``, m beyond the parabola's root at ``s`` (0.005, so the touchdown is
        transversal; 0 is the paper's setting).
    gains : (k1, k2), optional
        Gains of eq. (20), each a scalar or six values; default ``PAPER_GAINS`` for both.
    alpha : float
        Exponent of eq. (20) (0.7, section 4).
    smoothing : float
        Width of the smoothing layer of the law (see :mod:`hybridgait.control.laws`).
    law : object, optional
        Any auxiliary law ``v = law(y, dy, w)`` (replaces ``gains``/``alpha``/``smoothing``).
    controller_model : Biped7, optional
        The model the linearization is computed from (default ``model``): a model with
        perturbed parameters reproduces the paper's "about 1 % error in B".

    Examples
    --------
    >>> import hybridgait as hg
    >>> from hybridgait.control import TwistingWalkingController
    >>> robot = hg.models.Biped7()
    >>> ctrl = TwistingWalkingController(robot)
    >>> traj = hg.simulate(robot, ctrl.start_state(), steps=2, controller=ctrl,
    ...                    tol=hg.Tolerances(rtol=1e-8, atol=1e-10))   # doctest: +SKIP
    """

    def __init__(self, model, *, step_length=0.15, hip_ratio=0.7, foot_height=0.03,
                 target_offset=0.005, gains=None, alpha=0.7, smoothing=1e-6, law=None,
                 controller_model=None):
        if not isinstance(model, Biped7):
            raise ValueError(f"model must be a Biped7, got {type(model).__name__}")
        if controller_model is not None and not isinstance(controller_model, Biped7):
            raise ValueError(f"controller_model must be a Biped7, got {type(controller_model).__name__}")
        self.model = model
        self.controller_model = model if controller_model is None else controller_model
        self.outputs = WalkingOutputs(step_length, hip_ratio, foot_height, target_offset)
        if law is None:
            if gains is not None and not _is_pair(gains):
                raise ValueError("gains must be a pair (k1, k2) of eq. (20), each a scalar or 6 values "
                                 f"(one per output), got {gains!r}")
            k1, k2 = (PAPER_GAINS, PAPER_GAINS) if gains is None else gains
            for name, k in (("k1", k1), ("k2", k2)):
                if np.ndim(k) > 1 or np.size(k) not in (1, 6):
                    raise ValueError(f"gains {name} must be a scalar or 6 values (one per output), got {k!r}")
            law = FiniteTimeLaw(k1, k2, alpha, smoothing)
        elif gains is not None:
            raise ValueError("pass either gains (for the default law) or law, not both")
        if not callable(law):
            raise ValueError(f"law must be callable as law(y, dy, w), got {law!r}")
        if dataclasses.is_dataclass(law):  # one gain per output: the six outputs of WalkingOutputs
            for f in dataclasses.fields(law):
                value = getattr(law, f.name)
                if isinstance(value, np.ndarray) and value.ndim == 1 and value.size not in (1, 6):
                    raise ValueError(f"law {type(law).__name__}.{f.name} must be a scalar or 6 values "
                                     f"(one per output), got {value.size}: {value!r}")
        self.law = law
        #: The factor the law's gains (``law.gain_fields``) carry relative to the law this
        #: controller was built with (:meth:`with_law_params`, ``gain_scale=``).
        self.gain_scale = 1.0
        self._derive()

    #: Attributes fixed at construction: the closed loop (:meth:`scalar_closed_loop`,
    #: ``n_states``) is derived from them, so assigning one would leave it stale.  The
    #: ``with_*`` methods return changed copies.
    READ_ONLY = ("model", "controller_model", "outputs", "law", "gain_scale", "n_states")

    def __setattr__(self, name, value):
        if name in self.READ_ONLY and name in self.__dict__:
            raise AttributeError(
                f"TwistingWalkingController.{name} is read-only (the closed loop is derived "
                "from it); use with_outputs, with_law_params or with_plant for a changed copy")
        object.__setattr__(self, name, value)

    def _derive(self):
        """The attributes that follow from model, controller model, outputs and law."""
        law = self.law
        self.__dict__["n_states"] = int(law.n_states(6)) if hasattr(law, "n_states") else 0
        self._scalar_loop = self.scalar_closed_loop()

    def _copy_with(self, **attrs) -> "TwistingWalkingController":
        """A shallow copy with ``attrs`` replaced and the derived attributes recomputed."""
        new = copy.copy(self)
        new.__dict__.update(attrs)
        new._derive()
        return new

    #: The gait parameters :meth:`with_outputs` can change (fields of :class:`WalkingOutputs`).
    OUTPUT_PARAMETERS = ("step_length", "hip_ratio", "foot_height", "target_offset")

    def with_outputs(self, **changes) -> "TwistingWalkingController":
        """A copy of this controller with gait parameters of its outputs changed
        (``step_length``, ``hip_ratio``, ``foot_height``, ``target_offset``; SI units as
        in the constructor).  Plant, controller model and law are shared.  Used by
        :func:`hybridgait.analysis.continue_cycles` to follow a gait in them."""
        bad = sorted(set(changes) - set(self.OUTPUT_PARAMETERS))
        if bad:
            raise ValueError(f"with_outputs: {bad[0]!r} is not a gait parameter; allowed: "
                             f"{', '.join(self.OUTPUT_PARAMETERS)}")
        return self._copy_with(outputs=dataclasses.replace(self.outputs,
                                                           **{k: float(v) for k, v in changes.items()}))

    def law_parameters(self) -> tuple:
        """Names of the law's parameters that :meth:`with_law_params` can change.

        Each field of a dataclass law holding one number (``alpha`` and ``smoothing`` of
        :class:`FiniteTimeLaw`, or a gain given as one value for every output), and each
        component ``"name[i]"`` of a gain given per output, ``i`` the output's index from
        0 (``"k2[5]"``: the gain on ``y6 = q6``, the swing foot's angle, with the paper's
        gains; the outputs are listed in :mod:`hybridgait.control.outputs`).  And
        ``"gain_scale"`` for the library's laws: a factor on all their gains
        (``law.gain_fields``: ``k1`` and ``k2`` of eq. 20), 1 for the law the controller
        was built with.
        """
        law = self.law
        if not dataclasses.is_dataclass(law):
            return ()
        names = []
        for f in dataclasses.fields(law):
            if not f.init:  # derived, not a parameter (PDLaw.smoothing)
                continue
            value = getattr(law, f.name)
            if np.ndim(value) == 0:
                names.append(f.name)
            elif np.ndim(value) == 1:
                names.extend(f"{f.name}[{i}]" for i in range(np.size(value)))
        if getattr(law, "gain_fields", ()):
            names.append("gain_scale")
        return tuple(names)

    def law_parameter(self, name) -> float:
        """The value of one of :meth:`law_parameters` (``"alpha"``, ``"k2[5]"``...)."""
        self._check_law_names((name,))
        if name == "gain_scale":
            return float(self.gain_scale)
        field, index = _law_field(name)
        value = getattr(self.law, field)
        return float(value if index is None else value[index])

    def _check_law_names(self, names):
        allowed = self.law_parameters()
        bad = sorted(set(names) - set(allowed))
        if bad:
            hint = ""
            if f"{bad[0]}[0]" in allowed:
                hint = f" ({bad[0]} is given per output: change its components {bad[0]}[i])"
            raise ValueError(f"{bad[0]!r} is not a parameter of the law {type(self.law).__name__}"
                             f"{hint}; allowed: {', '.join(allowed) or 'none'}")

    def with_law_params(self, **changes) -> "TwistingWalkingController":
        """A copy with parameters of the law changed (:meth:`law_parameters`), the law
        rebuilt by ``dataclasses.replace`` (so its checks run).  A component of a
        per-output gain is passed by its name, ``with_law_params(**{"k2[5]": 30.0})``;
        the other components keep their values.  Plant, controller model and outputs are
        shared.  Used by :func:`hybridgait.analysis.continue_cycles` and
        :func:`hybridgait.analysis.sweep` to follow a gait in, e.g., the exponent
        ``alpha`` of eq. (20) or one output's gain.

        ``gain_scale=c`` multiplies every gain (``law.gain_fields``) of the law this
        controller was built with by ``c`` (``c > 0``; the new controller's
        ``gain_scale`` is ``c``): ``ctrl.with_law_params(gain_scale=2)`` doubles ``k1``
        and ``k2`` of eq. (20), the scan of ``docs/biped7.md``.  It cannot be combined
        with changes of the gains themselves in one call."""
        try:
            self._check_law_names(changes)
        except ValueError as e:
            raise ValueError(f"with_law_params: {e}") from None
        fields, scale = {}, self.gain_scale
        if "gain_scale" in changes:
            changes = dict(changes)
            scale = changes.pop("gain_scale")
            if not (isinstance(scale, (int, float, np.integer, np.floating)) and not isinstance(scale, bool)
                    and np.isfinite(scale) and scale > 0):
                raise ValueError(f"with_law_params: gain_scale must be a finite number > 0, got {scale!r}")
            scale = float(scale)
            gains = set(self.law.gain_fields)
            mixed = sorted(n for n in changes if _law_field(n)[0] in gains)
            if mixed:
                raise ValueError(f"with_law_params: gain_scale and the gains themselves ({mixed[0]!r}) "
                                 "cannot change in one call")
            fields = {f: np.asarray(getattr(self.law, f), float) * (scale / self.gain_scale)
                      for f in self.law.gain_fields}
        for name, v in changes.items():
            field, index = _law_field(name)
            if index is None:
                fields[field] = float(v)
            else:
                if field not in fields:
                    fields[field] = np.array(getattr(self.law, field), float)
                fields[field][index] = float(v)
        return self._copy_with(law=dataclasses.replace(self.law, **fields), gain_scale=scale)

    def with_plant(self, plant, *, controller_model=None) -> "TwistingWalkingController":
        """A copy of this controller closing the loop of another plant (a ``Biped7``).

        ``controller_model``: the model the linearization is computed on.  By default it
        *follows the plant* when this controller's model is its own plant (built without
        ``controller_model``, or with the plant itself: the exact-model controller stays
        exact), and is *kept* otherwise (a deliberate model error stays the same model).
        Outputs and law are shared.  Used by :func:`hybridgait.analysis.continue_cycles`
        to follow the closed loop's gait in a parameter of the plant.
        """
        if not isinstance(plant, Biped7):
            raise ValueError(f"plant must be a Biped7, got {type(plant).__name__}")
        if controller_model is None:
            controller_model = plant if self.controller_model is self.model else self.controller_model
        elif not isinstance(controller_model, Biped7):
            raise ValueError(f"controller_model must be a Biped7, got {type(controller_model).__name__}")
        return self._copy_with(model=plant, controller_model=controller_model)

    def scalar_closed_loop(self, plant=None):
        """The closed loop in Python floats for scalar right-hand sides, or None.

        Returns a :class:`ScalarClosedLoop` for lists of 12 floats: the same formulas as
        :meth:`torques` and ``Biped7.accelerations`` (generated ``walking_kinematics``
        and ``inverse_dynamics``, the 3 x 3 solve of :func:`linearizing_torques`, the
        law component by component), equal to rounding.  ``plant``: the plant (default
        ``model``).  None (use :meth:`torques`) for laws other than
        :class:`FiniteTimeLaw`.
        """
        law = self.law
        if type(law) is not FiniteTimeLaw or type(self.outputs) is not WalkingOutputs:
            return None
        vlaw = law.componentwise(6)
        if vlaw is None:
            return None
        plant = self.model if plant is None else plant
        cm, outputs = self.controller_model, self.outputs
        pc, pp = cm.p, plant.p
        limit = SINGULAR_DETERMINANT * 8.0 * cm.l1 * cm.l4 * cm.l5
        evaluate, inverse, forward = outputs.evaluate_floats, _gen.inverse_dynamics, _gen.forward_dynamics

        def commanded(x):
            q, dq = x[:6], x[6:12]
            y, dy, J0, J1, J2, b = evaluate(cm, q, dq)
            v = vlaw(y, dy)
            return _reduced_commanded(J0, J1, J2, [v[0] - b[0], v[1] - b[1], v[2] - b[2], v[3], v[4], v[5]],
                                      limit, q)

        def torques(x, ddq_c):
            u = inverse(x, ddq_c, pc)
            t5 = u[5]
            t4 = t5 + u[4]
            t3 = t4 + u[3]
            t2 = t3 + u[2]
            t1 = t2 + u[1]
            return (t1 + u[0], t1, t2, t3, t4, t5)

        def accelerations(x, tau):
            return forward(x, [tau[0] - tau[1], tau[1] - tau[2], tau[2] - tau[3], tau[3] - tau[4],
                               tau[4] - tau[5], tau[5]], pp)

        return ScalarClosedLoop(commanded, torques, accelerations, pc == pp)

    def __getstate__(self):
        # The float closed loop is made of closures: rebuilt, not pickled.
        state = dict(self.__dict__)
        state.pop("_scalar_loop", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._scalar_loop = self.scalar_closed_loop()

    def __repr__(self):
        o = self.outputs
        return (f"TwistingWalkingController(step_length={o.step_length}, hip_ratio={o.hip_ratio}, "
                f"foot_height={o.foot_height}, target_offset={o.target_offset}, law={self.law!r})")

    # -- the closed loop ------------------------------------------------------------
    def torques(self, t, x, w=()):
        """Joint torques (N m, ``Biped7.torque_names`` order) at state ``x``."""
        fast = self._scalar_loop
        if fast is not None:
            xl = list(map(float, x[:12]))
            return np.array(fast.torques(xl, fast.commanded(xl)))
        cm = self.controller_model
        ev = self.outputs.evaluate(cm, x[:6], x[6:12])
        v = self.law(ev[0], ev[1], w)
        tau, _, _ = linearizing_torques(cm, self.outputs, x, v, ev)
        return tau

    def state_rate(self, t, x, w):
        """Rates of the law's internal states (empty for stateless laws)."""
        y, dy, _, _ = self.outputs.evaluate(self.controller_model, x[:6], x[6:12])
        return self.law.state_rate(y, dy, w)

    def linearized_law(self, x, w=()):
        """The closed loop with the auxiliary law replaced by its tangent at ``x``.

        Returns ``f(x', w') -> (tau, dw/dt)``: the joint torques (eq. 18) and law-state
        rates at ``(x', w')`` computed with ``v`` linearized at ``(y(x), dy(x), w)``, or
        None when the law gives no derivatives (a plain callable, or ``smoothing=0``
        where the exact law is not differentiable at 0).  The linearization and the
        plant are smooth, so a central difference of ``f`` is accurate; the law's own
        slope (steep inside its smoothing layer, narrower than any difference step)
        enters exactly.  The closed-loop vector field's Jacobian at ``x`` is therefore
        that difference: :meth:`hybridgait.models.Biped7.hybrid_system` uses it for the
        variational equations of the Poincare analysis.
        """
        deriv = getattr(self.law, "derivatives", None)
        if deriv is None:
            return None
        cm, outputs = self.controller_model, self.outputs
        x = np.asarray(x, float)
        w0 = np.asarray(w, float)
        y0, dy0, _, _ = outputs.evaluate(cm, x[:6], x[6:12])
        D = deriv(y0, dy0, w0)
        if not all(np.all(np.isfinite(a)) for a in (D.v_y, D.v_dy, D.v_w, D.r_y, D.r_dy, D.r_w)):
            return None
        lin = D.linearized(self.law, y0, dy0, w0)

        def f(x2, w2=()):
            ev = outputs.evaluate(cm, x2[:6], x2[6:12])
            v, r = lin(ev[0], ev[1], np.asarray(w2, float))
            tau, _, _ = linearizing_torques(cm, outputs, x2, v, ev)
            return tau, r

        return f

    def decoupling_determinant(self, x) -> float:
        """``det J_h`` on the controller model (guard: a sign change is a singularity)."""
        return WalkingOutputs.determinant(self.controller_model, x[:6])

    def output_signals(self, x) -> dict:
        """``outputs`` (N, 6) and ``output_rates`` (N, 6) along recorded states."""
        ys, dys = [], []
        for xk in np.asarray(x, float):
            y, dy, _, _ = self.outputs.evaluate(self.controller_model, xk[:6], xk[6:12])
            ys.append(y)
            dys.append(dy)
        return {"outputs": np.array(ys).reshape(-1, 6), "output_rates": np.array(dys).reshape(-1, 6)}

    def start_state(self) -> np.ndarray:
        """The double-support rest pose the walk starts from (zero rates).

        The pose the outputs converge to with ``target_offset = 0`` (``y = 0``: swing
        ankle on the ground ``s`` ahead, hip ``mu s`` ahead, support thigh and torso
        vertical, swing foot flat), relabelled as after a touchdown: the foot behind
        becomes the swing foot, ``s`` behind the support ankle.
        """
        o = self.outputs
        q = self.model.double_support_pose(o.step_length, o.hip_ratio)
        return relabel(np.concatenate([q, np.zeros(6)]))


def _law_field(name):
    """``("k2", 5)`` for ``"k2[5]"``, ``("alpha", None)`` for ``"alpha"``."""
    m = re.fullmatch(r"(\w+)\[(\d+)\]", name)
    return (name, None) if m is None else (m.group(1), int(m.group(2)))
