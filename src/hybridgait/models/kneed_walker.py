"""The passive kneed walker of Roa, Villegas & Garzon-Alvarado (2007).

Three links in normalized units (masses in ``m1``, lengths in ``a1``, time in
``sqrt(a1/g)``): the stance leg ``th1``, the swing thigh ``th2`` and the swing shank
``th3``.  A step is

1. ``unlocked`` (3 DOF): the swing knee is free, from just after heel strike until
   the thigh and shank align (knee strike, ``th3 - th2`` rising through 0);
2. knee strike: a plastic impact that locks the knee (momentum balance, stance foot
   kept on the ground);
3. ``locked`` (2 DOF, reduced coordinates ``(th1, th2)`` with ``th3 = th2``) until
   the swing foot reaches the ground in front of the stance foot;
4. heel strike: a plastic impact and the swap of the legs.

See ``docs/kneed_walker.md`` for the conventions, the two stance-leg variants and
the results, and ``docs/seed_differences_kneed.md`` for the comparison with the
matrices printed in the paper.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import KW_ONLY, dataclass

import numpy as np

from ..hybrid import Guard, HybridSystem, Phase, ResetResult, Section, Transition
from ..hybrid.impacts import plastic_impact, plastic_impact_jacobian
from . import _kneed_paper
from ._generated import kneed_walker as gen
from .base import Walker, check_nonnegative, check_positive, check_slope, ground_section, landing_guard

__all__ = ["KneedWalker", "PhysicalGait", "gait_branch", "relabel", "STATE", "LOCKED_STATE"]

STATE = gen.STATE
LOCKED_STATE = gen.LOCKED_STATE
STANCE_LEGS = ("lumped", "segmented")
HEEL_STRIKES = ("derived", "paper")

#: Relative tolerance on the symmetry constraints of eq. (5): far above the rounding of
#: ``from_physical`` (1e-16) and of ratios typed with ten digits, far below any physical
#: change of the walker.
EQ5_RTOL = 1e-9

# The paper's example (Yamakita & Asano 2001, used by Roa et al. 2007, Figs. 5-7):
# m2 = 3.5 kg, m3 = 1.5 kg, mc = 10 kg, a2 = 0.15 m, b2 = 0.35 m, a3 = 0.35 m, b3 = 0.25 m,
# hence m1 = 5 kg, l1 = 1.1 m, b1 = 0.47 m, a1 = 0.63 m by eq. (5).
_A1 = 0.63

#: default_guess: steps a start must walk to count, steps walked at most, and the change of
#: the start-of-step state (max-norm) below which the walk has settled on the attractor.
GUESS_TRIAL_STEPS = 12
GUESS_WALK_STEPS = 60
GUESS_SETTLED = 1e-4


def relabel(x) -> np.ndarray:
    """Swap the legs of a full-layout state whose swing knee is locked.

    ``(th1, th2, th3, ...)`` with ``th3 = th2`` becomes ``(th2, th1, th1, ...)``: the swing
    leg becomes the stance leg and the old stance leg the (straight) swing leg.  On
    states with ``th2 = th3`` and ``dth2 = dth3`` it is an involution.
    """
    x = np.asarray(x, float)
    return np.array([x[1], x[0], x[0], x[4], x[3], x[3]])


def _embed(z):
    return np.array([z[0], z[1], z[1], z[2], z[3], z[3]])


def _restrict(x):
    return np.array([x[0], x[1], x[3], x[4]])


@dataclass(frozen=True)
class PhysicalGait:
    """A step or gait in SI units (converted from the normalized model).

    Attributes
    ----------
    state : ndarray (6,)
        ``(th1, th2, th3)`` in rad and ``(dth1, dth2, dth3)`` in rad/s.
    step_time : float
        s.
    step_length : float
        m, along the slope between the feet at heel strike.
    speed : float
        m/s, ``step_length / step_time``.
    """

    state: np.ndarray
    step_time: float
    step_length: float
    speed: float


def gait_branch(cycle) -> str:
    """Which branch of period-one gaits a cycle lies on: ``"long-period"`` or ``"short-period"``.

    The two branches are born together at a fold (saddle-node) where one real
    multiplier passes through +1, so ``det(I - J)`` changes sign there: it is positive
    on the long-period branch (all real multipliers below +1; a period doubling, at -1,
    keeps the sign) and negative on the short-period branch (one real multiplier above
    +1, always unstable).  Returns ``"unknown"`` for a failed search.
    """
    if not cycle.success or not np.all(np.isfinite(cycle.jacobian)):
        return "unknown"
    d = np.linalg.det(np.eye(cycle.jacobian.shape[0]) - cycle.jacobian)
    return "long-period" if d > 0 else "short-period"


@dataclass(frozen=True)
class KneedWalker(Walker):
    """Passive kneed walker (Roa, Villegas & Garzon-Alvarado 2007), normalized.

    Parameters (the paper's dimensionless numbers, eqs. 3-4; defaults: the paper's example)
    ----------
    mu : float
        ``mc/m1``, hip mass over leg mass (2.0).
    mu1, mu2 : float
        ``m2/m1`` and ``m3/m1``, thigh and shank masses over leg mass (0.7, 0.3);
        eq. (5) requires ``mu1 + mu2 = 1``.
    beta : float
        ``b1/a1``: distance of the leg's centre of mass from the hip over its distance
        from the foot (0.47/0.63); eq. (5) requires
        ``beta = mu1 beta2 + mu2 (beta1 + beta2 + beta3)`` (the centre of mass of the
        straight leg).
    beta1, beta2 : float
        ``a2/a1``, ``b2/a1``: thigh mass from the knee and from the hip (0.15/0.63,
        0.35/0.63).
    beta3 : float
        ``b3/a1``: shank mass from the knee (0.25/0.63).  The shank mass sits at
        ``a3/a1 = 1 + beta - beta1 - beta2 - beta3`` from the foot, which must be >= 0.
    gamma : float
        Slope, rad (0.05).

    Keyword-only
    ------------
    stance_leg : {"segmented", "lumped"}
        ``"lumped"``: the paper's model, the stance leg one point mass ``m1`` at ``a1``
        from the foot, heel strike by the paper's ``Q+/Q-`` (both legs lumped).
        ``"segmented"`` (default): the stance leg carries its thigh and shank masses,
        every impact is exact (McGeer 1990, Hsu Chen 2007).  ``docs/kneed_walker.md``
        measures the energy the lumped swap creates and explains the default.
    heel_strike : {"derived", "paper"}
        For ``stance_leg="lumped"``: ``"derived"`` uses the generated momentum balance,
        ``"paper"`` the printed ``Q+/Q-`` of the Anexo with the corrected transition
        equation (the same map; see ``docs/seed_differences_kneed.md``).  The
        segmented model has only ``"derived"`` (the exact floating-base impact).
    m1 : float
        Leg mass, kg (5.0): the mass unit, used only to convert results to SI.
    a1 : float
        Distance of the leg's centre of mass from the foot, m (0.63): the length unit.
    g : float
        Gravity, m/s^2 (9.81): with ``a1`` sets the time unit ``sqrt(a1/g)``.

    State ``(th1, th2, th3, dth1, dth2, dth3)``: link angles (rad) counter-clockwise
    from the slope normal, each the direction of the link from its lower to its upper
    end; rates in units of ``sqrt(g/a1)``.  The locked phase uses ``(th1, th2, dth1,
    dth2)`` and is stored in the full layout with ``th3 = th2``.  Impulses are in
    units of ``m1 sqrt(g a1)`` (forces ``m1 g``, torques ``m1 g a1``): knee strike
    ``(tangential, normal)`` at the stance foot then the knee-stop impulse on the
    shank; heel strike ``(tangential, normal)`` at the new stance foot.

    Examples
    --------
    >>> w = KneedWalker.from_physical(mc=10, m2=3.5, m3=1.5, a2=0.15, b2=0.35, a3=0.35,
    ...                               b3=0.25, gamma=0.05)
    >>> round(w.a1, 12), round(w.mu, 12), round(w.beta, 6)
    (0.63, 2.0, 0.746032)
    """

    mu: float = 2.0  # mc/m1; Roa et al. 2007 example (mc = 10 kg, m1 = 5 kg)
    mu1: float = 0.7  # m2/m1; Roa et al. 2007 example (m2 = 3.5 kg)
    mu2: float = 0.3  # m3/m1; Roa et al. 2007 example (m3 = 1.5 kg)
    beta: float = 0.47 / _A1  # b1/a1; eq. (5) with the example's lengths
    beta1: float = 0.15 / _A1  # a2/a1; a2 = 0.15 m
    beta2: float = 0.35 / _A1  # b2/a1; b2 = 0.35 m
    beta3: float = 0.25 / _A1  # b3/a1; b3 = 0.25 m
    gamma: float = 0.05  # rad, slope; Roa et al. 2007 example
    _: KW_ONLY
    stance_leg: str = "segmented"
    heel_strike: str = "derived"
    m1: float = 5.0  # kg, leg mass (mass unit); Roa et al. 2007 example
    a1: float = _A1  # m, leg centre of mass from the foot (length unit); example by eq. (5)
    g: float = 9.81  # m/s^2

    state_names = STATE
    slope_angles = ("th1", "th2", "th3")
    length_fields = ("a1",)
    links = (("stance_foot", "hip"), ("hip", "swing_knee"), ("swing_knee", "swing_foot"))
    slope_powered = True
    offset_ground = True
    time_unit = "sqrt(a1/g)"
    length_unit = "a1"
    energy_unit = "m1 g a1"
    force_unit = "m1 g"

    def __post_init__(self):
        check_nonnegative("mu", self.mu)
        check_positive("mu1", self.mu1)
        check_positive("mu2", self.mu2)
        check_positive("beta", self.beta)
        check_nonnegative("beta1", self.beta1)
        check_positive("beta2", self.beta2)
        check_positive("beta3", self.beta3)
        check_slope("gamma", self.gamma)
        check_positive("m1", self.m1, "kg")
        check_positive("a1", self.a1, "m")
        check_positive("g", self.g, "m/s^2")
        if self.stance_leg not in STANCE_LEGS:
            raise ValueError(f"stance_leg must be one of {STANCE_LEGS}, got {self.stance_leg!r}")
        if self.heel_strike not in HEEL_STRIKES:
            raise ValueError(f"heel_strike must be one of {HEEL_STRIKES}, got {self.heel_strike!r}")
        if self.heel_strike == "paper" and self.stance_leg != "lumped":
            raise ValueError("heel_strike='paper' (the printed Q+/Q-) applies to stance_leg='lumped' "
                             f"only, got stance_leg={self.stance_leg!r}")
        if abs(self.mu1 + self.mu2 - 1.0) > EQ5_RTOL:
            raise ValueError(f"mu1 + mu2 must equal 1 (eq. 5: m1 = m2 + m3), got mu1 = {self.mu1!r}, "
                             f"mu2 = {self.mu2!r} (sum {self.mu1 + self.mu2!r})")
        b = self.mu1 * self.beta2 + self.mu2 * (self.beta1 + self.beta2 + self.beta3)
        if abs(self.beta - b) > EQ5_RTOL * (1.0 + b):
            raise ValueError(f"beta must equal mu1 beta2 + mu2 (beta1 + beta2 + beta3) = {b!r} "
                             f"(eq. 5: b1 is the leg's centre of mass), got {self.beta!r}")
        # The same relative slack as eq. (5): from_physical(a3=0) (the shank mass at the
        # foot) comes out at a3/a1 = -2e-16 after rounding and must be accepted.
        if self.a3 < -EQ5_RTOL * self.l1:
            raise ValueError(f"beta1 + beta2 + beta3 must be <= 1 + beta (the shank mass lies on the "
                             f"shank, a3/a1 = {self.a3!r} < 0)")

    # -- construction ----------------------------------------------------------------
    @classmethod
    def from_physical(cls, *, mc, m2, m3, a2, b2, a3, b3, g=9.81, gamma=0.05,
                      stance_leg="segmented", heel_strike="derived"):
        """Build from physical masses (kg) and lengths (m) by eq. (5).

        The thigh mass ``m2`` is at ``a2`` from the knee and ``b2`` from the hip, the
        shank mass ``m3`` at ``a3`` from the foot and ``b3`` from the knee.  Then
        ``m1 = m2 + m3``, ``l1 = l2 + l3`` and ``b1 = (m2 b2 + m3 (l2 + b3)) / m1`` (the
        straight leg's centre of mass, from the hip), ``a1 = l1 - b1``.
        """
        check_nonnegative("mc", mc, "kg")
        for name, v in (("m2", m2), ("m3", m3), ("b2", b2), ("b3", b3)):
            check_positive(name, v, "kg" if name[0] == "m" else "m")
        check_nonnegative("a2", a2, "m")
        check_nonnegative("a3", a3, "m")
        m1 = m2 + m3
        l2, l3 = a2 + b2, a3 + b3
        b1 = (m2 * b2 + m3 * (l2 + b3)) / m1
        a1 = l2 + l3 - b1
        return cls(mu=mc / m1, mu1=m2 / m1, mu2=m3 / m1, beta=b1 / a1, beta1=a2 / a1,
                   beta2=b2 / a1, beta3=b3 / a1, gamma=gamma, stance_leg=stance_leg,
                   heel_strike=heel_strike, m1=m1, a1=a1, g=g)

    @property
    def physical_params(self) -> dict:
        """The physical masses (kg) and lengths (m) of :meth:`from_physical` that give
        this walker: ``mc, m2, m3, a2, b2, a3, b3`` (``from_physical(**w.physical_params,
        gamma=w.gamma, g=w.g, stance_leg=..., heel_strike=...)`` rebuilds it)."""
        m1, a1 = self.m1, self.a1
        return {"mc": self.mu * m1, "m2": self.mu1 * m1, "m3": self.mu2 * m1,
                "a2": self.beta1 * a1, "b2": self.beta2 * a1,
                "a3": (self.l1 - self.beta1 - self.beta2 - self.beta3) * a1, "b3": self.beta3 * a1}

    # -- geometry and units ------------------------------------------------------------
    @property
    def l1(self) -> float:
        """Leg length over a1, ``1 + beta``."""
        return 1.0 + self.beta

    @property
    def l2(self) -> float:
        """Thigh length over a1."""
        return self.beta1 + self.beta2

    @property
    def l3(self) -> float:
        """Shank length over a1."""
        return self.l1 - self.l2

    @property
    def a3(self) -> float:
        """Shank mass from the foot, over a1."""
        return self.l3 - self.beta3

    @property
    def time_scale(self) -> float:
        """Seconds per normalized time unit, ``sqrt(a1/g)``."""
        return math.sqrt(self.a1 / self.g)

    @property
    def length_scale(self) -> float:
        """Metres per normalized length unit, ``a1``."""
        return self.a1

    @property
    def speed_scale(self) -> float:
        """m/s per normalized speed unit, ``sqrt(g a1)``."""
        return math.sqrt(self.g * self.a1)

    @property
    def p(self) -> tuple:
        """Parameters in the generated module's order."""
        return (self.mu, self.mu1, self.mu2, self.beta, self.beta1, self.beta2, self.beta3,
                self.gamma)

    @property
    def max_step_time(self) -> float:
        return 40.0

    def physical(self, result) -> PhysicalGait:
        """Convert a :class:`~hybridgait.analysis.LimitCycle` or
        :class:`~hybridgait.analysis.StepResult` to SI units."""
        x = np.asarray(result.state, float).copy()
        x[3:] /= self.time_scale
        t = result.step_time * self.time_scale
        L = result.step_length * self.length_scale
        return PhysicalGait(x, t, L, L / t)

    def _signal_scales(self):
        """SI factor of each normalized signal (forces in m1 g, the torque in m1 g a1,
        heights in a1)."""
        force = self.m1 * self.g
        return {"knee_torque": force * self.a1, "tangential_force": force, "normal_force": force,
                "swing_foot_height": self.a1}

    def physical_trajectory(self, traj):
        """A copy of a :class:`~hybridgait.hybrid.Trajectory` of this walker in SI units:
        time in s (``time_unit = "s"``), rates in rad/s, impacts (times, states,
        impulses in N s) and signals (forces in N, the knee torque in N m, the
        swing-foot height in m) converted; the knee-stop impulse of a knee strike is an
        angular impulse (N m s).  Positions from ``points`` stay in units of ``a1``
        (multiply by ``length_scale``)."""
        if traj.time_unit == "s":
            raise ValueError("physical_trajectory: the trajectory is already in SI units")
        k = self.time_scale
        impulse = self.m1 * math.sqrt(self.g * self.a1)  # N s per normalized impulse

        def conv(x):
            x = np.array(x, float, copy=True)
            x[..., 3:] /= k
            return x

        def conv_impulse(p):
            p = np.asarray(p, float) * impulse
            if p.size == 3:  # knee strike: (F_t, F_n) at the foot, the knee stop's moment
                p[2] *= self.a1
            return p

        impacts = tuple(dataclasses.replace(i, t=i.t * k, state_minus=conv(i.state_minus),
                                            state_plus=conv(i.state_plus),
                                            impulse=conv_impulse(i.impulse))
                        for i in traj.impacts)
        scales = self._signal_scales()
        signals = {n: np.asarray(v, float) * scales.get(n, 1.0) for n, v in traj.signals.items()}
        return dataclasses.replace(traj, t=traj.t * k, x=conv(traj.x), impacts=impacts,
                                   signals=signals, time_unit="s")

    def _f(self, name):
        return getattr(gen, f"{self.stance_leg}_{name}")

    # -- physics ------------------------------------------------------------------------
    def energy_terms(self, x, phase=None) -> tuple:
        """``(T, V)`` (units ``m1 g a1``) of a full-layout state, ``V = 0`` on the slope
        surface through the stance foot.  The same in both phases: a locked state is an
        unlocked one with ``th3 = th2``."""
        T, V = self._f("unlocked_energy")(list(map(float, x)), self.p)
        return float(T), float(V)

    @property
    def weight(self) -> float:
        """``mu + 2`` (units ``m1 g``): the hip mass and two legs of mass ``m1 = m2 + m3``."""
        return self.mu + 2.0

    @property
    def energy_scale(self) -> float:
        """Joules per normalized energy unit, ``m1 g a1``."""
        return self.m1 * self.g * self.a1

    def points(self, x) -> dict:
        """Positions (units a1, slope frame, stance foot at the origin) of the named points."""
        c = self._f("unlocked_points")(list(map(float, x[:3])), self.p)
        return {name: np.array(c[2 * i: 2 * i + 2]) for i, name in enumerate(gen.POINTS)}

    def swing_foot(self, x) -> np.ndarray:
        """``(x, y)`` of the swing foot (units a1) for a full-layout state."""
        c = self._f("unlocked_points")(list(map(float, x[:3])), self.p)
        return np.array(c[6:8])

    def step_length(self, x_minus) -> float:
        """Distance along the slope between the feet at heel strike (units a1)."""
        # swing_foot(x_minus)[0] without the arrays: every step map pays for it.
        q = [float(x_minus[0]), float(x_minus[1]), float(x_minus[2])]
        return float(self._f("unlocked_points")(q, self.p)[6])

    def ground_reaction(self, x, phase="unlocked") -> np.ndarray:
        """``(F_t, F_n)`` at the stance foot (units m1 g) for a state in ``phase``'s layout."""
        x = list(map(float, x))
        acc = self._f(f"{phase}_rhs")(0.0, x, self.p)[len(x) // 2:]
        return np.array(self._f(f"{phase}_contact")(x, acc, self.p))

    def knee_torque(self, z) -> float:
        """Torque of the knee stop on the shank (units m1 g a1) in the locked phase,
        ``z = (th1, th2, dth1, dth2)``; the knee stays locked while it is <= 0."""
        z = list(map(float, z))
        acc = self._f("locked_rhs")(0.0, z, self.p)[2:]
        return float(self._f("knee_torque")(z, acc, self.p)[0])

    def knee_acceleration(self, x) -> float:
        """``d^2 (th3 - th2) / dt^2`` in the unlocked phase (negative: the knee flexes)."""
        f = self._f("unlocked_rhs")(0.0, list(map(float, x)), self.p)
        return float(f[5] - f[4])

    # -- impacts ------------------------------------------------------------------------
    def knee_strike(self, x_minus, ground=0.0) -> ResetResult:
        """Plastic impact that locks the knee (unlocked state -> locked state).

        The KKT system on the floating-base model keeps the stance foot on the ground
        and ``th3 - th2 = 0``; the impulse is ``(F_t, F_n)`` at the stance foot and the
        knee-stop impulse on the shank.  Invalid if the stance foot would be pulled,
        if the knee does not stay locked afterwards, or if the knee locks with the swing
        foot already below the ground (the gait beyond the chaotic band): in front of
        the stance foot the ground is ``ground`` above the slope line (a floor step,
        :meth:`~hybridgait.models.base.Walker.hybrid_on_ground`), behind it the slope.
        """
        x = np.asarray(x_minus, float)
        q = list(x[:3])
        out = self._f("unlocked_impact_knee")(q, self.p)
        Me = np.array(out[:25]).reshape(5, 5)
        J = np.array(out[25:]).reshape(3, 5)
        dq_plus, impulse = plastic_impact(Me, J, np.array([x[3], x[4], x[5], 0.0, 0.0]))
        z = np.array([x[0], x[1], dq_plus[0], dq_plus[1]])
        ok, reason = True, ""
        foot = self.swing_foot(_embed(z))
        if impulse[1] < 0:
            ok, reason = False, "stance foot would leave the ground at knee strike (negative normal impulse)"
        elif foot[1] < (ground if foot[0] > 0 else 0.0):
            where = "in front of" if foot[0] > 0 else "behind"
            ok, reason = False, (f"knee locks with the swing foot already below the ground {where} "
                                 "the stance foot")
        elif self.knee_torque(z) > 0:
            ok, reason = False, "knee does not stay locked after knee strike (the stop would have to pull)"
        elif self.ground_reaction(z, "locked")[1] <= 0:
            ok, reason = False, "stance foot normal force not positive after knee strike"
        return ResetResult(z, impulse, ok, reason)

    def knee_strike_jacobian(self, x_minus) -> np.ndarray:
        """``d z+ / d x-`` (4 x 6) of :meth:`knee_strike` (the KKT solve differentiated)."""
        x = np.asarray(x_minus, float)
        q = list(x[:3])
        out = self._f("unlocked_impact_knee")(q, self.p)
        Me = np.array(out[:25]).reshape(5, 5)
        J = np.array(out[25:]).reshape(3, 5)
        D = np.array(self._f("unlocked_impact_knee_dq")(q, self.p)).reshape(40, 3)
        dMe = D[:25].T.reshape(3, 5, 5)
        dJ = D[25:].T.reshape(3, 3, 5)
        d_q, d_dq = plastic_impact_jacobian(Me, J, dMe, dJ, np.array([x[3], x[4], x[5], 0, 0.0]), nv=3)
        R = np.zeros((4, 6))
        R[0, 0] = R[1, 1] = 1.0
        R[2:, :3] = d_q[:2]
        R[2:, 3:] = d_dq[:2]
        return R

    def _heel_rates(self, z):
        """Post-impact ``(d_old_stance, d_old_swing)`` before relabelling, the impulse at the
        new stance foot and the trailing foot's normal velocity."""
        q = [float(z[0]), float(z[1])]
        if self.stance_leg == "segmented":
            out = gen.segmented_locked_impact_heel(q, self.p)
            Me = np.array(out[:16]).reshape(4, 4)
            J = np.array(out[16:]).reshape(2, 4)
            dq_plus, impulse = plastic_impact(Me, J, np.array([z[2], z[3], 0.0, 0.0]))
            return dq_plus[0], dq_plus[1], impulse, dq_plus[3]
        if self.heel_strike == "paper":
            # Paper angles are the negatives of ours; the map is linear in the rates and
            # even in alpha, so it applies unchanged (see _kneed_paper).
            d1, d2 = _kneed_paper.paper_heel_map((q[1] - q[0]) / 2, (z[2], z[3]), self.p)
        else:
            A = gen.lumped_heel_map(q, self.p)
            d1 = A[0] * z[2] + A[1] * z[3]
            d2 = A[2] * z[2] + A[3] * z[3]
        post = np.array([q[1], q[0], q[0], d1, d2, d2])
        impulse = self._momentum(post, "unlocked") - self._momentum(_embed(z), "unlocked")
        v_trail = gen.lumped_unlocked_swing_foot_velocity(list(post), self.p)
        return d2, d1, impulse, v_trail[1]

    def _momentum(self, x, phase):
        """Linear momentum ``sum m v`` (units m1 sqrt(g a1)) of a state in ``phase``'s layout.

        The contact function is ``P'(q) ddq + (dP/dt) dq + M g_n``; at zero rates and with
        the rates in place of ``ddq`` its change is ``P(q) dq``.
        """
        n = len(x) // 2
        q0 = list(map(float, x[:n])) + [0.0] * n
        f = self._f(f"{phase}_contact")
        return np.array(f(q0, list(map(float, x[n:])), self.p)) - np.array(f(q0, [0.0] * n, self.p))

    def heel_strike_map(self, z_minus) -> ResetResult:
        """Heel strike from the locked state ``(th1, th2, dth1, dth2)``, then the swap.

        Returns the full-layout post-impact state ``(th2-, th1-, th1-, d1+, d0+, d0+)``
        (the old swing leg is the new stance leg; the new swing leg is straight with its
        knee about to be released).  Invalid if the impulse would pull the new stance
        foot, if the trailing foot does not lift, if the new stance foot's normal force
        is not positive, or if the new swing knee would hyperextend instead of flexing.
        """
        z = np.asarray(z_minus, float)
        d_st, d_sw, impulse, v_trail = self._heel_rates(z)
        post = np.array([z[1], z[0], z[0], d_sw, d_st, d_st])
        ok, reason = True, ""
        if impulse[1] <= 0:
            ok, reason = False, "heel-strike impulse would pull the foot into the ground"
        elif v_trail < 0:
            ok, reason = False, "trailing foot does not leave the ground after heel strike"
        elif self.ground_reaction(post, "unlocked")[1] <= 0:
            ok, reason = False, "new stance foot normal force not positive after heel strike"
        elif self.knee_acceleration(post) >= 0:
            ok, reason = False, "swing knee would hyperextend after heel strike instead of flexing"
        return ResetResult(post, impulse, ok, reason)

    def heel_strike_jacobian(self, z_minus) -> np.ndarray:
        """``d x+ / d z-`` (6 x 4) of :meth:`heel_strike_map` for the derived maps."""
        z = np.asarray(z_minus, float)
        q = [float(z[0]), float(z[1])]
        pre = np.zeros((4, 4))  # (q, d_old_stance, d_old_swing) w.r.t. (q-, dq-)
        pre[0, 0] = pre[1, 1] = 1.0
        if self.stance_leg == "segmented":
            out = gen.segmented_locked_impact_heel(q, self.p)
            Me = np.array(out[:16]).reshape(4, 4)
            J = np.array(out[16:]).reshape(2, 4)
            D = np.array(gen.segmented_locked_impact_heel_dq(q, self.p)).reshape(24, 2)
            d_q, d_dq = plastic_impact_jacobian(Me, J, D[:16].T.reshape(2, 4, 4),
                                                D[16:].T.reshape(2, 2, 4),
                                                np.array([z[2], z[3], 0.0, 0.0]), nv=2)
            pre[2:, :2], pre[2:, 2:] = d_q[:2], d_dq[:2]
        else:
            # A maps to the relabelled rates (d_old_swing, d_old_stance): swap its rows.
            A = np.array(gen.lumped_heel_map(q, self.p)).reshape(2, 2)
            D = np.array(gen.lumped_heel_map_dq(q, self.p)).reshape(4, 2)
            for k in range(2):
                pre[2:, k] = (D[:, k].reshape(2, 2) @ z[2:])[::-1]
            pre[2:, 2:] = A[::-1]
        # Relabelling: (th2-, th1-, th1-, d_sw, d_st, d_st).
        return pre[[1, 0, 0, 3, 2, 2]]

    # -- hybrid system ------------------------------------------------------------------------
    def _fall_guards(self, rate_index):
        return (
            Guard("fall_backward", lambda t, x: x[rate_index], direction=+1, kind="fall",
                  reason="fell backward (stance leg rate reversed before heel strike)"),
            Guard("fall_forward", lambda t, x: x[0] + math.pi / 2, direction=-1, kind="fall",
                  reason="fell forward (stance leg past horizontal)"),
        )

    def _build_hybrid(self, ground=0.0):
        p = self.p
        un_rhs, lo_rhs = self._f("unlocked_rhs"), self._f("locked_rhs")
        un_jac, lo_jac = self._f("unlocked_rhs_jacobian"), self._f("locked_rhs_jacobian")
        un_contact, lo_contact = self._f("unlocked_contact"), self._f("locked_contact")
        points = self._f("unlocked_points")
        torque = self._f("knee_torque")

        def un_normal(t, x):
            x = x.tolist()
            return un_contact(x, un_rhs(t, x, p)[3:], p)[1]

        def lo_normal(t, x):
            x = x.tolist()
            return lo_contact(x, lo_rhs(t, x, p)[2:], p)[1]

        def lo_torque(t, x):
            x = x.tolist()
            return torque(x, lo_rhs(t, x, p)[2:], p)[0]

        # Knee strike: th3 - th2 rises through 0.  It is exactly 0 right after heel strike
        # (the new swing leg is straight); the default arming rule ignores that zero
        # because the knee must first flex (value below -arming).
        knee = Guard("knee_strike", lambda t, x: x[2] - x[1], direction=+1, reason="knee strike")
        # The swing foot reaching the ground *in front of* the stance foot before the knee
        # has locked is not a heel strike of this model (heel strike comes after knee
        # strike); behind the stance foot it is foot scuffing, which the point-foot model
        # ignores (McGeer 1990).  At step start the foot is on the ground behind: unarmed.
        early_reason = "swing foot hits the ground in front of the stance foot before knee strike"
        # self.swing_foot(x) without the arrays (guards and lifts call it often)
        foot = lambda x: points(x[:3].tolist(), p)[6:8]  # noqa: E731
        if ground == 0:
            early = Guard("early_heel_strike", lambda t, x: points(x[:3].tolist(), p)[7], direction=-1,
                          kind="invalid", armed=lambda t, x: points(x[:3].tolist(), p)[6] > 0.0,
                          reason=early_reason)
        else:  # the same guard on the offset ground (Walker.hybrid_on_ground)
            early = landing_guard("early_heel_strike", foot, ground, early_reason, kind="invalid")
        un_lift = Guard("stance_lift_off", un_normal, direction=-1, kind="invalid",
                        reason="stance foot normal force vanishes (the foot would lift off)")
        # Heel strike with the knee locked: the foot height is
        # l1 (cos th1 - cos th2) = 2 l1 sin((th1 + th2)/2) sin((th2 - th1)/2); the factor in
        # th2 - th1 vanishes when the swing leg passes the stance leg (mid-stance), the
        # factor in th1 + th2 is the heel strike.  Guarding th1 + th2, armed only with the
        # foot in front (th2 > th1), is scuff-safe by construction.
        if ground == 0:
            heel = Guard("heel_strike", lambda t, x: x[0] + x[1], direction=-1,
                         armed=lambda t, x: x[1] - x[0] > 0.0, reason="heel strike")
        else:  # locked layout (th1, th2, ...): the swing knee angle th3 is th2
            heel = landing_guard("heel_strike", lambda x: points([x[0], x[1], x[1]], p)[6:8], ground,
                                 "heel strike on offset ground")
        unlock = Guard("knee_unlock", lo_torque, direction=+1, kind="invalid",
                       reason="knee unlocks (the knee-stop torque changes sign)")
        lo_lift = Guard("stance_lift_off", lo_normal, direction=-1, kind="invalid",
                        reason="stance foot normal force vanishes (the foot would lift off)")
        unlocked = Phase("unlocked", STATE, lambda t, x: un_rhs(t, x.tolist(), p),
                         guards=(knee, early, un_lift) + self._fall_guards(3),
                         jacobian=lambda t, x: un_jac(t, x.tolist(), p))
        locked = Phase("locked", LOCKED_STATE, lambda t, x: lo_rhs(t, x.tolist(), p),
                       guards=(heel, unlock, lo_lift) + self._fall_guards(2), embed=_embed,
                       restrict=_restrict, jacobian=lambda t, x: lo_jac(t, x.tolist(), p))
        heel_jac = (None if self.heel_strike == "paper"
                    else (lambda t, x: self.heel_strike_jacobian(x)))
        transitions = (
            Transition("unlocked", "knee_strike", "locked", lambda t, x: self.knee_strike(x, ground),
                       reset_jacobian=lambda t, x: self.knee_strike_jacobian(x)),
            Transition("locked", "heel_strike", "unlocked", lambda t, x: self.heel_strike_map(x),
                       ends_step=True, reset_jacobian=heel_jac),
        )
        section = Section(("th1", "dth1", "dth2"),
                          reduce=lambda x: np.array([x[0], x[3], x[4]]),
                          lift=lambda z: np.array([z[0], -z[0], -z[0], z[1], z[2], z[2]]))
        # After a footfall on offset ground the new swing leg is still straight
        # (th2 = th3, dth2 = dth3); thigh and shank turn together to its level.
        section = ground_section(section, foot, (1, 2), ground)
        return HybridSystem(STATE, {"unlocked": unlocked, "locked": locked}, transitions,
                            "unlocked", section, signals=self._signals)

    def _signals(self, t, x, phase):
        """Knee-stop torque (0 while unlocked), ground reaction and swing-foot height."""
        n = len(t)
        tau, Ft, Fn, h = (np.zeros(n) for _ in range(4))
        for k in range(n):
            if phase[k] == 1:
                z = _restrict(x[k])
                tau[k] = self.knee_torque(z)
                Ft[k], Fn[k] = self.ground_reaction(z, "locked")
            else:
                Ft[k], Fn[k] = self.ground_reaction(x[k], "unlocked")
            h[k] = self.swing_foot(x[k])[1]
        return {"knee_torque": tau, "tangential_force": Ft, "normal_force": Fn,
                "swing_foot_height": h}

    def validate_state(self, x, name="x0"):
        """Reject a start state the guards could not handle (``ValueError``).

        The hip must be above the slope (``|th1| < pi/2``); the knee must not be past its
        stop (``th3 - th2 <= 0``: the knee-strike guard fires on the rise through 0, so a
        hyperextended start would never lock); and the swing foot must not start below
        the ground clearly in front of the stance foot (more than a tenth of a leg length
        ahead, where it would already have struck).  Mid-stance scuffing is allowed, as in
        the dynamics (see :func:`hybridgait.models._legs.validate_state`).
        """
        th1, th2, th3 = float(x[0]), float(x[1]), float(x[2])
        if not abs(th1) < math.pi / 2:
            raise ValueError(f"{name}: the stance angle th1 must be in (-pi/2, pi/2) rad (hip above "
                             f"the slope), got {th1!r}")
        if th3 - th2 > 1e-9:
            raise ValueError(f"{name}: the swing knee is past its stop (th3 - th2 = {th3 - th2:.3g} > 0 "
                             "rad); start a step with the knee straight or flexed, th3 <= th2")
        # swing_foot(x) without the arrays: every step map pays for this check.
        foot = self._f("unlocked_points")([th1, th2, th3], self.p)[6:8]
        if foot[0] > 0.1 * self.l1 and foot[1] < -1e-9 * self.l1:
            raise ValueError(f"{name}: the swing foot starts below the ground in front of the stance "
                             f"foot (height {foot[1]:.3g} a1); start a step just after heel strike, "
                             "e.g. th2 = th3 = -th1")

    def default_guess(self) -> np.ndarray:
        """Start-of-step state near the stable gait, found by walking.

        Compass-gait-like starts (half inter-leg angle ``f gamma^(1/3)``, stance rate
        ``-s`` times it, the straight swing leg at ``r`` times the stance rate) are tried
        in a fixed order; the first that walks :data:`GUESS_TRIAL_STEPS` steps is walked
        on for up to :data:`GUESS_WALK_STEPS` steps.  A stable gait attracts it, so the
        state returned lies in the Newton basin of the stable (long-period) cycle and
        away from the unstable short-period one.  If no start walks, the first start is
        returned (Newton then reports why it fails).
        """
        from ..analysis.step_map import step_map

        c = abs(self.gamma) ** (1.0 / 3.0)
        starts = [np.array([f * c, -f * c, -f * c, -s * f * c, -r * s * f * c, -r * s * f * c])
                  for f in (0.8, 0.7) for s in (1.0, 1.1, 0.9, 1.2) for r in (0.3, 0.1)]
        for x0 in starts:
            x, walked = x0, 0
            while walked < GUESS_WALK_STEPS:
                r = step_map(self, x)
                if not r.success:
                    break
                walked += 1
                if np.max(np.abs(r.state - x)) < GUESS_SETTLED:
                    return r.state
                x = r.state
            if walked >= GUESS_TRIAL_STEPS:
                return x
        return starts[0]
