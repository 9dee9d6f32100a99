"""The simplest walking model of Garcia, Chatterjee, Ruina and Coleman (1998)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hybrid import ResetResult
from . import _legs
from ._generated import simplest_walker as gen
from .base import check_slope

__all__ = ["SimplestWalker"]


@dataclass(frozen=True)
class SimplestWalker(_legs.PointFootWalker):
    """The heavy-hip, point-foot limit of the compass gait (Garcia et al. 1998).

    Lengths are in units of the leg length ``l`` and time in units of
    ``sqrt(l/g)``; energies in units of ``M g l`` (hip mass ``M``); impulses per
    unit ``M sqrt(g l)``.  The only parameter is the slope.

    Parameters
    ----------
    gamma : float
        Slope, rad (0.009: the fixed point tabulated by Garcia et al. 1998).

    State ``(th_st, th_sw, dth_st, dth_sw)``, absolute leg angles from the slope
    normal (the library convention).  Garcia's stance angle is ``theta = th_st``
    and his swing angle ``phi = th_st - th_sw`` (see :meth:`to_garcia`).
    """

    gamma: float = 0.009  # rad; Garcia et al. 1998, fixed point of their Table/eq. (7)

    _gen = gen
    length_fields = ()
    time_unit = "sqrt(l/g)"
    length_unit = "l"
    energy_unit = "M g l"
    force_unit = "M g"

    #: The hip mass in units of ``M g`` (the feet are massless in the limit).
    weight = 1.0

    def __post_init__(self):
        check_slope("gamma", self.gamma)

    @property
    def p(self) -> tuple:
        return (self.gamma,)

    @property
    def max_step_time(self) -> float:
        return 20.0

    def scaled(self, k):
        raise ValueError("SimplestWalker is dimensionless (lengths in units of l): scaling leaves "
                         "it unchanged; scale results by l and sqrt(l/g) instead")

    @staticmethod
    def to_garcia(x) -> np.ndarray:
        """Convert ``(th_st, th_sw, dth_st, dth_sw)`` to Garcia's ``(theta, phi, dtheta, dphi)``."""
        x = np.asarray(x, float)
        return np.array([x[0], x[0] - x[1], x[2], x[2] - x[3]])

    @staticmethod
    def from_garcia(y) -> np.ndarray:
        """Inverse of :meth:`to_garcia`."""
        y = np.asarray(y, float)
        return np.array([y[0], y[0] - y[1], y[2], y[2] - y[3]])

    def step_length(self, x_minus) -> float:
        """Distance between the feet at heel strike, in units of l."""
        return float(math.sin(x_minus[1]) - math.sin(x_minus[0]))

    def heel_strike(self, x_minus) -> ResetResult:
        """Heel strike from the eps -> 0 limit of the momentum balances.

        The impulse reported is the change of the hip's velocity (per unit hip
        mass, slope frame), the only momentum that changes in the limit.
        """
        th_st, th_sw, dth_st, dth_sw = map(float, x_minus)
        A = gen.momentum_impact([th_st, th_sw], self.p)
        d_st = A[0] * dth_st + A[1] * dth_sw
        d_sw = A[2] * dth_st + A[3] * dth_sw
        post = np.array([th_sw, th_st, d_st, d_sw])
        # v_plus - v_minus with v_minus = dth_st (-cos th_st, -sin th_st) and
        # v_plus = d_st (-cos th_sw, -sin th_sw), in floats (the same operations as on arrays)
        impulse = np.array([d_st * -math.cos(th_sw) - dth_st * -math.cos(th_st),
                            d_st * -math.sin(th_sw) - dth_st * -math.sin(th_st)])
        ok = impulse[1] > 0
        return ResetResult(post, impulse, ok, "" if ok else "heel-strike impulse would pull the foot")

    def heel_strike_jacobian(self, x_minus) -> np.ndarray:
        """``d x+ / d x-`` (4 x 4) of :meth:`heel_strike` from the generated ``dA/dq``."""
        th_st, th_sw, dth_st, dth_sw = map(float, x_minus)
        A = np.array(gen.momentum_impact([th_st, th_sw], self.p)).reshape(2, 2)
        dA = np.array(gen.momentum_impact_dq([th_st, th_sw], self.p)).reshape(2, 2, 2)
        dq = np.array([dth_st, dth_sw])
        out = np.zeros((4, 4))
        out[0, 1] = out[1, 0] = 1.0
        out[2:, :2] = np.einsum("ijk,j->ik", dA, dq)  # dA[i, j, k] = d A_ij / d q_k
        out[2:, 2:] = A
        return out

    def default_guess(self) -> np.ndarray:
        """The long-period gait from Garcia's small-slope scaling ``theta* ~ 0.96 gamma^(1/3)``.

        The coefficient 0.96 (for both the angle and its rate) is the ratio
        ``theta*/gamma^(1/3)`` of the tabulated fixed point at gamma = 0.009; Newton
        from there lands on the stable long-period gait, not the short-period one
        (whose angle scales like gamma).
        """
        s = 0.96 * abs(self.gamma) ** (1.0 / 3.0)
        th, dth = s, -s
        return np.array([th, -th, dth, dth * math.cos(2 * th)])
