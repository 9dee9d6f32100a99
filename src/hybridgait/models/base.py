"""Shared machinery of walker models: validation, parameter changes, scaling."""
from __future__ import annotations

import dataclasses
import math
from functools import cached_property

import numpy as np

from ..hybrid.model import Guard, Section

__all__ = ["Walker", "check_positive", "check_nonnegative", "check_slope", "check_finite",
           "landing_guard", "ground_section"]


def check_finite(name, value):
    if not isinstance(value, (int, float, np.integer, np.floating)) or isinstance(value, bool):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")


def check_positive(name, value, unit=""):
    check_finite(name, value)
    if not value > 0:
        raise ValueError(f"{name} must be > 0{' ' + unit if unit else ''}, got {value!r}")


def check_nonnegative(name, value, unit=""):
    check_finite(name, value)
    if not value >= 0:
        raise ValueError(f"{name} must be >= 0{' ' + unit if unit else ''}, got {value!r}")


def check_slope(name, value):
    check_finite(name, value)
    if not -math.pi / 2 < value < math.pi / 2:
        raise ValueError(f"{name} must be in (-pi/2, pi/2) rad, got {value!r}")


def landing_guard(name, foot, ground, reason, kind="transition"):
    """A footfall on ground ``ground`` above the slope line (along its normal, model
    length units): ``foot(x) -> (x_f, y_f)``, the foot's position in the slope frame
    with the stance foot at the origin, falls through ``y_f = ground`` in front of the
    stance foot (``x_f > 0``; behind it the crossing is scuffing, ignored as on the
    slope).  At ``ground = 0`` the models use their factored heel-strike guards instead
    (exactly zero right after an impact); offset, this guard is not zero there.
    """
    return Guard(name, lambda t, x: foot(x)[1] - ground, direction=-1, kind=kind,
                 armed=lambda t, x: foot(x)[0] > 0.0, reason=reason)


def ground_section(section, trailing_foot, dependents, ground):
    """The Poincaré section of a step that landed on ground ``ground`` above the slope
    line through the old stance foot (along its normal, model length units).

    Right after that footfall the trailing foot (the old stance foot, now the swing
    foot) lies ``ground`` *below* the new stance foot: the post-impact states satisfy
    ``trailing_foot(x)[1] = -ground`` with ``trailing_foot(x)[0] < 0`` instead of the
    slope section's constraint.  The coordinates are the slope section's (``reduce``
    is ``section.reduce``); ``lift(z)`` starts from ``section.lift(z)`` and moves the
    state entries ``dependents`` together (the coordinates ``reduce`` drops, which
    the slope section ties to the others) until the trailing foot is on its level,
    behind the stance foot, to rounding: Newton's method (central-difference
    derivative) from the slope section's configuration, within half a turn of it;
    where that fails or lands in front (the foot starting beside or ahead of the
    stance foot, where its height is stationary or has roots in front), a march of
    the foot backwards through half a turn, in steps of 0.1 rad, to the first
    crossing of its level behind the stance foot, refined by Brent's method.  Where no
    such configuration exists within that half turn (a step up with the stance leg
    too close to the normal, or ahead of it), ``lift`` returns NaN.  ``ground = 0`` is
    ``section`` itself.

    ``trailing_foot(x) -> (x_f, y_f)``: the swing foot's position in the slope frame,
    stance foot at the origin (model length units), from the generated kinematics.
    """
    if ground == 0:
        return section
    idx = list(dependents)
    ground = float(ground)
    tol = 1e-12 * (1.0 + abs(ground))

    class Trial:
        """``x0`` with its dependents turned by ``phi``, in one reused buffer."""

        def __init__(self, x0):
            self.x0, self.y = x0, x0.copy()

        def foot(self, phi):
            for k in idx:
                self.y[k] = self.x0[k] + phi
            return trailing_foot(self.y)

        def level(self, phi):  # height of the trailing foot above its level
            return self.foot(phi)[1] + ground

        def on_level(self, phi):  # a footfall's root: on the level, behind the stance foot
            x_f, y_f = self.foot(phi)
            return abs(y_f + ground) <= tol and x_f < 0.0

    def newton(t, h=1e-6):
        phi = 0.0
        f = t.level(phi)
        for _ in range(40):
            slope = (t.level(phi + h) - t.level(phi - h)) / (2 * h)
            if not (math.isfinite(f) and math.isfinite(slope)) or slope == 0.0:
                return None
            step = f / slope
            phi -= step
            if not abs(phi) <= math.pi:  # a flat start throws Newton turns away: the scan's case
                return None
            f = t.level(phi)
            if abs(step) <= 1e-15 * (1.0 + abs(phi)):
                break
        return phi if t.on_level(phi) else None

    def scan(t, dphi=0.1, reach=math.pi):
        # Newton fails or lands in front where the slope section's configuration is
        # far from the footfall (a trailing foot beside or in front of the stance foot:
        # the level's height has a minimum there, and roots in front).  March the foot
        # backwards through half a turn and take the first crossing of its level
        # behind the stance foot, bracketed.
        from scipy.optimize import brentq

        back = -1.0 if t.foot(1e-6)[0] - t.foot(-1e-6)[0] > 0 else 1.0
        a, fa = 0.0, t.level(0.0)
        for k in range(1, int(round(reach / dphi)) + 1):
            b = back * k * dphi
            fb = t.level(b)
            if not (math.isfinite(fa) and math.isfinite(fb)):
                return None
            if fa * fb < 0.0 or fb == 0.0:
                phi = b if fb == 0.0 else brentq(t.level, a, b, xtol=1e-15, rtol=1e-15)
                if t.on_level(phi):
                    return phi
            a, fa = b, fb
        return None

    def lift(z):
        t = Trial(np.asarray(section.lift(z), dtype=float))
        phi = newton(t)
        phi = scan(t) if phi is None else phi
        if phi is None:
            return np.full(t.x0.shape, np.nan)
        t.foot(phi)
        return t.y.copy()

    return Section(section.names, section.reduce, lift)


class Walker:
    """Mixin for frozen parameter dataclasses that describe a walker.

    Subclasses define ``state_names``, ``_build_hybrid()``, ``step_length(x_minus)``,
    ``default_guess()`` and ``length_fields`` (the parameters that are lengths,
    for :meth:`scaled`).
    """

    state_names: tuple = ()
    length_fields: tuple = ()
    #: State entries that are angles measured from the slope normal (all the passive
    #: walkers' absolute link angles); empty for a model whose state is not tied to a
    #: slope.  :meth:`on_ramp` and the terrain analysis use it.
    slope_angles: tuple = ()
    #: A passive walker powered by its slope ``gamma`` alone: its impacts dissipate
    #: energy that only a downhill slope restores, so no gait exists for ``gamma <= 0``
    #: (``find_limit_cycle`` says so instead of converging to a vanishing shuffle, and
    #: continuation stops there).  Ramps of any slope remain valid for single steps
    #: (terrain).
    slope_powered: bool = False
    #: :meth:`hybrid_on_ground` can move the landing ground off the slope line (the
    #: model's ``_build_hybrid`` takes ``ground``).
    offset_ground: bool = False
    time_unit = "s"
    length_unit = "m"
    #: Units of :meth:`energy_terms` and of :attr:`weight` (normalized walkers override).
    energy_unit = "J"
    force_unit = "N"

    def with_params(self, **changes):
        """A new model with some parameters changed (the model itself is immutable)."""
        names = {f.name for f in dataclasses.fields(self)}
        bad = sorted(set(changes) - names)
        if bad:
            raise ValueError(f"unknown parameter(s) {bad}; {type(self).__name__} has {sorted(names)}")
        return dataclasses.replace(self, **changes)

    def scaled(self, k):
        """The same walker with every length multiplied by ``k`` (Goswami et al. 1996, Table 3
        of Roa et al. 2007): angles are unchanged, rates scale by ``1/sqrt(k)``, step length by
        ``k``, step time and speed by ``sqrt(k)``."""
        check_positive("k", k)
        return self.with_params(**{f: getattr(self, f) * k for f in self.length_fields})

    def on_ramp(self, x, dgamma) -> np.ndarray:
        """The state ``x`` (angles from the normal of this walker's slope ``gamma``)
        described from the normal of a ramp ``dgamma`` rad steeper, through the stance
        foot: the same configuration and velocities.

        The angles in :attr:`slope_angles` gain ``dgamma`` (angles are counter-clockwise
        and the walker moves downhill, so a steeper ramp's normal is turned clockwise);
        rates are unchanged.  ``on_ramp(on_ramp(x, d), -d)`` is ``x``, and the energy
        of ``x`` on slope ``gamma`` equals that of ``on_ramp(x, d)`` on ``gamma + d``.
        """
        if not self.slope_angles:
            raise ValueError(f"{type(self).__name__} has no state angles measured from a slope "
                             "normal: it cannot be put on a ramp of another slope")
        check_finite("dgamma", dgamma)
        y = np.array(x, dtype=float)
        y[[self.state_names.index(n) for n in self.slope_angles]] += dgamma
        return y

    @property
    def params(self) -> dict:
        """Parameters as a dict (name -> value)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __getstate__(self):
        # The cached hybrid system holds closures over generated functions: drop it so
        # models (and the results that carry them) pickle for process pools; it is
        # rebuilt on first use.
        state = dict(self.__dict__)
        state.pop("hybrid", None)
        return state

    @cached_property
    def hybrid(self):
        """The passive :class:`~hybridgait.hybrid.HybridSystem` of this walker (cached)."""
        return self._build_hybrid()

    def hybrid_system(self, *, controller=None, disturbances=()):
        """The hybrid system, closed by ``controller`` for actuated models."""
        if controller is not None or disturbances:
            raise ValueError(f"{type(self).__name__} is passive: it takes no controller or disturbances")
        return self.hybrid

    def hybrid_on_ground(self, ground):
        """The passive hybrid system of a step whose swing foot lands on ground
        ``ground`` above the slope line through the stance foot (measured along the
        slope normal, model length units; negative: a step down).

        ``ground = 0`` is :attr:`hybrid` itself.  Otherwise the footfall guards fire
        when the swing foot, in front of the stance foot, comes down through the
        offset ground (:func:`landing_guard`); the dynamics, the impact map and the
        falls are unchanged, the ground is treated as a flat level whose edge is
        never touched.  Its ``section`` holds the states right after such a footfall
        (:func:`ground_section`: the trailing foot ``ground`` below the stance foot),
        in the slope section's coordinates.  Used by the terrain analysis
        (:func:`~hybridgait.analysis.terrain_step` with ``height``); raises
        ``ValueError`` for a model whose footfalls cannot be offset.
        """
        check_finite("ground", ground)
        if ground == 0:
            return self.hybrid
        if not self.offset_ground:
            raise ValueError(f"{type(self).__name__} cannot land on offset ground (floor heights "
                             "need a passive slope walker)")
        return self._build_hybrid(ground=float(ground))

    @property
    def max_step_time(self) -> float:
        """Time limit of one step before the status becomes ``"no_impact"``."""
        return 20.0

    def energy_terms(self, x, phase=None) -> tuple:
        """``(T, V)``: kinetic and potential energy of a full-layout state in phase
        ``phase`` (:attr:`energy_unit`), the potential zero at the stance foot's height.
        Used by :func:`~hybridgait.analysis.energy_budget`."""
        raise NotImplementedError(f"{type(self).__name__} does not define energy_terms")

    def energy(self, x) -> float:
        """Total mechanical energy ``T + V`` of a state (:attr:`energy_unit`)."""
        T, V = self.energy_terms(x)
        return T + V

    @property
    def weight(self) -> float:
        """Weight of the whole walker, ``M g`` (:attr:`force_unit`): the potential energy
        changes by ``weight * dh`` when the walker rises by ``dh``."""
        raise NotImplementedError(f"{type(self).__name__} does not define its weight")

    def _build_hybrid(self):  # pragma: no cover - abstract
        raise NotImplementedError
