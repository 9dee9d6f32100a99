"""The compass gait of Goswami, Thuilot and Espiau (1996)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hybrid import ResetResult
from . import _legs
from ._generated import compass_gait as gen
from .base import check_positive, check_slope

__all__ = ["CompassGait"]


@dataclass(frozen=True)
class CompassGait(_legs.PointFootWalker):
    """Compass-gait walker: two straight legs with point feet on a slope.

    Parameters (SI units; defaults are Goswami, Thuilot & Espiau 1996, INRIA RR-2996)
    ----------
    mH : float
        Hip mass, kg (10).
    m : float
        Mass of each leg, kg (5), a point at ``a`` from the foot and ``b`` from the hip.
    a, b : float
        Distances of the leg mass from the foot and from the hip, m (0.5, 0.5).
    gamma : float
        Slope, rad (3 degrees).
    g : float
        Gravity, m/s^2 (9.81).

    State ``(th_st, th_sw, dth_st, dth_sw)``: leg angles (rad) from the slope
    normal, counter-clockwise, foot-to-hip direction; rates in rad/s.  A step starts
    just after heel strike.  Impulses are ``(tangential, normal)`` at the new stance
    foot in N s.
    """

    mH: float = 10.0  # kg, hip mass; Goswami et al. 1996
    m: float = 5.0  # kg, leg mass; Goswami et al. 1996
    a: float = 0.5  # m, leg mass from the foot; Goswami et al. 1996
    b: float = 0.5  # m, leg mass from the hip; Goswami et al. 1996
    gamma: float = math.radians(3.0)  # rad, slope; Goswami et al. 1996 (Fig. 5)
    g: float = 9.81  # m/s^2

    _gen = gen
    length_fields = ("a", "b")

    def __post_init__(self):
        check_positive("mH", self.mH, "kg")
        check_positive("m", self.m, "kg")
        check_positive("a", self.a, "m")
        check_positive("b", self.b, "m")
        check_positive("g", self.g, "m/s^2")
        check_slope("gamma", self.gamma)

    @classmethod
    def from_dimensionless(cls, mu, beta, *, gamma=math.radians(3.0), l=1.0, m=5.0, g=9.81):
        """Build from ``mu = mH/m`` and ``beta = b/a`` with leg length ``l`` (m) and leg mass ``m``."""
        check_positive("mu", mu)
        check_positive("beta", beta)
        check_positive("l", l, "m")
        a = l / (1.0 + beta)
        return cls(mH=mu * m, m=m, a=a, b=l - a, gamma=gamma, g=g)

    @property
    def mu(self) -> float:
        return self.mH / self.m

    @property
    def beta(self) -> float:
        return self.b / self.a

    @property
    def weight(self) -> float:
        """``(mH + 2 m) g``, N."""
        return (self.mH + 2.0 * self.m) * self.g

    @property
    def leg_length(self) -> float:
        return self.a + self.b

    @property
    def p(self) -> tuple:
        """Parameters in the generated module's order."""
        return (self.mH, self.m, self.a, self.b, self.g, self.gamma)

    @property
    def max_step_time(self) -> float:
        return 20.0 * math.sqrt(self.leg_length / self.g)

    # -- physics ------------------------------------------------------------------
    def heel_strike(self, x_minus) -> ResetResult:
        """Plastic impact of the swing foot, then relabelling of the legs.

        The floating-base impact equations are solved with the old stance foot
        free; the trailing foot must then leave the ground (positive normal
        velocity) and the impulse must push (positive normal component).
        """
        return _legs.plastic_heel_strike(gen, self.p, x_minus)

    def heel_strike_jacobian(self, x_minus) -> np.ndarray:
        """``d x+ / d x-`` (4 x 4) of :meth:`heel_strike`, from the generated
        derivatives of the impact matrices (the KKT solve differentiated)."""
        return _legs.plastic_heel_strike_jacobian(gen, self.p, x_minus)

    def default_guess(self) -> np.ndarray:
        """Start-of-step state at the stable gait of the default walker (3 degrees),
        rescaled to this walker's size by Table 3 (rates times sqrt(g / l))."""
        w = math.sqrt(self.g / self.leg_length)
        return np.array([0.271, -0.271, -0.3488 * w, -0.1205 * w])
