"""A compass gait with unequal legs: its step map is a stride of two footfalls.

The compass gait of Goswami, Thuilot and Espiau (1996) whose two legs may differ in
mass and in the location of their mass (a prosthetic or braced leg, a load on one
side), at equal leg lengths.  Because the legs swap roles at every heel strike, one
footfall does not return the walker to the same dynamics: the periodic object is a
*stride*, leg 1 in stance, heel strike of leg 2, leg 2 in stance, heel strike of
leg 1.  The step map of this model is that stride, and everything built on step maps
(limit cycles, multipliers, continuation, sweeps, basins) works on strides.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hybrid import HybridSystem, Phase, Transition
from . import _legs
from ._generated import asymmetric_compass_gait as gen
from .base import check_positive, check_slope
from .compass_gait import CompassGait

__all__ = ["AsymmetricCompassGait", "StrideSteps"]

#: Phase names: which physical leg is on the ground.
PHASES = ("stance_1", "stance_2")


@dataclass(frozen=True)
class StrideSteps:
    """The two footfalls of a stride.

    Attributes
    ----------
    step_times, step_lengths : tuple of float
        Entry ``i`` is the step with leg ``i + 1`` in stance: its duration (s) and the
        distance along the slope between the feet at the heel strike that ends it (m).
    """

    step_times: tuple
    step_lengths: tuple

    @property
    def time_asymmetry(self) -> float:
        """``(T1 - T2) / (T1 + T2)``: 0 for a symmetric gait."""
        t1, t2 = self.step_times
        return (t1 - t2) / (t1 + t2)

    @property
    def length_asymmetry(self) -> float:
        """``(L1 - L2) / (L1 + L2)``: 0 for a symmetric gait."""
        l1, l2 = self.step_lengths
        return (l1 - l2) / (l1 + l2)


@dataclass(frozen=True)
class AsymmetricCompassGait(_legs.PointFootWalker):
    """Compass gait whose legs differ in mass and mass location (equal lengths).

    Parameters (SI units; defaults: the symmetric walker of Goswami et al. 1996)
    ----------
    mH : float
        Hip mass, kg (10).
    m1, m2 : float
        Mass of leg 1 and of leg 2, kg (5, 5), each a point on its leg.
    a1, a2 : float
        Distance of that point from the leg's foot, m (0.5, 0.5); in ``(0, l)``.
    l : float
        Length of both legs, m (1).
    gamma : float
        Slope, rad (3 degrees).
    g : float
        Gravity, m/s^2 (9.81).

    State ``(th_st, th_sw, dth_st, dth_sw)`` as for
    :class:`~hybridgait.models.CompassGait`: by role, the stance leg first.  Phases
    ``"stance_1"`` (leg 1 on the ground) and ``"stance_2"``.  A step map starts just
    after leg 1's heel strike, in ``"stance_1"``, and ends at leg 1's next heel
    strike: one stride.  So ``StepResult.step_time`` and ``LimitCycle.step_time`` are
    the stride time, ``step_length`` the stride length (both steps), ``speed`` the
    walking speed, and a period-one cycle is a stride-periodic gait (with equal legs,
    the symmetric gait and the period-two gaits of the compass gait both are).
    :meth:`stride_steps` splits a stride into its two steps.

    Equal leg lengths keep the heel-strike guard, the scuff rule and the Poincaré
    section of the compass gait (``th_sw = -th_st`` after heel strike); unequal
    lengths are not modelled.
    """

    mH: float = 10.0  # kg, hip mass; Goswami et al. 1996
    m1: float = 5.0  # kg, leg 1 mass; Goswami et al. 1996
    a1: float = 0.5  # m, leg 1 mass from its foot; Goswami et al. 1996
    m2: float = 5.0  # kg, leg 2 mass; Goswami et al. 1996
    a2: float = 0.5  # m, leg 2 mass from its foot; Goswami et al. 1996
    l: float = 1.0  # m, leg length; Goswami et al. 1996
    gamma: float = math.radians(3.0)  # rad, slope; Goswami et al. 1996 (Fig. 5)
    g: float = 9.81  # m/s^2

    _gen = gen
    length_fields = ("a1", "a2", "l")

    def __post_init__(self):
        check_positive("mH", self.mH, "kg")
        check_positive("m1", self.m1, "kg")
        check_positive("m2", self.m2, "kg")
        check_positive("l", self.l, "m")
        for name in ("a1", "a2"):
            a = getattr(self, name)
            check_positive(name, a, "m")
            if not a < self.l:
                raise ValueError(f"{name} must be in (0, l) = (0, {self.l!r}) m (the leg's mass lies "
                                 f"on the leg), got {a!r}")
        check_positive("g", self.g, "m/s^2")
        check_slope("gamma", self.gamma)

    @classmethod
    def from_compass_gait(cls, model, **leg2) -> "AsymmetricCompassGait":
        """The :class:`~hybridgait.models.CompassGait` ``model`` with both legs as its
        legs, then ``leg2`` changes (``m2=``, ``a2=``) applied to leg 2."""
        if not isinstance(model, CompassGait):
            raise ValueError(f"from_compass_gait needs a CompassGait, got {type(model).__name__}")
        base = cls(mH=model.mH, m1=model.m, a1=model.a, m2=model.m, a2=model.a,
                   l=model.a + model.b, gamma=model.gamma, g=model.g)
        bad = sorted(set(leg2) - {"m2", "a2"})
        if bad:
            raise ValueError(f"from_compass_gait changes leg 2 only (m2, a2), got {bad}")
        return base.with_params(**leg2)

    @property
    def leg_length(self) -> float:
        return self.l

    @property
    def symmetric(self) -> bool:
        """True if the two legs are equal (then a stride is two compass-gait steps)."""
        return self.m1 == self.m2 and self.a1 == self.a2

    def p_stance(self, leg) -> tuple:
        """Parameters in the generated module's order with leg ``leg`` (1 or 2) in stance."""
        if leg == 1:
            return (self.mH, self.m1, self.a1, self.m2, self.a2, self.l, self.g, self.gamma)
        if leg == 2:
            return (self.mH, self.m2, self.a2, self.m1, self.a1, self.l, self.g, self.gamma)
        raise ValueError(f"leg must be 1 or 2, got {leg!r}")

    @property
    def p(self) -> tuple:
        """Parameters with leg 1 in stance (the phase a stride starts in)."""
        return self.p_stance(1)

    @property
    def max_step_time(self) -> float:
        # Two steps of the compass gait's limit.
        return 40.0 * math.sqrt(self.l / self.g)

    # -- physics ------------------------------------------------------------------
    def energy(self, x, stance=1) -> float:
        """Total mechanical energy of a state with leg ``stance`` on the ground (J;
        potential zero on the slope through the stance foot)."""
        T, V = gen.energy(list(map(float, x)), self.p_stance(stance))
        return T + V

    def energy_terms(self, x, phase="stance_1") -> tuple:
        """``(T, V)`` (J) of a state in phase ``"stance_1"`` or ``"stance_2"`` (None:
        leg 1 on the ground)."""
        if phase not in (None,) + PHASES:
            raise ValueError(f"phase must be one of {PHASES}, got {phase!r}")
        T, V = gen.energy(list(map(float, x)), self.p_stance(2 if phase == "stance_2" else 1))
        return float(T), float(V)

    @property
    def weight(self) -> float:
        """``(mH + m1 + m2) g``, N."""
        return (self.mH + self.m1 + self.m2) * self.g

    def heel_strike(self, x_minus, stance=1):
        """Heel strike ending the step of leg ``stance``: plastic impact with the
        masses in their pre-impact roles, then relabelling (see
        :meth:`CompassGait.heel_strike <hybridgait.models.CompassGait.heel_strike>`)."""
        return _legs.plastic_heel_strike(gen, self.p_stance(stance), x_minus)

    def heel_strike_jacobian(self, x_minus, stance=1) -> np.ndarray:
        """``d x+ / d x-`` (4 x 4) of :meth:`heel_strike`."""
        return _legs.plastic_heel_strike_jacobian(gen, self.p_stance(stance), x_minus)

    def stride_steps(self, result) -> StrideSteps:
        """The two steps of a stride: a :class:`~hybridgait.StepResult` (or the first
        stride of a :class:`~hybridgait.LimitCycle`, ``cycle.steps[0]``)."""
        steps = getattr(result, "steps", None)
        if steps is not None:  # a LimitCycle
            result = steps[0]
        falls = [i for i in result.impacts if i.footfall]
        if not result.success or len(falls) != 2:
            raise ValueError(f"stride_steps needs a completed stride (two heel strikes), got "
                             f"status {result.status!r} with {len(falls)} footfall(s)")
        t_mid = falls[0].t
        t_start = falls[1].t - result.step_time
        return StrideSteps((t_mid - t_start, falls[1].t - t_mid),
                           tuple(self.step_length(i.state_minus) for i in falls))

    def default_guess(self) -> np.ndarray:
        """Start-of-stride state at the symmetric walker's stable gait (3 degrees),
        rescaled to this walker's size (rates times sqrt(g / l))."""
        w = math.sqrt(self.g / self.l)
        return np.array([0.271, -0.271, -0.3488 * w, -0.1205 * w])

    def _build_hybrid(self, ground=0.0):
        phases, transitions = {}, []
        for leg, name in zip((1, 2), PHASES):
            p = self.p_stance(leg)
            guards = (_legs.footfall_guard(gen, p, ground),) + _legs.fall_guards()
            phases[name] = Phase(name, _legs.STATE, (lambda t, x, p=p: gen.rhs(t, x.tolist(), p)),
                                 guards=guards,
                                 jacobian=(lambda t, x, p=p: gen.rhs_jacobian(t, x.tolist(), p)))
            transitions.append(Transition(
                name, "heel_strike", PHASES[2 - leg],
                (lambda t, x, leg=leg: self.heel_strike(x, leg)),
                ends_step=(leg == 2), footfall=True,
                reset_jacobian=(lambda t, x, leg=leg: self.heel_strike_jacobian(x, leg))))
        # A stride ends with leg 1's footfall (leg 1 back in stance): its trailing foot
        # is leg 2's, and the legs are equally long.
        return HybridSystem(_legs.STATE, phases, tuple(transitions), "stance_1",
                            _legs.section(gen, self.p_stance(1), ground))
