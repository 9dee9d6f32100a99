"""The actuated planar 7-link biped with feet of Machado, Becerra and Moreno.

Juan E. Machado, Hector M. Becerra, Monica Moreno, "Control de un robot bipedo de 7
vinculos usando un algoritmo twisting" (CIMAT).  The model of their section 2: a fully
actuated single-support phase (support foot flat and at rest, eq. 2-3), the plastic
impact of the swing foot (section 2.2, eq. 8-9), the hybrid model of eq. (10) and the
centre-of-pressure condition of section 2.4 (eq. 13-15).  The feedback that makes it
walk lives in :mod:`hybridgait.control`; see ``docs/biped7.md``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..hybrid import ResetResult, Section
from ._generated import biped7 as gen
from .base import Walker, check_positive

__all__ = ["Biped7", "ACTUATION", "relabel", "RELABEL"]

STATE = gen.STATE
POINTS = gen.POINTS
_PIDX = {name: i for i, name in enumerate(POINTS)}

#: Joint torques ``tau = (ankle, knee, hip) of the support leg, then (hip, knee, ankle)
#: of the swing leg``, each acting on the link farther from the support foot (and its
#: reaction on the nearer one).  A joint torque does work on the relative rate of the
#: links it joins, so the generalized forces on the absolute angles are ``u = A tau``
#: with ``u_i = tau_i - tau_{i+1}``: A is unit upper bidiagonal, det A = 1, always
#: invertible (the paper's A of eq. 2, fully actuated while the support foot is flat).
ACTUATION = np.eye(6) - np.eye(6, k=1)
TORQUES = ("ankle_support", "knee_support", "hip_support", "hip_swing", "knee_swing", "ankle_swing")

#: Relabelling of the legs at impact on ``(q1, ..., q5)`` (the R of eq. 9): new
#: support shank/thigh = old swing shank/thigh, torso unchanged.  ``RELABEL @ RELABEL = I``.
RELABEL = np.fliplr(np.eye(5))

#: Penetration (m) of a swing heel or toe below the ground that is reported as a
#: scuff, and the tilt of the swing foot allowed at touchdown (the foot must land
#: flat; a tilt of ``l6 sin q6`` above this is reported).
FOOT_PENETRATION = 1e-3

#: Law states kept for the recorded samples of one closed-loop system (see
#: ``models._biped7_loop.ClosedLoop.embed``); cleared when full.
_LAW_STATE_CACHE = 1_000_000


def relabel(x):
    """Swap the legs of a 12-state at impact: ``(q1..q5) -> R (q1..q5)``, foot angle and
    rate from the old support foot (``q0``, ``dq0``).  Applied to ``(q, dq)`` with the
    foot entries given it is an involution on the leg coordinates."""
    x = np.asarray(x, float)
    q, dq = x[:6], x[6:]
    return np.concatenate([RELABEL @ q[:5], [0.0], RELABEL @ dq[:5], [0.0]])


@dataclass(frozen=True)
class Biped7(Walker):
    """Planar biped: two feet, two shanks, two thighs and a torso; level ground.

    Parameters (SI units; defaults: section 4 of Machado, Becerra & Moreno)
    ----------
    l0..l6 : float
        Half-lengths, m: support foot, support shank, support thigh, torso, swing
        thigh, swing shank, swing foot (0.15, 0.25, 0.25, 0.4, 0.25, 0.25, 0.15).
    m0..m6 : float
        Masses, kg, same order (1, 10, 10, 20, 10, 10, 1).  Inertias are those of
        homogeneous bars about their middle, ``m (2 l)^2 / 12``; feet have their
        centre of mass at the ankle, in the middle of the sole.
    torso_com : float
        Distance of the torso's centre of mass from the hip, m.  Default 0.4 = l3,
        the middle of the homogeneous bar whose central inertia the paper uses; the
        appendix prints ``2 l3`` (0.8, the top of the torso), which contradicts the
        homogeneous-bar assumption of section 2 (``docs/biped7.md``).
    g : float
        Gravity, m/s^2 (9.81).
    impact : {"pinned", "floating"}
        ``"pinned"`` (the paper's eq. 8): the old support foot is held through the
        impact; the impulse it needs is reported.  ``"floating"``: the old support
        foot is free and must lift off.
    check_contact : bool
        End a simulation with status ``"invalid"`` when the vertical ground reaction
        turns negative, the centre of pressure leaves ``[-l0, l0]`` or (if
        ``friction`` is finite) the reaction leaves the friction cone.  With False the
        walk continues and the violations are only in ``Trajectory.signals``.
    friction : float
        Coefficient of friction of the support foot; ``inf`` (default) is the paper's
        "coefficients large enough".

    State ``(q1, ..., q6, dq1, ..., dq6)``: ``q1..q5`` absolute angles (rad) of the
    support shank, support thigh, torso, swing thigh and swing shank from the
    vertical, counter-clockwise, each the direction from the link's lower joint to its
    upper one; ``q6`` the swing foot from the horizontal.  The support ankle is the
    origin.  Impulses of an impact: ``(Fx, Fy, tau)`` on the new support foot at its
    ankle, then ``(Fx, Fy, tau)`` on the old support foot (zero for ``"floating"``),
    N s and N m s.
    """

    l0: float = 0.15  # m, support foot half-length; Machado et al. section 4
    l1: float = 0.25  # m, shank half-length; section 4
    l2: float = 0.25  # m, thigh half-length; section 4
    l3: float = 0.4  # m, torso half-length; section 4
    l4: float = 0.25  # m, thigh half-length; section 4
    l5: float = 0.25  # m, shank half-length; section 4
    l6: float = 0.15  # m, swing foot half-length; section 4
    m0: float = 1.0  # kg, foot; section 4
    m1: float = 10.0  # kg, shank; section 4
    m2: float = 10.0  # kg, thigh; section 4
    m3: float = 20.0  # kg, torso; section 4
    m4: float = 10.0  # kg, thigh; section 4
    m5: float = 10.0  # kg, shank; section 4
    m6: float = 1.0  # kg, foot; section 4
    torso_com: float = 0.4  # m from the hip: l3, the bar's middle (the paper prints 2 l3)
    g: float = 9.81  # m/s^2
    impact: str = "pinned"
    check_contact: bool = True
    friction: float = math.inf

    state_names = STATE
    length_fields = ("l0", "l1", "l2", "l3", "l4", "l5", "l6", "torso_com")
    point_names = POINTS
    torque_names = TORQUES
    #: Segments drawn by stick figures: feet, legs and torso.
    links = (("support_heel", "support_toe"), ("support_ankle", "support_knee"),
             ("support_knee", "hip"), ("hip", "torso_top"), ("hip", "swing_knee"),
             ("swing_knee", "swing_ankle"), ("swing_heel", "swing_toe"))

    def __post_init__(self):
        for k in range(7):
            check_positive(f"l{k}", getattr(self, f"l{k}"), "m")
            check_positive(f"m{k}", getattr(self, f"m{k}"), "kg")
        check_positive("torso_com", self.torso_com, "m")
        check_positive("g", self.g, "m/s^2")
        if self.impact not in ("pinned", "floating"):
            raise ValueError(f"impact must be 'pinned' or 'floating', got {self.impact!r}")
        if not isinstance(self.check_contact, bool):
            raise ValueError(f"check_contact must be True or False, got {self.check_contact!r}")
        if not (isinstance(self.friction, (int, float)) and self.friction > 0):
            raise ValueError(f"friction must be > 0 (inf: no friction limit), got {self.friction!r}")

    @cached_property
    def p(self) -> tuple:
        """Parameters in the generated module's order (computed once per model)."""
        return tuple(float(getattr(self, name)) for name in gen.PARAMETERS)

    @property
    def total_mass(self) -> float:
        """All seven links, kg (the support foot's weight is carried by the ground too)."""
        return float(sum(getattr(self, f"m{k}") for k in range(7)))

    @property
    def max_step_time(self) -> float:
        return 5.0

    # -- dynamics ------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """``B(q)`` of eq. (2), (6, 6), kg m^2."""
        return np.array(gen.mass_matrix(list(map(float, q[:6])), self.p)).reshape(6, 6)

    def bias(self, q, dq) -> np.ndarray:
        """``C(q, dq) dq + G(q)`` of eq. (2), (6,), N m."""
        return np.array(gen.bias(list(map(float, q[:6])), list(map(float, dq[:6])), self.p))

    def accelerations(self, x, u) -> np.ndarray:
        """``ddq = B^{-1} (u - C dq - G)`` (eq. 3) for generalized forces ``u``, rad/s^2."""
        return np.array(gen.forward_dynamics(list(map(float, x)), list(map(float, u)), self.p))

    def energy_terms(self, x, phase=None) -> tuple:
        """``(T, V)``, J, of a 12-state (``V = 0`` with every link at ankle height; the
        law's states, if any, after the twelve are ignored)."""
        T, V = gen.energy(list(map(float, x[:12])), self.p)
        return float(T), float(V)

    @property
    def weight(self) -> float:
        """``total_mass * g``, N."""
        return self.total_mass * self.g

    def points(self, x) -> dict:
        """Positions (m, support ankle at the origin) of the named points."""
        c = gen.points(list(map(float, x[:6])), self.p)
        return {name: np.array(c[2 * i: 2 * i + 2]) for i, name in enumerate(POINTS)}

    #: Depth (m) below the ground that a start state's swing foot may have: round-off of
    #: a touchdown pose, far below any real penetration.
    _GROUND_SLACK = 1e-6

    def validate_state(self, x, name="x0"):
        """Reject start states that are not physical (``ValueError`` naming the problem).

        The angles must lie in the paper's state space ``(-pi, pi)`` (section 2.1), the
        hip must be above the ground, and no point of the swing leg or foot may start
        below the ground (it would already have struck it).
        """
        q = np.asarray(x[:6], float)
        bad = np.flatnonzero(~(np.abs(q) < math.pi))
        if bad.size:
            raise ValueError(f"{name}: q{bad[0] + 1} must be in (-pi, pi) rad, got {q[bad[0]]!r}")
        pts = self.points(x)
        if not pts["hip"][1] > 0:
            raise ValueError(f"{name}: the hip must be above the ground, got height {pts['hip'][1]:.4g} m")
        for point in ("swing_knee", "swing_ankle", "swing_heel", "swing_toe"):
            if pts[point][1] < -self._GROUND_SLACK:
                raise ValueError(f"{name}: the {point.replace('_', ' ')} starts below the ground "
                                 f"(height {pts[point][1]:.4g} m)")

    def point(self, name, q) -> np.ndarray:
        c = gen.points(list(map(float, q[:6])), self.p)
        i = self._index(name)
        return np.array(c[2 * i: 2 * i + 2])

    def _index(self, name):
        try:
            return _PIDX[name]
        except KeyError:
            raise ValueError(f"unknown point {name!r}; Biped7 points are {POINTS}") from None

    def point_jacobian(self, name, q) -> np.ndarray:
        """``d P / d q`` of a named point, (2, 6)."""
        i = self._index(name)
        J = gen.point_jacobians(list(map(float, q[:6])), self.p)
        return np.array(J[12 * i: 12 * i + 12]).reshape(2, 6)

    def point_kinematics(self, name, q, dq):
        """``(P, J, dJ/dt dq)`` of a named point: position (2,), Jacobian (2, 6), (2,)."""
        i = self._index(name)
        ql, dql = list(map(float, q[:6])), list(map(float, dq[:6]))
        c = gen.points(ql, self.p)
        J = gen.point_jacobians(ql, self.p)
        b = gen.point_accel_bias(ql, dql, self.p)
        return (np.array(c[2 * i: 2 * i + 2]), np.array(J[12 * i: 12 * i + 12]).reshape(2, 6),
                np.array(b[2 * i: 2 * i + 2]))

    def points_kinematics(self, names, q, dq):
        """:meth:`point_kinematics` of several points, evaluating the generated code once."""
        ql, dql = list(map(float, q[:6])), list(map(float, dq[:6]))
        c = gen.points(ql, self.p)
        J = gen.point_jacobians(ql, self.p)
        b = gen.point_accel_bias(ql, dql, self.p)
        out = []
        for name in names:
            i = self._index(name)
            out.append((np.array(c[2 * i: 2 * i + 2]), np.array(J[12 * i: 12 * i + 12]).reshape(2, 6),
                        np.array(b[2 * i: 2 * i + 2])))
        return out

    def walking_kinematics(self, q, dq) -> tuple:
        """``(P5x, P5y, P3x, J5x (6), J5y (6), J3x (6), b5x, b5y, b3x)`` in Python floats:
        what the walking outputs of eq. (16) need of the swing ankle P5 and the hip P3
        (positions, Jacobian rows, ``dJ/dt dq``), from one generated function."""
        return gen.walking_kinematics(q, dq, self.p)

    def walking_jacobian(self, q) -> tuple:
        """``(J5x, J5y, J3x)`` (6 floats each): the Jacobian rows of :meth:`walking_kinematics`."""
        return gen.walking_jacobian(q, self.p)

    def generalized_forces(self, tau) -> np.ndarray:
        """``u = A tau`` (eq. 2): joint torques (N m, :data:`TORQUES` order) to generalized forces."""
        return ACTUATION @ np.asarray(tau, float)

    def joint_torques(self, u) -> np.ndarray:
        """``tau = A^{-1} u``: back-substitution of the unit bidiagonal A."""
        u = np.asarray(u, float)
        return np.cumsum(u[::-1])[::-1]

    # -- ground reaction and centre of pressure (section 2.4) -----------------------
    def ground_reaction(self, x, ddq, external=np.zeros(2)) -> np.ndarray:
        """Reaction ``R_S`` of the ground on the support foot, N (eq. 14).

        Newton's law for the whole walker: ``R = dL/dt + M_total g e_y - F_ext`` with
        ``L = Jc dq`` the total linear momentum, so ``dL/dt = Jc ddq + dJc/dt dq``;
        ``external`` is the sum of the external forces acting at that instant.
        """
        out = gen.momentum(list(map(float, x[:6])), list(map(float, x[6:12])), self.p)
        Jc = np.array(out[:12]).reshape(2, 6)
        dL = Jc @ np.asarray(ddq, float) + np.array(out[12:14])
        return dL + np.array([0.0, self.total_mass * self.g]) - np.asarray(external, float)

    def centre_of_pressure(self, tau_ankle, reaction) -> float:
        """``CoP^x = tau_1 / R^y`` (eq. 15), m from the support ankle.

        The moment balance of the support foot at rest (eq. 13): the ankle torque's
        reaction ``-tau_1`` and the ground reaction at ``CoP^x`` cancel.
        """
        return float(tau_ankle) / float(reaction[1])

    def contact_margins(self, tau_ankle, reaction) -> np.ndarray:
        """Margins that must stay positive for the foot to stay flat and stuck:
        ``R^y`` (N), ``l0 R^y - tau_1`` (toe side, N m), ``l0 R^y + tau_1`` (heel side),
        ``mu R^y - R^x`` and ``mu R^y + R^x`` (friction cone; ``+inf`` without a limit).
        Multiplying the CoP condition by ``R^y`` avoids the division of eq. (15)."""
        rx, ry = float(reaction[0]), float(reaction[1])
        t1 = float(tau_ankle)
        mu = self.friction
        fr = (math.inf, math.inf) if math.isinf(mu) else (mu * ry - rx, mu * ry + rx)
        return np.array([ry, self.l0 * ry - t1, self.l0 * ry + t1, fr[0], fr[1]])

    # -- impact (section 2.2) --------------------------------------------------------
    def joint_power(self, x, tau) -> np.ndarray:
        """Mechanical power of the joint torques, W: ``tau . (A' dq)``, each torque on the
        relative rate of the links it joins (:data:`ACTUATION`).  ``x`` (..., >= 12)
        states and ``tau`` (..., 6) torques, N m; returns shape ``x.shape[:-1]``."""
        x, tau = np.asarray(x, float), np.asarray(tau, float)
        return np.einsum("...i,...i->...", tau, (x[..., 6:12] @ ACTUATION))

    def external_power(self, x, forces) -> float:
        """Power of the external forces ``forces`` (:class:`~hybridgait.hybrid.forces.ExternalForce`),
        W, at the 12-state ``x``: ``sum F . v_P`` over their points."""
        q, dq = np.asarray(x[:6], float), np.asarray(x[6:12], float)
        return float(sum(np.dot(f.force, self.point_jacobian(f.point, q) @ dq) for f in forces))

    def impact_matrix(self, q) -> np.ndarray:
        """``Pi(q)`` of eq. (8), (9, 9): ``[[B, -J5', -Jth'], [J5, 0, 0], [Jth, 0, 0]]``."""
        B = self.mass_matrix(q)
        J5 = self.point_jacobian("swing_ankle", q)
        Jth = np.eye(6)[5:6]
        Pi = np.zeros((9, 9))
        Pi[:6, :6] = B
        Pi[:6, 6:8] = -J5.T
        Pi[:6, 8:9] = -Jth.T
        Pi[6:8, :6] = J5
        Pi[8:9, :6] = Jth
        return Pi

    def _floating(self, q):
        """Mass matrix over (q0, q1..q6, xb, yb) with the old support foot flat (q0 = 0)."""
        out = gen.impact_floating([0.0] + list(map(float, q[:6])), self.p)
        Me = np.array(out[:81]).reshape(9, 9)
        J5 = np.array(out[81:]).reshape(2, 9)
        return Me, J5

    def impact_pinned(self, x_minus):
        """Solve eq. (8) with the old support foot held.

        Returns ``(dq_plus, impulse_new, impulse_old)``: post-impact rates in the
        pre-impact labels (6,), the impulse ``(Fx, Fy, tau)`` of the ground on the new
        support foot, and the impulse the ground must give the *old* support foot to
        hold it (from the free-foot momentum balance), both N s, N m s.
        """
        q, dq = np.asarray(x_minus[:6], float), np.asarray(x_minus[6:12], float)
        Pi = self.impact_matrix(q)
        rhs = np.concatenate([self.mass_matrix(q) @ dq, np.zeros(3)])
        sol = np.linalg.solve(Pi, rhs)
        dq_plus, new = sol[:6], sol[6:9]
        Me, J5 = self._floating(q)
        delta = np.concatenate([[0.0], dq_plus - dq, [0.0, 0.0]])
        r = Me @ delta - J5.T @ new[:2]
        r[6] -= new[2]
        # Rows 7, 8 (xb, yb) and 0 (q0) hold the old foot's impulse; rows 1..6 vanish.
        old = np.array([r[7], r[8], r[0]])
        return dq_plus, new, old

    def impact_free(self, x_minus):
        """The impact with the old support foot free (floating base).

        Returns ``(dq_ext_plus, impulse_new)``: rates over ``(q0, q1..q6, xb, yb)``
        after the impact (9,) and the impulse on the new support foot (3,).
        """
        q, dq = np.asarray(x_minus[:6], float), np.asarray(x_minus[6:12], float)
        Me, J5 = self._floating(q)
        C = np.zeros((3, 9))
        C[:2] = J5
        C[2, 6] = 1.0
        K = np.zeros((12, 12))
        K[:9, :9] = Me
        K[:9, 9:] = -C.T
        K[9:, :9] = C
        dqe = np.concatenate([[0.0], dq, [0.0, 0.0]])
        sol = np.linalg.solve(K, np.concatenate([Me @ dqe, np.zeros(3)]))
        return sol[:9], sol[9:]

    def old_foot_velocity(self, dq_ext):
        """Vertical velocities (m/s) of the old support foot's heel and toe after a free impact."""
        dq0, vy = dq_ext[0], dq_ext[8]
        return np.array([vy - self.l0 * dq0, vy + self.l0 * dq0])

    def heel_strike(self, x_minus) -> ResetResult:
        """Impact of the swing foot, then relabelling (eq. 9).

        Validity (reported, not raised; also a singular impact matrix, with NaN
        state and impulse, and a state or impulse that is not finite): the new foot's
        impulse must push
        (``Fy > 0``), its centre ``tau / Fy`` must lie on the new foot's sole, the
        foot must land flat, and the old support foot must lift off (heel and toe
        rising in the free-foot impact: the paper's "the support leg lifts off
        naturally, avoiding double support").
        """
        x_minus = np.asarray(x_minus, float)
        q = x_minus[:6]
        try:
            dq_free, new_free = self.impact_free(x_minus)
            if self.impact == "pinned":
                dq_plus, new, old = self.impact_pinned(x_minus)
        except np.linalg.LinAlgError:
            # [J5; e6] loses rank: the swing ankle cannot move vertically (both legs
            # straight and in line), so no impulse stops it.
            return ResetResult(np.full(12, np.nan), np.full(6, np.nan), False,
                               "impact matrix is singular (the swing ankle cannot move "
                               "vertically: legs straight and in line)")
        if self.impact == "pinned":
            post = relabel(np.concatenate([q, dq_plus]))
            impulse = np.concatenate([new, old])
        else:
            new = new_free
            post = relabel(np.concatenate([q, dq_free[1:7]]))
            post[11] = dq_free[0]  # the old support foot turns into the new swing foot
            impulse = np.concatenate([new, np.zeros(3)])
        lift = self.old_foot_velocity(dq_free)
        ok, reason = True, ""
        tilt = self.l6 * abs(math.sin(q[5]))
        if not (np.all(np.isfinite(post)) and np.all(np.isfinite(impulse)) and np.all(np.isfinite(lift))):
            ok, reason = False, "impact state or impulse is not finite (a NaN or inf pre-impact state)"
        elif new[1] <= 0:
            ok, reason = False, "impact impulse would pull the new support foot into the ground"
        elif abs(new[2]) > self.l6 * new[1]:
            ok, reason = False, (f"impact impulse centre {new[2] / new[1]:+.4f} m is off the new foot's "
                                 f"sole [-{self.l6:g}, {self.l6:g}] m")
        elif tilt > FOOT_PENETRATION:
            ok, reason = False, f"swing foot lands tilted (q6 = {q[5]:+.4f} rad, {tilt * 1e3:.2f} mm)"
        elif np.min(lift) <= 0:
            ok, reason = False, (f"old support foot does not lift off (heel, toe vertical velocity "
                                 f"{lift[0]:+.4f}, {lift[1]:+.4f} m/s after the impact)")
        return ResetResult(post, impulse, ok, reason)

    def step_length(self, x_minus) -> float:
        """Horizontal distance from the support ankle to the swing ankle at impact, m."""
        return float(self.point("swing_ankle", x_minus)[0])

    # -- rest poses ------------------------------------------------------------------
    def double_support_pose(self, step_length, hip_ratio) -> np.ndarray:
        """The pose ``q`` (6,) with both feet flat, the swing ankle ``step_length`` ahead,
        the hip ``hip_ratio * step_length`` ahead of the support ankle, support thigh
        and torso vertical; the swing knee is bent forward (``q4 - q5 > 0``, the
        human branch of the two-link inverse kinematics)."""
        check_positive("step_length", step_length, "m")
        check_positive("hip_ratio", hip_ratio)
        s1 = -hip_ratio * step_length / (2 * self.l1)
        if abs(s1) >= 1:
            raise ValueError(f"hip_ratio * step_length = {hip_ratio * step_length:g} m is out of reach "
                             f"of the support shank (2 l1 = {2 * self.l1:g} m)")
        q1 = math.asin(s1)
        hip = np.array([hip_ratio * step_length, 2 * self.l1 * math.cos(q1) + 2 * self.l2])
        q4, q5 = self._leg_ik(np.array([step_length, 0.0]) - hip)
        return np.array([q1, 0.0, 0.0, q4, q5, 0.0])

    def _leg_ik(self, d):
        """Swing thigh and shank angles with ``2 l4 (s4, -c4) + 2 l5 (s5, -c5) = d``, knee forward."""
        a, b = 2 * self.l4, 2 * self.l5
        r = float(np.hypot(*d))
        if not abs(a - b) < r < a + b:
            raise ValueError(f"swing ankle at {r:g} m from the hip is out of the leg's reach "
                             f"({abs(a - b):g}, {a + b:g}) m")
        # Direction angle of d measured like the leg angles: d = r (sin phi, -cos phi).
        phi = math.atan2(d[0], -d[1])
        cos_a = (a * a + r * r - b * b) / (2 * a * r)
        alpha = math.acos(max(-1.0, min(1.0, cos_a)))
        q4 = phi + alpha  # thigh rotated forward of the hip-ankle line: knee in front
        knee = a * np.array([math.sin(q4), -math.cos(q4)])
        e = d - knee
        q5 = math.atan2(e[0], -e[1])
        return q4, q5

    def default_guess(self) -> np.ndarray:
        """The double-support rest pose for the paper's step (0.15 m, hip ratio 0.7),
        after relabelling: the start of the paper's walk."""
        q = self.double_support_pose(0.15, 0.7)
        return relabel(np.concatenate([q, np.zeros(6)]))

    # -- Poincare section --------------------------------------------------------------
    def section(self) -> Section:
        """States just after an impact.

        ``q6 = 0`` (the old support foot was flat) and the swing ankle is on the
        ground, which fixes ``q5`` (the new swing shank, ``q5 = q1- < 0`` because the
        hip is ahead of the ankle at impact).  With the pinned impact also ``dq6 = 0``
        and the swing ankle is at rest, which fixes ``dq4, dq5``: 7 coordinates
        ``(q1, q2, q3, q4, dq1, dq2, dq3)``; with the free impact 10.
        """
        l1, l2, l4, l5 = self.l1, self.l2, self.l4, self.l5

        def q5_of(q1, q2, q4):
            c5 = (2 * l1 * math.cos(q1) + 2 * l2 * math.cos(q2) - 2 * l4 * math.cos(q4)) / (2 * l5)
            return -math.acos(c5) if -1.0 <= c5 <= 1.0 else math.nan

        if self.impact == "pinned":
            def reduce(x):
                return np.array([x[0], x[1], x[2], x[3], x[6], x[7], x[8]])

            def lift(z):
                q = np.array([z[0], z[1], z[2], z[3], q5_of(z[0], z[1], z[3]), 0.0])
                J = self.point_jacobian("swing_ankle", q) if np.all(np.isfinite(q)) else np.full((2, 6), np.nan)
                dq = np.array([z[4], z[5], z[6], 0.0, 0.0, 0.0])
                dq[3:5] = np.linalg.solve(J[:, 3:5], -J[:, :3] @ dq[:3]) if np.all(np.isfinite(J)) else np.nan
                return np.concatenate([q, dq])

            return Section(("q1", "q2", "q3", "q4", "dq1", "dq2", "dq3"), reduce, lift)

        def reduce(x):
            return np.concatenate([x[:4], x[6:12]])

        def lift(z):
            q = np.array([z[0], z[1], z[2], z[3], q5_of(z[0], z[1], z[3]), 0.0])
            return np.concatenate([q, z[4:10]])

        return Section(("q1", "q2", "q3", "q4") + STATE[6:], reduce, lift)

    # -- hybrid system -----------------------------------------------------------------
    #: Parameters of the two legs, by role: (support, swing) pairs that must be equal in
    #: a walking plant (:meth:`check_equal_legs`).
    LEG_PAIRS = (("l0", "l6"), ("l1", "l5"), ("l2", "l4"), ("m0", "m6"), ("m1", "m5"), ("m2", "m4"))

    def check_equal_legs(self):
        """Raise ``ValueError`` unless both legs have the same lengths and masses.

        The parameters are by role (support shank ``l1, m1``, swing shank ``l5, m5``, ...)
        and the legs swap roles at every touchdown (the relabelling of
        :meth:`heel_strike`): with unequal legs the relabelled state puts the other leg's
        lengths and masses on each segment, so the new swing foot does not start on the
        ground and momentum is not that of the robot.  A walking plant (every hybrid
        system of this model) needs equal legs; a ``controller_model`` may differ (a
        model error, as in the paper's section 4).
        """
        for a, b in self.LEG_PAIRS:
            if getattr(self, a) != getattr(self, b):
                raise ValueError(
                    f"Biped7 walks with its legs swapping roles at every touchdown, so {b} must "
                    f"equal {a} (got {a}={getattr(self, a)!r}, {b}={getattr(self, b)!r}); change "
                    f"both legs together (with_params({a}=v, {b}=v)).  Unequal legs are allowed "
                    "for a controller_model only.")

    def _build_hybrid(self):
        return self.hybrid_system(controller=None, disturbances=(), _passive=True)

    def hybrid_system(self, *, controller=None, disturbances=(), _passive=False):
        """The hybrid model of eq. (10) closed by ``controller``, with external forces.

        ``controller`` provides ``torques(t, x, w)`` (N m, :data:`TORQUES` order),
        ``n_states``, ``state_rate(t, x, w)`` and ``decoupling_determinant(x)`` (see
        :class:`hybridgait.control.TwistingWalkingController`); without one the joints
        are passive.  ``disturbances`` are
        :class:`~hybridgait.hybrid.forces.ExternalForce` objects; the phase is split at
        every window edge (identity transitions that do not end a step) so the
        integrator never steps across a discontinuity of the force.  The pieces (vector
        field, guards, resets, signals) are built by ``models._biped7_loop.ClosedLoop``.
        """
        self.check_equal_legs()
        if not _passive and controller is None and not disturbances:
            return self.hybrid
        if controller is not None:
            needed = ("torques", "n_states", "decoupling_determinant")
            missing = [a for a in needed if not hasattr(controller, a)]
            if not missing and int(controller.n_states) and not hasattr(controller, "state_rate"):
                missing = ["state_rate"]  # a law with states integrates them
            if missing:
                raise ValueError(f"controller must provide torques(t, x, w), n_states, "
                                 f"decoupling_determinant(x) and, with law states, state_rate(t, x, w) "
                                 f"(a hybridgait.control.TwistingWalkingController); {controller!r} "
                                 f"lacks {', '.join(missing)}")
        pushable = tuple(n for n in POINTS if n not in ("support_ankle", "support_heel", "support_toe"))
        for f in disturbances:
            point = getattr(f, "point", None)
            if point not in pushable:
                raise ValueError(f"disturbance point must be one of {pushable}, got {getattr(f, 'point', f)!r}"
                                 + (" (a force on the support foot goes straight into the ground: "
                                    "it does not move the robot)" if point in _PIDX else ""))
        from ._biped7_loop import ClosedLoop

        return ClosedLoop(self, controller, disturbances).hybrid_system()
