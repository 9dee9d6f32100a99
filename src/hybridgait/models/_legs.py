"""Guards and section shared by the two-legged point-foot walkers.

State layout ``(th_st, th_sw, dth_st, dth_sw)``: leg angles from the slope normal,
counter-clockwise, each the direction from the leg's foot to the hip.  The walker
progresses towards +x (downhill), so ``th_st`` decreases during a step.
"""
from __future__ import annotations

import math

import numpy as np

from ..hybrid import Guard, HybridSystem, Phase, ResetResult, Section, Transition
from ..hybrid.impacts import plastic_impact, plastic_impact_jacobian
from .base import Walker, ground_section, landing_guard

STATE = ("th_st", "th_sw", "dth_st", "dth_sw")


def heel_strike_guard():
    """Heel strike: ``th_st + th_sw`` falls through zero with the swing foot in front.

    The swing foot's height is ``l (cos th_st - cos th_sw) = 2 l sin(s/2) sin(d/2)``
    with ``s = th_st + th_sw`` and ``d = th_sw - th_st``.  The factor in ``d``
    vanishes when the swing leg passes the stance leg at mid-stance (foot scuffing,
    unavoidable for straight legs and ignored, as in McGeer 1990 and Garcia et al.
    1998); the factor in ``s`` is the heel strike.  Using ``s`` as the guard, armed
    only with the swing foot in front (``d > 0``), makes the guard scuff-safe by
    construction, and the exact zero of ``s`` right after an impact (``d < 0``
    there) can never fire.
    """
    return Guard("heel_strike", lambda t, x: x[0] + x[1], direction=-1,
                 armed=lambda t, x: x[1] - x[0] > 0.0, reason="heel strike")


def swing_foot(gen, p):
    """``foot(x) -> (x_f, y_f)``: the generated swing-foot position (slope frame)."""
    i = 2 * gen.POINTS.index("swing_foot")
    return lambda x: gen.points([float(x[0]), float(x[1])], p)[i:i + 2]


def footfall_guard(gen, p, ground=0.0):
    """The heel-strike guard on ground ``ground`` above the slope line (along its
    normal, model length units): :func:`heel_strike_guard` at 0, else a
    :func:`~hybridgait.models.base.landing_guard` on the generated swing-foot position."""
    if ground == 0:
        return heel_strike_guard()
    return landing_guard("heel_strike", swing_foot(gen, p), ground, "heel strike on offset ground")


def fall_guards():
    """Falls: the stance leg reverses (backward fall) or passes horizontal."""
    return (
        Guard("fall_backward", lambda t, x: x[2], direction=+1, kind="fall",
              reason="fell backward (stance leg rate reversed before heel strike)"),
        Guard("fall_forward", lambda t, x: x[0] + math.pi / 2, direction=-1, kind="fall",
              reason="fell forward (stance leg past horizontal)"),
        Guard("fall_back_horizontal", lambda t, x: x[0] - math.pi / 2, direction=+1, kind="fall",
              reason="fell backward (stance leg past horizontal)"),
    )


def section(gen=None, p=None, ground=0.0):
    """Post-heel-strike states have ``th_sw = -th_st``: coordinates (th_st, dth_st, dth_sw).

    After a footfall on ground ``ground`` (the generated kinematics ``gen`` at
    parameters ``p``), ``th_sw`` puts the trailing foot ``ground`` below the stance
    foot instead (:func:`~hybridgait.models.base.ground_section`)."""
    sec = Section(("th_st", "dth_st", "dth_sw"),
                  reduce=lambda x: np.array([x[0], x[2], x[3]]),
                  lift=lambda z: np.array([z[0], -z[0], z[1], z[2]]))
    return ground_section(sec, swing_foot(gen, p), (1,), ground) if ground else sec


def validate_state(model, x, name="x0"):
    """Reject start states that are not physical for a two-legged point-foot walker.

    The hip must be above the slope (``|th_st| < pi/2``) and the swing foot must not
    start below the ground clearly in front of the stance foot (more than a tenth of
    a leg length ahead: it would already have struck).  Mid-stance scuffing (the
    foot below the ground beside the stance foot) is allowed, as in the dynamics.
    """
    th_st, th_sw = float(x[0]), float(x[1])
    if not abs(th_st) < math.pi / 2:
        raise ValueError(f"{name}: the stance angle th_st must be in (-pi/2, pi/2) rad "
                         f"(hip above the slope), got {th_st!r}")
    height = math.cos(th_st) - math.cos(th_sw)  # per unit leg length
    ahead = math.sin(th_sw) - math.sin(th_st)
    if ahead > 0.1 and height < -1e-9:
        raise ValueError(f"{name}: the swing foot starts below the ground in front of the stance "
                         f"foot (height {height:.3g} leg lengths); start a step just after heel "
                         "strike, e.g. th_sw = -th_st")


def relabel(x):
    """Swap stance and swing legs; applying it twice is the identity."""
    return np.array([x[1], x[0], x[3], x[2]])


def plastic_heel_strike(gen, p, x_minus) -> ResetResult:
    """Plastic impact of the swing foot, then relabelling of the legs, for a generated
    module ``gen`` with ``impact_heel`` (floating-base mass matrix and swing-foot
    Jacobian, the compass-gait layout) at parameters ``p``.

    The floating-base impact equations are solved with the old stance foot free; the
    trailing foot must then leave the ground (positive normal velocity) and the
    impulse must push (positive normal component).
    """
    q = [float(x_minus[0]), float(x_minus[1])]
    out = gen.impact_heel(q, p)
    Me = np.array(out[:16]).reshape(4, 4)
    J = np.array(out[16:]).reshape(2, 4)
    dq = np.array([x_minus[2], x_minus[3], 0.0, 0.0])
    dq_plus, impulse = plastic_impact(Me, J, dq)
    post = relabel(np.array([q[0], q[1], dq_plus[0], dq_plus[1]]))
    ok, reason = True, ""
    if impulse[1] <= 0:
        ok, reason = False, "heel-strike impulse would pull the foot into the ground"
    elif dq_plus[3] < 0:
        ok, reason = False, "trailing foot does not leave the ground after heel strike"
    return ResetResult(post, impulse, ok, reason)


def plastic_heel_strike_jacobian(gen, p, x_minus) -> np.ndarray:
    """``d x+ / d x-`` (4 x 4) of :func:`plastic_heel_strike`, from the generated
    derivatives of the impact matrices (``impact_heel_dq``; the KKT solve differentiated)."""
    q = [float(x_minus[0]), float(x_minus[1])]
    out = gen.impact_heel(q, p)
    Me = np.array(out[:16]).reshape(4, 4)
    J = np.array(out[16:]).reshape(2, 4)
    D = np.array(gen.impact_heel_dq(q, p)).reshape(24, 2)
    dMe = D[:16].T.reshape(2, 4, 4)
    dJ = D[16:].T.reshape(2, 2, 4)
    dq = np.array([x_minus[2], x_minus[3], 0.0, 0.0])
    d_q, d_dq = plastic_impact_jacobian(Me, J, dMe, dJ, dq, nv=2)
    pre = np.zeros((4, 4))  # (q, dq+) before relabelling, w.r.t. (q-, dq-)
    pre[0, 0] = pre[1, 1] = 1.0
    pre[2:, :2] = d_q[:2]
    pre[2:, 2:] = d_dq[:2]
    return pre[[1, 0, 3, 2]]


class PointFootWalker(Walker):
    """Shared behaviour of the straight-legged point-foot walkers.

    Subclasses set ``_gen`` (their generated module) and define ``p``,
    ``heel_strike(x)`` and ``heel_strike_jacobian(x)``.
    """

    _gen = None
    slope_powered = True
    offset_ground = True
    state_names = STATE
    slope_angles = ("th_st", "th_sw")
    #: Segments drawn by stick-figure plots and animations (pairs of point names).
    links = (("stance_foot", "hip"), ("hip", "swing_foot"))

    def step_length(self, x_minus) -> float:
        """Distance along the slope between the feet at a heel strike (model length
        units): the swing foot's position from the generated ``points``."""
        c = self._gen.points(list(map(float, x_minus[:2])), self.p)
        return c[2 * self._gen.POINTS.index("swing_foot")]

    def energy_terms(self, x, phase=None) -> tuple:
        """``(T, V)`` of a state (model units; ``V = 0`` on the slope through the
        stance foot).  The one swing phase: ``phase`` is not used."""
        T, V = self._gen.energy(list(map(float, x)), self.p)
        return float(T), float(V)

    def points(self, x) -> dict:
        """Positions (slope frame, stance foot at the origin) of the named points."""
        c = self._gen.points(list(map(float, x[:2])), self.p)
        return {name: np.array(c[2 * i: 2 * i + 2]) for i, name in enumerate(self._gen.POINTS)}

    def validate_state(self, x, name="x0"):
        """Raise ``ValueError`` for a start state below the ground (:func:`validate_state`)."""
        validate_state(self, x, name)

    def _build_hybrid(self, ground=0.0):
        gen, p = self._gen, self.p
        rhs = lambda t, x: gen.rhs(t, x.tolist(), p)  # noqa: E731
        jac = lambda t, x: gen.rhs_jacobian(t, x.tolist(), p)  # noqa: E731
        swing = Phase("swing", STATE, rhs, guards=(footfall_guard(gen, p, ground),) + fall_guards(),
                      jacobian=jac)
        heel = Transition("swing", "heel_strike", "swing", lambda t, x: self.heel_strike(x),
                          ends_step=True, reset_jacobian=lambda t, x: self.heel_strike_jacobian(x))
        return HybridSystem(STATE, {"swing": swing}, (heel,), "swing", section(gen, p, ground))
