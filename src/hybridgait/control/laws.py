"""Auxiliary laws ``v = law(y, dy)`` for the decoupled double integrators ``ddy = v`` (eq. 19).

Each law acts componentwise on vectors of outputs; gains are scalars or one value per
output.  Four interchangeable laws:

* :class:`FiniteTimeLaw` - eq. (20) of Machado et al., the continuous finite-time law of
  Bhat and Bernstein, ``v = -k1 |dy|^a sign(dy) - k2 |y|^(a / (2 - a)) sign(y)``;
* :class:`TwistingLaw` - Levant's discontinuous twisting algorithm,
  ``v = -r1 sign(y) - r2 sign(dy)`` with ``r1 > r2 > 0``;
* :class:`SuperTwistingLaw` - super-twisting on the sliding variable ``sigma = dy + c y``
  (it has one integral state per output);
* :class:`PDLaw` - the linear baseline ``v = -kp y - kd dy``.

Integration of non-smooth laws
------------------------------
``|y|^p sign(y)`` with ``p < 1`` is not Lipschitz at 0 and ``sign`` is discontinuous.
An adaptive explicit solver near ``y = 0`` sees an effective stiffness ``k p |y|^(p-1)``
growing without bound (non-Lipschitz) or a vector field that flips every step
(discontinuous): its step size collapses towards the tolerance-limited chattering
scale.  We integrate every law in continuous time behind a **smoothing layer** of
documented width ``eps`` (``smoothing``, in the units of ``y`` and ``dy``):

    sign(s)         -> s / sqrt(s^2 + eps^2)
    |s|^p sign(s)   -> s (s^2 + eps^2)^((p - 1) / 2)

Both are exact for ``|s| >> eps`` and linear with slope ``eps^(p-1)`` inside the layer,
so the closed loop is Lipschitz (the step map is differentiable, which the Poincare
analysis needs) and an output converges in finite time to the layer and then
exponentially inside it.  The tests check that trajectories converge as ``eps -> 0``
and as the integration tolerance tightens (``tests/control/test_laws.py``).
``smoothing=0`` gives the exact law (allowed for the continuous ones).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FiniteTimeLaw", "TwistingLaw", "SuperTwistingLaw", "PDLaw", "smooth_sign", "smooth_power",
           "smooth_sign_slope", "smooth_power_slope", "LawDerivatives"]


def smooth_sign(s, eps):
    """``s / sqrt(s^2 + eps^2)`` (``sign(s)`` for ``eps = 0``)."""
    s = np.asarray(s, float)
    if eps == 0:
        return np.sign(s)
    return s / np.sqrt(s * s + eps * eps)


def smooth_power(s, p, eps):
    """``s (s^2 + eps^2)^((p - 1) / 2)`` (``|s|^p sign(s)`` for ``eps = 0``)."""
    s = np.asarray(s, float)
    if eps == 0:
        return np.abs(s) ** p * np.sign(s)
    return s * (s * s + eps * eps) ** (0.5 * (p - 1.0))


def smooth_sign_slope(s, eps):
    """``d/ds`` of :func:`smooth_sign`: ``eps^2 / (s^2 + eps^2)^(3/2)`` (needs ``eps > 0``)."""
    s = np.asarray(s, float)
    return eps * eps / (s * s + eps * eps) ** 1.5


def smooth_power_slope(s, p, eps):
    """``d/ds`` of :func:`smooth_power`: ``(p s^2 + eps^2) (s^2 + eps^2)^((p - 3) / 2)``.

    For ``eps = 0`` it is ``p |s|^(p-1)``, infinite at ``s = 0`` for ``p < 1`` (the exact
    law is not differentiable there)."""
    s = np.asarray(s, float)
    if eps == 0:
        with np.errstate(divide="ignore"):
            return p * np.abs(s) ** (p - 1.0)
    r = s * s + eps * eps
    return (p * s * s + eps * eps) * r ** (0.5 * (p - 3.0))


@dataclass(frozen=True)
class LawDerivatives:
    """Diagonal partial derivatives of a componentwise law at ``(y, dy, w)``.

    ``v_y, v_dy, v_w``: ``dv_i/dy_i``, ``dv_i/ddy_i``, ``dv_i/dw_i``; ``r_y, r_dy, r_w``:
    the same for the internal-state rate ``dw/dt`` (empty arrays for stateless laws).
    Used for the exact variational equations of the closed loop: a central difference
    of the vector field across the smoothing layer (width ``eps`` much smaller than the
    difference step) would return a secant slope, not the derivative.
    """

    v_y: np.ndarray
    v_dy: np.ndarray
    v_w: np.ndarray
    r_y: np.ndarray
    r_dy: np.ndarray
    r_w: np.ndarray

    def linearized(self, law, y0, dy0, w0):
        """``(v(y, dy, w), rate(y, dy, w))`` of the law linearized at ``(y0, dy0, w0)``."""
        v0 = np.asarray(law(y0, dy0, w0), float)
        r0 = np.asarray(law.state_rate(y0, dy0, w0), float)

        def lin(y, dy, w):
            dyv, ddv = np.asarray(y) - y0, np.asarray(dy) - dy0
            v = v0 + self.v_y * dyv + self.v_dy * ddv
            r = r0
            if r0.size:
                dwv = np.asarray(w) - w0
                v = v + self.v_w * dwv
                r = r0 + self.r_y * dyv + self.r_dy * ddv + self.r_w * dwv
            return v, r

        return lin


def _stateless(v_y, v_dy):
    e = np.zeros(0)
    return LawDerivatives(np.asarray(v_y, float), np.asarray(v_dy, float), e, e, e, e)


def _gain(name, value, positive=True):
    """A gain as a read-only array of its own (one number, or one per output): the law
    must not change when the caller's array does, since the closed loop is derived
    from it once."""
    try:
        v = np.array(value, float)
    except (TypeError, ValueError):
        v = np.array(np.nan)
    if v.ndim > 1 or v.size == 0 or not np.all(np.isfinite(v)) or (positive and not np.all(v > 0)):
        raise ValueError(f"{name} must be a positive number or a 1-d array of them, got {value!r}")
    v.setflags(write=False)
    return v


def _check_sizes(law, names):
    """Refuse gains of a law given per output with different numbers of outputs."""
    sizes = {n: int(np.size(getattr(law, n))) for n in names}
    if len({k for k in sizes.values() if k != 1}) > 1:
        raise ValueError(f"the gains of {type(law).__name__} must each be one number or one per "
                         f"output, all of one length; got sizes {sizes}")


def _eps(value, allow_zero=True):
    if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value) and value >= 0):
        raise ValueError(f"smoothing must be a finite number >= 0, got {value!r}")
    if not allow_zero and value == 0:
        raise ValueError("smoothing must be > 0 for a discontinuous law (sign(0) is not defined "
                         "for an ODE solver)")
    return float(value)


class _Law:
    """Equality and hashing by value: the gains are arrays (a scalar gain is a 0-d one),
    which the generated dataclass comparison cannot handle."""

    n_states_per_output = 0

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name))
                   for f in dataclasses.fields(self))

    def __hash__(self):
        def key(v):
            return (v.shape, tuple(v.ravel().tolist())) if isinstance(v, np.ndarray) else v

        return hash((type(self).__name__,) + tuple(key(getattr(self, f.name))
                                                   for f in dataclasses.fields(self)))
    #: The fields a gain scale multiplies (``TwistingWalkingController.with_law_params(gain_scale=c)``).
    gain_fields = ()

    def n_states(self, n_outputs):
        return self.n_states_per_output * n_outputs

    def state_rate(self, y, dy, w):
        return np.zeros(0)


@dataclass(frozen=True, eq=False)
class FiniteTimeLaw(_Law):
    """Eq. (20): ``v = -k1 |dy|^alpha sign(dy) - k2 |y|^(alpha / (2 - alpha)) sign(y)``.

    Finite-time stable for ``0 < alpha < 1`` (Bhat & Bernstein 2000); ``alpha = 1`` is
    PD.  Defaults: the paper's section 4 gains and exponent; ``smoothing`` in output units.
    """

    k1: object = (2.5, 2.5, 2.5, 6.25, 2.5, 25.0)
    k2: object = (2.5, 2.5, 2.5, 6.25, 2.5, 25.0)
    alpha: float = 0.7
    smoothing: float = 1e-6
    gain_fields = ("k1", "k2")

    def __post_init__(self):
        object.__setattr__(self, "k1", _gain("k1", self.k1))
        object.__setattr__(self, "k2", _gain("k2", self.k2))
        _check_sizes(self, ("k1", "k2"))
        if not (isinstance(self.alpha, (int, float)) and 0 < self.alpha <= 1):
            raise ValueError(f"alpha must be in (0, 1], got {self.alpha!r}")
        object.__setattr__(self, "smoothing", _eps(self.smoothing))

    def __call__(self, y, dy, w=None):
        a, e = self.alpha, self.smoothing
        return -self.k1 * smooth_power(dy, a, e) - self.k2 * smooth_power(y, a / (2.0 - a), e)

    def derivatives(self, y, dy, w=None) -> LawDerivatives:
        """Exact partial derivatives (see :class:`LawDerivatives`)."""
        a, e = self.alpha, self.smoothing
        n = np.size(y)
        return _stateless(np.broadcast_to(-self.k2 * smooth_power_slope(y, a / (2.0 - a), e), n),
                          np.broadcast_to(-self.k1 * smooth_power_slope(dy, a, e), n))

    def componentwise(self, n):
        """The law on ``n`` outputs in Python floats, ``f(y, dy) -> list`` (the same
        formula component by component, for scalar right-hand sides), or None when the
        gains do not broadcast to ``n`` values."""
        if np.size(self.k1) not in (1, n) or np.size(self.k2) not in (1, n):
            return None
        gains = list(zip(np.broadcast_to(-self.k1, n).tolist(), np.broadcast_to(self.k2, n).tolist()))
        a, e = self.alpha, self.smoothing
        b = a / (2.0 - a)
        if e == 0:
            def f(y, dy):
                return [m1 * (abs(s) ** a * (1.0 if s > 0 else -1.0 if s < 0 else 0.0 * s))
                        - k2 * (abs(z) ** b * (1.0 if z > 0 else -1.0 if z < 0 else 0.0 * z))
                        for (m1, k2), s, z in zip(gains, dy, y)]
            return f
        ee = e * e
        pa, pb = 0.5 * (a - 1.0), 0.5 * (b - 1.0)

        def f(y, dy):
            return [m1 * (s * (s * s + ee) ** pa) - k2 * (z * (z * z + ee) ** pb)
                    for (m1, k2), s, z in zip(gains, dy, y)]
        return f


@dataclass(frozen=True, eq=False)
class TwistingLaw(_Law):
    """Levant's twisting algorithm ``v = -r1 sign(y) - r2 sign(dy)``, ``r1 > r2 > 0``.

    Discontinuous: ``smoothing`` (> 0) is the width of the sign layer.
    """

    r1: object = 2.0
    r2: object = 1.0
    smoothing: float = 1e-4
    gain_fields = ("r1", "r2")

    def __post_init__(self):
        object.__setattr__(self, "r1", _gain("r1", self.r1))
        object.__setattr__(self, "r2", _gain("r2", self.r2))
        _check_sizes(self, ("r1", "r2"))
        if not np.all(self.r1 > self.r2):
            raise ValueError(f"twisting needs r1 > r2 > 0, got r1={self.r1}, r2={self.r2}")
        object.__setattr__(self, "smoothing", _eps(self.smoothing, allow_zero=False))

    def __call__(self, y, dy, w=None):
        e = self.smoothing
        return -self.r1 * smooth_sign(y, e) - self.r2 * smooth_sign(dy, e)

    def derivatives(self, y, dy, w=None) -> LawDerivatives:
        e, n = self.smoothing, np.size(y)
        return _stateless(np.broadcast_to(-self.r1 * smooth_sign_slope(y, e), n),
                          np.broadcast_to(-self.r2 * smooth_sign_slope(dy, e), n))


@dataclass(frozen=True, eq=False)
class SuperTwistingLaw(_Law):
    """Super-twisting on ``sigma = dy + c y``:
    ``v = -c dy - k1 |sigma|^(1/2) sign(sigma) + w``, ``dw/dt = -k2 sign(sigma)``.

    ``sigma`` reaches 0 in finite time, then ``y`` decays exponentially with rate ``c``
    (so the outputs do *not* reach zero in finite time, the paper's reason to prefer
    twisting).  One integral state per output, reset to 0 at the start of every step.
    """

    c: object = 5.0
    k1: object = 3.0
    k2: object = 2.0
    smoothing: float = 1e-4
    gain_fields = ("k1", "k2")  # c, the sliding surface's slope, is not scaled
    n_states_per_output = 1

    def __post_init__(self):
        for name in ("c", "k1", "k2"):
            object.__setattr__(self, name, _gain(name, getattr(self, name)))
        _check_sizes(self, ("c", "k1", "k2"))
        object.__setattr__(self, "smoothing", _eps(self.smoothing, allow_zero=False))

    def __call__(self, y, dy, w=None):
        sigma = np.asarray(dy) + self.c * np.asarray(y)
        w = np.zeros_like(sigma) if w is None or len(w) == 0 else np.asarray(w)
        return -self.c * dy - self.k1 * smooth_power(sigma, 0.5, self.smoothing) + w

    def state_rate(self, y, dy, w):
        sigma = np.asarray(dy) + self.c * np.asarray(y)
        return -self.k2 * smooth_sign(sigma, self.smoothing)

    def derivatives(self, y, dy, w=None) -> LawDerivatives:
        sigma = np.asarray(dy) + self.c * np.asarray(y)
        n = np.size(y)
        ps = self.k1 * smooth_power_slope(sigma, 0.5, self.smoothing)
        ss = self.k2 * smooth_sign_slope(sigma, self.smoothing)
        b = lambda v: np.array(np.broadcast_to(v, n), float)  # noqa: E731
        return LawDerivatives(b(-ps * self.c), b(-self.c - ps), b(1.0), b(-ss * self.c), b(-ss), b(0.0))


@dataclass(frozen=True, eq=False)
class PDLaw(_Law):
    """``v = -kp y - kd dy`` (exponential, not finite-time)."""

    kp: object = 25.0
    kd: object = 10.0
    gain_fields = ("kp", "kd")
    #: Continuous everywhere: no smoothing layer (kept for the compiled backend, which
    #: reads every law's ``smoothing``; not a parameter).
    smoothing: float = field(default=0.0, repr=False, init=False)

    def __post_init__(self):
        object.__setattr__(self, "kp", _gain("kp", self.kp))
        object.__setattr__(self, "kd", _gain("kd", self.kd))
        _check_sizes(self, ("kp", "kd"))

    def __call__(self, y, dy, w=None):
        return -self.kp * np.asarray(y) - self.kd * np.asarray(dy)

    def derivatives(self, y, dy, w=None) -> LawDerivatives:
        n = np.size(y)
        return _stateless(np.broadcast_to(-self.kp, n), np.broadcast_to(-self.kd, n))
