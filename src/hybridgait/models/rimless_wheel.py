"""The rimless wheel (McGeer 1990; Coleman 1998; Tedrake, Underactuated Robotics)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hybrid import Guard, HybridSystem, Phase, ResetResult, Section, Transition
from ..hybrid.impacts import plastic_impact, plastic_impact_jacobian
from ._generated import rimless_wheel as gen
from .base import Walker, check_nonnegative, check_positive, check_slope, ground_section, landing_guard

__all__ = ["RimlessWheel"]


@dataclass(frozen=True)
class RimlessWheel(Walker):
    """A hub with massless spokes rolling down a slope.

    Parameters
    ----------
    alpha : float
        Half the angle between neighbouring spokes, rad (pi/8: eight spokes).
    l : float
        Spoke length, m (1).
    gamma : float
        Slope, rad (0.08).
    m : float
        Hub mass, kg (1).
    I : float
        Central moment of inertia of the hub, kg m^2 (0: a point mass, the closed-form case).
    g : float
        m/s^2 (9.81).

    State ``(th, dth)``: the stance spoke's angle from the slope normal (foot to
    hub, counter-clockwise) and its rate.  A step runs from ``th = alpha`` to
    ``th = -alpha``.
    """

    alpha: float = math.pi / 8  # rad, eight spokes
    l: float = 1.0  # m
    gamma: float = 0.08  # rad
    m: float = 1.0  # kg
    I: float = 0.0  # kg m^2 (point-mass hub)
    g: float = 9.81  # m/s^2

    state_names = ("th", "dth")
    slope_angles = ("th",)
    slope_powered = True
    offset_ground = True
    length_fields = ("l",)
    links = (("stance_foot", "hub"), ("hub", "front_foot"))

    def __post_init__(self):
        check_positive("alpha", self.alpha, "rad")
        if not self.alpha < math.pi / 2:
            raise ValueError(f"alpha must be in (0, pi/2) rad, got {self.alpha!r}")
        check_positive("l", self.l, "m")
        check_positive("m", self.m, "kg")
        check_nonnegative("I", self.I, "kg m^2")
        check_positive("g", self.g, "m/s^2")
        check_slope("gamma", self.gamma)

    def scaled(self, k):
        check_positive("k", k)
        return self.with_params(l=self.l * k, I=self.I * k * k)

    @property
    def p(self) -> tuple:
        return (self.m, self.I, self.l, self.g, self.gamma, self.alpha)

    @property
    def max_step_time(self) -> float:
        return 50.0 * math.sqrt(self.l / self.g)

    def energy_terms(self, x, phase=None) -> tuple:
        """``(T, V)``, J (``V = 0`` on the slope through the stance foot)."""
        T, V = gen.energy(list(map(float, x)), self.p)
        return float(T), float(V)

    @property
    def weight(self) -> float:
        """``m g``, N."""
        return self.m * self.g

    def points(self, x) -> dict:
        c = gen.points(list(map(float, x[:1])), self.p)
        return {name: np.array(c[2 * i: 2 * i + 2]) for i, name in enumerate(gen.POINTS)}

    def step_length(self, x_minus) -> float:
        """Distance along the slope from the stance foot to the front foot at the strike,
        ``2 l sin(alpha) cos(th + alpha)``: ``2 l sin(alpha)`` on the slope (``th =
        -alpha``), less on a floor step (the tip lands at another ``th``)."""
        return 2.0 * self.l * math.sin(self.alpha) * math.cos(float(x_minus[0]) + self.alpha)

    def spoke_strike(self, x_minus) -> ResetResult:
        """Plastic impact of the front spoke; the new stance spoke is at ``th + 2 alpha``."""
        q = [float(x_minus[0])]
        out = gen.impact_spoke(q, self.p)
        Me = np.array(out[:9]).reshape(3, 3)
        J = np.array(out[9:]).reshape(2, 3)
        dq_plus, impulse = plastic_impact(Me, J, np.array([x_minus[1], 0.0, 0.0]))
        post = np.array([q[0] + 2 * self.alpha, dq_plus[0]])
        ok = impulse[1] > 0
        return ResetResult(post, impulse, ok, "" if ok else "impulse would pull the spoke")

    def spoke_strike_jacobian(self, x_minus) -> np.ndarray:
        """``d x+ / d x-`` (2 x 2) of :meth:`spoke_strike` (generated ``dMe/dq``, ``dJ/dq``)."""
        q = [float(x_minus[0])]
        out = gen.impact_spoke(q, self.p)
        Me = np.array(out[:9]).reshape(3, 3)
        J = np.array(out[9:]).reshape(2, 3)
        D = np.array(gen.impact_spoke_dq(q, self.p)).reshape(15, 1)
        d_q, d_dq = plastic_impact_jacobian(Me, J, D[:9].T.reshape(1, 3, 3), D[9:].T.reshape(1, 2, 3),
                                            np.array([x_minus[1], 0.0, 0.0]), nv=1)
        return np.array([[1.0, 0.0], [d_q[0, 0], d_dq[0, 0]]])

    def fixed_point_rate(self) -> float:
        """Closed-form post-impact rate (rad/s) of the rolling fixed point; NaN where the
        wheel does not roll steadily.

        With ``J = I + m l^2`` (the moment of inertia about the foot), angular momentum
        about the new foot through the impact gives ``w+ = r w-`` with
        ``r = (I + m l^2 cos 2 alpha) / J``, and energy from ``th = alpha`` to ``-alpha``
        ``w-^2 = w+^2 + 4 (m g l / J) sin(alpha) sin(gamma)``, so
        ``w+ = -r sqrt(4 (m g l / J) sin a sin g / (1 - r^2))`` (for the point-mass hub,
        ``I = 0``: ``r = cos 2 alpha`` and ``m g l / J = g / l``; the multiplier is
        ``r^2``).  The wheel must also get over the top: ``J w+^2 / 2 > m g l (1 -
        cos(alpha - gamma))``.
        """
        a, gam = self.alpha, self.gamma
        J = self.I + self.m * self.l ** 2
        r = (self.I + self.m * self.l ** 2 * math.cos(2 * a)) / J
        k = self.m * self.g * self.l / J  # 1/s^2
        w_minus2 = 4 * k * math.sin(a) * math.sin(gam) / (1 - r * r)
        if not (w_minus2 > 0 and r > 0):
            return float("nan")
        w_plus = -r * math.sqrt(w_minus2)
        if 0.5 * w_plus ** 2 <= k * (1 - math.cos(a - gam)):
            return float("nan")
        return w_plus

    def validate_state(self, x, name="x0"):
        """The stance spoke must be within (-alpha, alpha]: otherwise another spoke is
        already below the ground; at ``th = alpha`` (the rear spoke's tip on the slope)
        the wheel must not roll backward (``dth <= 0``), into the rear spoke."""
        th = float(x[0])
        if not -self.alpha < th <= self.alpha + 1e-12:
            raise ValueError(f"{name}: th must be in (-alpha, alpha] = ({-self.alpha:.6g}, "
                             f"{self.alpha:.6g}] rad (one spoke on the ground), got {th!r}")
        if th >= self.alpha - 1e-12 and float(x[1]) > 0.0:
            raise ValueError(f"{name}: at th = alpha the rear spoke touches the slope; dth must be "
                             f"<= 0 (rolling forward), got {float(x[1])!r} rad/s")

    def _build_hybrid(self, ground=0.0):
        p, a = self.p, self.alpha
        rhs = lambda t, x: gen.rhs(t, x.tolist(), p)  # noqa: E731
        # The front spoke's tip meets the slope when th = -alpha, armed with the tip in
        # front of the stance foot (its x is 2 l sin(alpha) cos(th + alpha)), the rule of
        # the offset level too (right after an impact th = +alpha, far from the guard).
        if ground == 0:
            strike = Guard("heel_strike", lambda t, x: x[0] + a, direction=-1, reason="spoke strike",
                           armed=lambda t, x: math.cos(x[0] + a) > 0.0)
        else:  # the front spoke's tip on the offset ground (Walker.hybrid_on_ground)
            i = 2 * gen.POINTS.index("front_foot")
            strike = landing_guard("heel_strike", lambda x: gen.points([float(x[0])], p)[i:i + 2],
                                   ground, "spoke strike on offset ground")
        back = Guard("fall_backward", lambda t, x: x[1], direction=+1, kind="fall",
                     reason="rolled back (not enough energy to pass over the spoke)")
        # Rolling backward (dth > 0), the rear spoke (at th - 2 alpha) meets the slope at
        # th = +alpha: the wheel falls back onto it.  Armed only while rolling backward,
        # so a step's start at th = alpha (rolling forward) can never fire it.
        rear = Guard("fall_back_rear_spoke", lambda t, x: x[0] - a, direction=+1, kind="fall",
                     armed=lambda t, x: x[1] > 0.0,
                     reason="rolled back onto the rear spoke (rolling uphill)")
        jac = lambda t, x: gen.rhs_jacobian(t, x.tolist(), p)  # noqa: E731
        roll = Phase("roll", self.state_names, rhs, guards=(strike, back, rear), jacobian=jac)
        tr = Transition("roll", "heel_strike", "roll", lambda t, x: self.spoke_strike(x), ends_step=True,
                        reset_jacobian=lambda t, x: self.spoke_strike_jacobian(x))
        sec = Section(("dth",), reduce=lambda x: np.array([x[1]]),
                      lift=lambda z: np.array([a, z[0]]))
        # After a strike on offset ground the rear spoke (at th - 2 alpha, its tip at
        # l (sin(th - 2a) - sin th, cos th - cos(th - 2a))) ends on the old level.
        rear = lambda x: (self.l * (math.sin(x[0] - 2 * a) - math.sin(x[0])),  # noqa: E731
                          self.l * (math.cos(x[0]) - math.cos(x[0] - 2 * a)))
        sec = ground_section(sec, rear, (0,), ground)
        return HybridSystem(self.state_names, {"roll": roll}, (tr,), "roll", sec)

    def default_guess(self) -> np.ndarray:
        w = self.fixed_point_rate()
        if not math.isfinite(w):
            w = -math.sqrt(self.g / self.l)
        return np.array([self.alpha, w])
