"""Walking on uneven ground: every step on a ramp of its own slope, optionally
landing on a floor step.

Terrain model
    The ground under step ``k`` is a straight ramp of slope ``gamma_k`` through that
    step's stance foot; the swing foot lands on it and the next ramp starts there:
    piecewise-straight ground with a kink at every footfall, the stochastic slopes of
    Byl and Tedrake (2009, "Metastable walking machines") and the irregular slopes of
    Su and Dingwell (2007).  A step on ramp ``gamma_k`` is the walker's own step map
    at ``gamma = gamma_k``, started from the same configuration and velocities
    described on that ramp (:meth:`~hybridgait.models.base.Walker.on_ramp`).  One
    ramp per step map: for :class:`~hybridgait.models.AsymmetricCompassGait`, whose
    step map is a stride, both footfalls of a stride share a ramp.

Floor steps
    A step may also land on ground ``h_k`` above the ramp's extension (vertical, model
    length units, negative for a step down; the floor height variations of Hobbelen
    and Wisse 2007): the swing foot strikes when it comes down through that level in
    front of the stance foot, and the next ramp starts at the new stance foot.  The
    level's edge (the riser) is never touched and the trailing foot's old ground is
    not an obstacle: the walker only meets the offset ground with its footfall
    (:meth:`~hybridgait.models.base.Walker.hybrid_on_ground`).  Ramps translate
    without changing any angle, so ``s_{k+1} = F(s_k, d_k, h_k)`` with the landing
    guard moved by ``h_k cos(gamma_k)`` along the ramp's normal; a stride map lands
    both its footfalls on a step of ``h_k``.  Both backends.

Frame
    States are given relative to the walker's *nominal* slope ``model.gamma``:
    ``s_k`` is the start-of-step state of step ``k`` with its angles measured from the
    normal of ``model.gamma``.  With ``d_k = gamma_k - model.gamma`` and ``P_g`` the
    step map at slope ``g``,

    ``s_{k+1} = F(s_k, d_k) = on_ramp(P_{gamma + d_k}(on_ramp(s_k, d_k)), -d_k)``.

    ``F`` depends on the current ramp only (the state carries where the last foot
    landed), ``F(s, 0)`` is the step map, and a gait's fixed point is ``F``'s.

Linearization (:func:`gait_sensitivity`)
    At a period-one gait ``s*``, for slope deviations ``d_k`` (or floor steps
    ``h_k`` in their place): ``ds_{k+1} = A ds_k + B d_k`` and, for the gait
    indicators ``g_k`` (step time, step length, ...), ``dg_k = C ds_k + D d_k``.  The
    gait sensitivity norm of Hobbelen and Wisse (2007) is the 2-norm of the
    indicators' response to one unit slope disturbance over all later steps,
    ``GSN^2 = |D|^2 + trace(C W C')`` with ``W = sum_j A^j B B' A'^j`` (the discrete
    Lyapunov equation ``W = A W A' + B B'``); ``sigma^2 W`` is also the stationary
    covariance of ``s_k`` under independent slope noise of standard deviation
    ``sigma`` (small ``sigma``).

First passage (:func:`first_passage`)
    Monte Carlo walks on slopes ``gamma + sigma * N(0, 1)`` (and floor steps
    ``height_sigma * N(0, 1)``), independent per step, until the walker falls or
    ``max_steps`` steps are done.  The mean first-passage
    time (MFPT, steps) is estimated with a constant per-step failure probability (the
    metastable regime of Byl and Tedrake), censored walks included.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..hybrid.simulate import check_options, check_real_number, check_state
from ..hybrid.tolerances import resolve_tol
from .jacobian import fd_jacobian
from .step_map import StepResult, step_map

__all__ = ["TerrainWalk", "walk_terrain", "terrain_step", "GaitSensitivity", "gait_sensitivity",
           "gait_sensitivity_norm", "FirstPassage", "first_passage", "DiscreteSlopes", "DiscreteHeights",
           "DiscreteTerrain", "INDICATORS", "DISTURBANCES"]

#: Gait indicators available besides the state components (model units).
INDICATORS = ("step_time", "step_length")

#: Walk endings counted as failures by :class:`FirstPassage` (a ``"failed"``
#: integration is censored instead: it says nothing about the walker).
FAILURES = ("fell", "no_impact", "invalid")


def _check_model(model):
    if not getattr(model, "slope_angles", ()) or not hasattr(model, "gamma"):
        raise ValueError(f"{type(model).__name__} does not walk on a slope (no gamma and slope "
                         "angles): terrain analysis needs a passive slope walker")


def _check_floor_steps(model):
    """Refuse, early, a walker whose footfalls cannot be offset (floor steps)."""
    if not getattr(model, "offset_ground", False):
        raise ValueError(f"{type(model).__name__} cannot land on floor steps (its footfall guards "
                         "cannot be offset: Walker.hybrid_on_ground)")


def _check_discrete_terrain(model, terrain):
    """A DiscreteSlopes whose every ramp is walkable, a DiscreteHeights for a walker that
    lands on floor steps, or a DiscreteTerrain of both (:func:`first_passage`,
    :func:`~hybridgait.analysis.markov_mfpt`)."""
    if not isinstance(terrain, (DiscreteSlopes, DiscreteHeights, DiscreteTerrain)):
        raise ValueError("terrain must be a DiscreteSlopes, a DiscreteHeights or a DiscreteTerrain, "
                         f"got {type(terrain).__name__}")
    if not isinstance(terrain, DiscreteSlopes):
        _check_floor_steps(model)
    slopes = terrain.slopes if isinstance(terrain, DiscreteTerrain) else terrain
    if isinstance(slopes, DiscreteSlopes) and not abs(model.gamma) + max(map(abs, slopes.deviations)) < math.pi / 2:
        raise ValueError("terrain: every ramp must have a slope in (-pi/2, pi/2) rad, got "
                         f"gamma = {model.gamma!r} with deviations up to {max(map(abs, slopes.deviations))!r}")


def _length_unit(model):
    """The model's length unit, for displays ("length units" without a model)."""
    from .._display import units_of

    return units_of(model)[1] if model is not None else "length units"


def _check_cycle_model(model, cycle, name="cycle"):
    """A LimitCycle that knows its model must be a gait of ``model`` (a cycle found at
    another slope would be linearized, or walked from, at the wrong gait)."""
    other = getattr(cycle, "model", None)
    if other is not None and other != model:
        raise ValueError(f"{name} is a gait of {other!r}, not of {model!r}; find the cycle of this "
                         "model first")


def _indicator_names(indicators):
    return (indicators,) if isinstance(indicators, str) else tuple(indicators)


def _step_message(k, message):
    """``"step k: ..."`` with the single-step simulation's own step counter removed."""
    return f"step {k}: " + re.sub(r"\(step \d+, phase", "(phase", message)


def _indicator_units(model, indicators):
    from .._display import state_units, units_of

    tu, lu = units_of(model) if model is not None else ("", "")
    su = dict(zip(model.state_names, state_units(model, model.state_names))) if model is not None else {}
    return [{"step_time": tu, "step_length": lu}.get(n, su.get(n, "")) for n in indicators]


class _OnGround:
    """``model`` for one step map whose footfall lands on offset ground: the model's
    :meth:`~hybridgait.models.base.Walker.hybrid_on_ground` system with the rest of
    what :func:`~hybridgait.analysis.step_map` reads (reference path only)."""

    def __init__(self, model, ground):
        self.hybrid = model.hybrid_on_ground(ground)
        self.state_names = model.state_names
        self.max_step_time = model.max_step_time
        self.step_length = model.step_length


def check_height(height, name="height") -> float:
    """``height`` as a float: a finite real number (floor step, model length units)."""
    return check_real_number(name, height, "floor height, model length units")


def stance_descent(length, gamma, height, footfalls=1):
    """Vertical drop of the stance foot over a step map of length ``length`` along a
    ramp of slope ``gamma`` whose ``footfalls`` footfalls each land on a floor step
    ``height`` (model length units): ``L sin(gamma) - footfalls h cos(gamma)^2``, the
    ramp's line falling by ``L sin(gamma)`` and each footfall landing on the level
    ``h cos(gamma)`` off it along its normal.  Works on arrays."""
    return length * np.sin(gamma) - footfalls * height * np.cos(gamma) ** 2


def terrain_step(model, s, dgamma=0.0, *, height=0.0, tol=None, method="DOP853",
                 backend="scipy") -> StepResult:
    """One step on a ramp ``dgamma`` rad steeper than ``model.gamma``, landing on
    ground ``height`` above the ramp's extension (:math:`F(s, d, h)`, module docstring).

    ``s`` and the returned ``state`` are start-of-step states in the nominal slope's
    frame; ``step_length`` is measured along the ramp.  ``height`` is vertical (along
    gravity), in model length units, negative for a step down (default 0: no floor
    step).  A fall is a status, never an exception; a ramp outside ``(-pi/2, pi/2)``
    raises ``ValueError``.
    """
    _check_model(model)
    h = check_height(height)
    m = model.with_params(gamma=model.gamma + float(dgamma)) if dgamma else model
    # The start state is physical on the ramp it landed on (the walk's first state is
    # checked by walk_terrain / first_passage, later ones come from an impact); on the
    # new ramp the trailing foot lies below the ramp's extension behind the stance foot,
    # so the model's one-slope check does not apply (shape and finiteness still do).
    x = model.on_ramp(s, dgamma)
    if not h:
        r = step_map(m, x, tol=tol, method=method, backend=backend, validate=False)
    elif backend == "fast":  # the ramp's line moved vertically by h is h cos(gamma) off it
        check_options(backend, method)
        from ..fast import step_map_fast

        r = step_map_fast(m, x, tol=tol, validate=False, ground=h * math.cos(m.gamma))
    else:
        r = step_map(_OnGround(m, h * math.cos(m.gamma)), x, tol=tol, method=method,
                     backend=backend, validate=False)
    if not r.success:
        return r
    return StepResult(True, r.status, r.message, model.on_ramp(r.state, -dgamma), r.step_time,
                      r.step_length, r.impacts, r.nfev)


@dataclass(frozen=True)
class TerrainWalk:
    """A walk over a given sequence of ramps.

    Attributes
    ----------
    slopes : ndarray (K,)
        Slope of each step's ramp, rad.
    states : ndarray (k + 1, n)
        Start-of-step states in the nominal slope's frame: the start state, then the
        state after each of the ``k`` completed steps.
    step_times, step_lengths : ndarray (k,)
        Of the completed steps (model units; lengths along each step's ramp).
    status, message : str
        ``"completed"`` if all ``K`` steps were taken, else the failing step's status
        (``"fell"``, ``"no_impact"``, ...) and its message.
    heights : ndarray (K,)
        Floor step of each step: height of its landing ground above its ramp's
        extension through the stance foot (vertical, model length units, negative
        down); zeros for a walk on ramps alone.
    impact_losses : ndarray (k,)
        Kinetic energy the impacts of each completed step took (all of them: the
        kneed walker's knee strike too), in the model's energy unit, from its
        ``energy_terms``; NaN for a model without them (or a walk saved before).
    footfalls : ndarray of int (k,)
        Footfalls of each completed step (2 for a stride map).
    """

    slopes: np.ndarray
    states: np.ndarray
    step_times: np.ndarray
    step_lengths: np.ndarray
    status: str
    message: str
    #: The walker; its ``gamma`` is the nominal slope the states are measured from.
    model: object = field(default=None, repr=False, compare=False)
    heights: np.ndarray = None
    impact_losses: np.ndarray = None
    footfalls: np.ndarray = None

    def __post_init__(self):
        if self.heights is None:  # a walk on ramps alone (and results saved before heights)
            object.__setattr__(self, "heights", np.zeros(np.asarray(self.slopes).size))
        k = np.asarray(self.step_times).size
        if self.impact_losses is None:
            object.__setattr__(self, "impact_losses", np.full(k, np.nan))
        if self.footfalls is None:
            object.__setattr__(self, "footfalls", np.ones(k, dtype=int))

    @property
    def descents(self) -> np.ndarray:
        """Vertical drop of the stance foot over each completed step (model length
        units): ``L_k sin(gamma_k) - footfalls_k h_k cos(gamma_k)^2`` for a step of
        length ``L_k`` along its ramp, landing on floor steps ``h_k``."""
        k = self.steps_done
        return stance_descent(self.step_lengths, self.slopes[:k], self.heights[:k], self.footfalls)

    @property
    def success(self) -> bool:
        return self.status == "completed"

    @property
    def steps_done(self) -> int:
        return len(self.step_times)

    @property
    def deviations(self) -> np.ndarray:
        """``slopes - model.gamma``: each ramp's deviation from the nominal slope, rad."""
        return self.slopes - self.model.gamma

    def __repr__(self):
        g = f", nominal gamma={self.model.gamma:.6g} rad" if self.model is not None else ""
        if np.any(self.heights):
            g += f", floor steps {self.heights.min():.6g} .. {self.heights.max():.6g}"
        return (f"TerrainWalk(steps_done={self.steps_done} of {self.slopes.size}, status={self.status!r}, "
                f"slopes {self.slopes.min():.6g} .. {self.slopes.max():.6g} rad{g})")

    def _repr_html_(self):
        from .._display import html_table, units_of

        tu, lu = units_of(self.model)
        rows = [("steps_done", f"{self.steps_done} of {self.slopes.size}", "steps"),
                ("status", self.status, ""),
                ("slopes", f"{self.slopes.min():.6g} .. {self.slopes.max():.6g}", "rad")]
        if np.any(self.heights):
            rows.append(("floor steps", f"{self.heights.min():.6g} .. {self.heights.max():.6g}", lu))
        if self.steps_done:
            eu = getattr(self.model, "energy_unit", "")
            rows += [("mean step_time", float(np.mean(self.step_times)), tu),
                     ("mean step_length", float(np.mean(self.step_lengths)), lu),
                     ("mean impact loss", float(np.mean(self.impact_losses)), eu)]
        name = type(self.model).__name__ if self.model is not None else "walker"
        return html_table(f"Walk of {name} over {self.slopes.size} ramps", rows, note=self.message)


def walk_terrain(model, x0, slopes=None, *, heights=None, tol=None, method="DOP853",
                 backend="scipy") -> TerrainWalk:
    """Walk from ``x0`` (a start-of-step state on ``model.gamma``, or a
    :class:`~hybridgait.LimitCycle` of ``model``) over ramps of slopes ``slopes``
    (absolute slopes in rad, one per step, e.g. ``model.gamma + deviations``; not
    deviations, unlike :class:`DiscreteSlopes`) and floor steps ``heights`` (the
    height of each step's landing ground above its ramp's extension, vertical, model
    length units, negative down; :func:`terrain_step`), stopping at the first step
    that does not complete.  Either may be omitted: the nominal slope, no floor steps."""
    _check_model(model)
    _check_cycle_model(model, x0, "x0")
    s = check_state(model, getattr(x0, "state", x0), "x0")
    if slopes is None and heights is None:
        raise ValueError("give slopes (one ramp slope per step, rad), heights (one floor step per "
                         "step, model length units) or both")
    h = None
    if heights is not None:
        raw = np.asarray(heights, dtype=object)
        if raw.ndim != 1:
            raise ValueError(f"heights must be a 1-D sequence of floor steps (model length units), "
                             f"got shape {raw.shape}")
        h = np.array([check_height(v, "heights") for v in raw], dtype=float)
    g = np.full(h.size, float(model.gamma)) if slopes is None else np.asarray(slopes, dtype=float).ravel()
    if g.size == 0 or not np.all(np.abs(g) < math.pi / 2):
        raise ValueError(f"slopes must be a non-empty sequence of slopes in (-pi/2, pi/2) rad, got {g}")
    h = np.zeros(g.size) if h is None else h
    if h.size != g.size:
        raise ValueError(f"heights must have one value per step, as slopes: got {h.size} heights for "
                         f"{g.size} slopes")
    states, times, lengths, losses, falls = [s], [], [], [], []
    status, message = "completed", f"{g.size} step(s) completed"
    for k, (gk, hk) in enumerate(zip(g, h)):
        r = terrain_step(model, states[-1], gk - model.gamma, height=hk, tol=tol, method=method,
                         backend=backend)
        if not r.success:
            where = f"ramp {gk:.6g} rad" + (f", floor step {hk:.6g}" if hk else "")
            status, message = r.status, _step_message(k, f"({where}) {r.message}")
            break
        states.append(r.state)
        times.append(r.step_time)
        lengths.append(r.step_length)
        losses.append(_impact_loss(model, r.impacts))
        falls.append(sum(1 for i in r.impacts if i.footfall))
    return TerrainWalk(g, np.array(states), np.array(times), np.array(lengths), status, message,
                       model, h, np.array(losses), np.array(falls, dtype=int))


def _impact_loss(model, impacts) -> float:
    """Kinetic energy taken by ``impacts`` (model energy unit); NaN without the hook.
    The kinetic energy does not depend on the slope, so the ramp's frame is fine."""
    from .energetics import impact_loss

    try:
        return float(sum(impact_loss(model, i) for i in impacts))
    except NotImplementedError:
        return math.nan


def _indicator_index(model, names):
    allowed = INDICATORS + tuple(model.state_names)
    bad = [n for n in names if n not in allowed]
    if bad or not names:
        raise ValueError(f"indicators must be a non-empty selection of {allowed}, got {list(names)}")
    return [allowed.index(n) for n in names]


@dataclass(frozen=True)
class GaitSensitivity:
    """Step-to-step linearization of a gait under slope or floor-height disturbances.

    ``ds_{k+1} = A ds_k + B d_k``, ``dg_k = C ds_k + D d_k`` (module docstring), with
    ``s`` the full start-of-step state in the nominal slope's frame, ``d`` the
    disturbance of step ``k`` and ``g`` the indicators ``indicators``.  For
    ``disturbance="slope"`` ``d`` is the ramp's slope minus the nominal slope (rad);
    for ``"height"`` it is the floor step, the height of the landing ground above the
    ramp's extension (vertical, model length units: Hobbelen and Wisse's 2007 floor
    height variations).

    Attributes
    ----------
    state : ndarray (n,)
        The gait's start-of-step state ``s*``.
    A : ndarray (n, n)
        Full-state step Jacobian (its nonzero eigenvalues are the gait's multipliers).
    B : ndarray (n,)
        Response of the next start state to the disturbance, per :attr:`unit`.
    C : ndarray (m, n), D : ndarray (m,)
        Response of the indicators of a step to its start state and to its disturbance.
    indicators : tuple of str
        ``"step_time"``, ``"step_length"`` and the state components, in row order.
    disturbance : {"slope", "height"}
    height, dgamma : float
        Where the map was linearized: every step's floor step and ramp deviation (0, 0
        for a slope gait; a :class:`~hybridgait.analysis.StaircaseGait`'s own).
    """

    state: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    indicators: tuple
    model: object = field(default=None, repr=False, compare=False)
    disturbance: str = "slope"
    height: float = 0.0
    dgamma: float = 0.0

    @property
    def unit(self) -> str:
        """Unit of the disturbance: ``"rad"`` for slopes, the model's length unit for
        floor heights."""
        if self.disturbance == "slope":
            return "rad"
        from .._display import units_of

        return units_of(self.model)[1] if self.model is not None else "length unit"

    def __repr__(self):
        units = ", ".join(u or "1" for u in _indicator_units(self.model, self.indicators))
        try:
            gsn = f"{self.norm():.6g} ({units}) per {self.unit}"
        except ValueError:
            gsn = "none (the gait is unstable)"
        where = (f", on a staircase (height={self.height:.6g}, dgamma={self.dgamma:.6g})"
                 if self.height or self.dgamma else "")
        return (f"GaitSensitivity(indicators={self.indicators}, disturbance={self.disturbance!r}, "
                f"gsn={gsn}, spectral_radius={self.spectral_radius:.4g}, "
                f"B={np.array2string(self.B, precision=4)}{where})")

    def _repr_html_(self):
        from .._display import html_table

        units, du = _indicator_units(self.model, self.indicators), self.unit
        try:
            rows = [("gait sensitivity norm", self.norm(), f"({', '.join(u or '1' for u in units)}) / {du}")]
        except ValueError:
            rows = [("gait sensitivity norm", "none (unstable gait)", "")]
        rows.append(("spectral radius of A", self.spectral_radius, ""))
        rows += [(f"D {n}", float(v), f"{u} / {du}") for n, v, u in zip(self.indicators, self.D, units)]
        names = self.model.state_names if self.model is not None else [f"x[{i}]" for i in range(self.B.size)]
        rows += [(f"B {n}", float(v), f"per {du}") for n, v in zip(names, self.B)]
        name = type(self.model).__name__ if self.model is not None else "walker"
        what = "the slope" if self.disturbance == "slope" else "floor height"
        return html_table(f"Gait sensitivity of {name} to {what}", rows)

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.A))))

    def _rows(self, indicators):
        if indicators is None:
            return list(range(len(self.indicators)))
        indicators = _indicator_names(indicators)
        bad = [n for n in indicators if n not in self.indicators]
        if bad or not indicators:
            raise ValueError(f"indicators must be a non-empty selection of {self.indicators}, "
                             f"got {list(indicators)}")
        return [self.indicators.index(n) for n in indicators]

    def impulse_response(self, steps, indicators=None) -> np.ndarray:
        """Indicator deviations of steps ``0 .. steps-1`` after one unit disturbance of
        step 0, per :attr:`unit`: ``(steps, m)``; row 0 is ``D``, row ``k`` is
        ``C A^(k-1) B``."""
        if not (isinstance(steps, (int, np.integer)) and steps >= 1):
            raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
        rows = self._rows(indicators)
        out = np.empty((steps, len(rows)))
        out[0] = self.D[rows]
        ds = self.B.copy()
        for k in range(1, steps):
            out[k] = self.C[rows] @ ds
            ds = self.A @ ds
        return out

    def gramian(self) -> np.ndarray:
        """``W = sum_j A^j B B' A'^j`` (the stationary state covariance per unit of
        disturbance variance, :attr:`unit` squared); raises ``ValueError`` for an
        unstable gait (infinite sum)."""
        from scipy.linalg import solve_discrete_lyapunov

        if not self.spectral_radius < 1.0:
            raise ValueError(f"the gait is not stable (spectral radius {self.spectral_radius:.6g} "
                             f">= 1): its response to {self.disturbance} disturbances does not decay")
        return solve_discrete_lyapunov(self.A, np.outer(self.B, self.B))

    def norm(self, indicators=None) -> float:
        """The gait sensitivity norm (Hobbelen and Wisse 2007) for ``indicators`` (all
        by default): ``sqrt(|D|^2 + trace(C W C'))``, in indicator units per
        :attr:`unit`."""
        rows = self._rows(indicators)
        C, D = self.C[rows], self.D[rows]
        return float(math.sqrt(D @ D + np.trace(C @ self.gramian() @ C.T)))

    def stationary_std(self, sigma) -> dict:
        """Standard deviations of the indicators and the state under independent
        disturbances (slopes or floor heights) of standard deviation ``sigma``
        (:attr:`unit`), to first order in ``sigma``."""
        if not (isinstance(sigma, (int, float, np.floating)) and sigma >= 0):
            raise ValueError(f"sigma must be a number >= 0 {self.unit}, got {sigma!r}")
        W = self.gramian()
        var_g = np.einsum("ij,jk,ik->i", self.C, W, self.C) + self.D ** 2
        names = tuple(self.indicators)
        out = {n: float(sigma * math.sqrt(v)) for n, v in zip(names, var_g)}
        for name, v in zip(self.model.state_names if self.model is not None else (), np.diag(W)):
            out.setdefault(name, float(sigma * math.sqrt(max(v, 0.0))))
        return out


DISTURBANCES = ("slope", "height")


def gait_sensitivity(model, cycle, *, indicators=INDICATORS, disturbance="slope", tol=None,
                     method="DOP853", backend="scipy", step=None) -> GaitSensitivity:
    """Linearize the terrain step map ``F`` at a period-one gait ``cycle``.

    ``A``, ``B`` and the step-time and step-length rows of ``C`` and ``D`` are central
    differences of ``F`` in the start state and in the disturbance, with step
    ``step * max(1, |entry|)`` (``step`` defaults to ``tol.fd_step = sqrt(rtol)``,
    the library's rule for step-map Jacobians: about ``sqrt(rtol)`` relative error).
    A state component as an indicator is the step's start state (``C`` row of the
    identity, ``D = 0``).  ``disturbance`` is ``"slope"`` (the ramp's slope, rad) or
    ``"height"`` (a floor step, model length units; Hobbelen and Wisse 2007).

    ``cycle`` may also be a :class:`~hybridgait.analysis.StaircaseGait`: the map is then
    linearized about its own staircase (every step's ramp at its tread slope and floor
    step), with the disturbances added to them.
    """
    _check_model(model)
    if disturbance not in DISTURBANCES:
        raise ValueError(f"disturbance must be one of {DISTURBANCES}, got {disturbance!r}")
    if getattr(cycle, "period", 1) != 1:
        raise ValueError(f"gait_sensitivity needs a period-one gait, got period {cycle.period}")
    if hasattr(cycle, "success") and not cycle.success:
        raise ValueError(f"gait_sensitivity needs a converged gait: {cycle.message}")
    _check_cycle_model(model, cycle)
    from .stairs import StaircaseGait

    stairs = isinstance(cycle, StaircaseGait)
    d0, h0 = (cycle.dgamma, cycle.height) if stairs else (0.0, 0.0)
    # A staircase gait's trailing foot is off its tread's line: no one-slope check.
    s = check_state(model, getattr(cycle, "state", cycle), "cycle", validate=not stairs)
    indicators = _indicator_names(indicators)
    rows = _indicator_index(model, indicators)
    tol = resolve_tol(tol)
    if step is not None and (isinstance(step, bool) or not isinstance(step, (int, float, np.integer, np.floating))
                             or not (math.isfinite(step) and 0 < step < 1)):
        raise ValueError(f"step must be a finite number in (0, 1) (relative difference step), "
                         f"got {step!r}")
    n = s.size
    if not hasattr(cycle, "success"):  # a bare state: it must be the gait's
        r = step_map(model, s, tol=tol, method=method, backend=backend)
        res = float(np.max(np.abs(r.state - s))) if r.success else math.inf
        if not res < max(1e-6, 100 * tol.newton):
            raise ValueError(f"cycle: the state is not a fixed point of the step map (residual "
                             f"{res:.3g}); pass a LimitCycle or its state")

    def outputs(u):
        d, h = (d0 + u[n], h0) if disturbance == "slope" else (d0, h0 + u[n])
        r = terrain_step(model, u[:n], d, height=h, tol=tol, method=method, backend=backend)
        if not r.success:
            raise ValueError(f"gait_sensitivity: a perturbed step did not complete ({r.message}); "
                             "use a smaller step")
        return np.concatenate([r.state, [r.step_time, r.step_length]])

    J = fd_jacobian(outputs, np.append(s, 0.0), step=tol.fd_step if step is None else step)
    full = np.vstack([J[n:], np.hstack([np.eye(n), np.zeros((n, 1))])])
    return GaitSensitivity(s, J[:n, :n], J[:n, n], full[rows, :n], full[rows, n],
                           tuple(indicators), model, disturbance, float(h0), float(d0))


def gait_sensitivity_norm(model, cycle, *, indicators=INDICATORS, **kwargs) -> float:
    """Hobbelen and Wisse's (2007) gait sensitivity norm of ``cycle`` for slope
    disturbances (indicator units per rad) or, with ``disturbance="height"``, floor
    height variations (per length unit): :meth:`GaitSensitivity.norm`."""
    return gait_sensitivity(model, cycle, indicators=indicators, **kwargs).norm()


@dataclass(frozen=True)
class FirstPassage:
    """Monte Carlo first-passage times of walks on random slopes and floor steps.

    Walker ``i`` walks on slopes ``gamma + sigma * z`` with ``z`` the standard normal
    stream of ``numpy.random.default_rng([seed, i])``, one draw per step (a
    DiscreteSlopes ``terrain``: one uniform number per step), so a walk is
    reproducible from ``(seed, i)`` alone, on either backend; with floor steps, on
    heights ``height_sigma * z'`` from the stream ``default_rng([seed, i, 1])`` (a
    DiscreteHeights ``terrain``: drawn with its ``sample`` from that stream, on the
    nominal slope; a DiscreteTerrain: its ramps from the first stream and its floor
    steps from the second, as its two parts alone would draw them).

    Attributes
    ----------
    steps : ndarray of int (N,)
        Steps each walk completed.
    status : ndarray of str (N,)
        ``"survived"`` (``max_steps`` steps), ``"interrupted"`` (stopped by the user),
        or the status of the step that ended the walk: ``"fell"``, ``"no_impact"``,
        ``"invalid"`` (failures, see :data:`FAILURES`) or ``"failed"`` (integration
        failure: censored, not counted as a fall).
    reasons : ndarray of str (N,)
        The message of the step that ended the walk (empty for survivors).
    sigma : float
        Slope standard deviation (of ``terrain`` when it is a DiscreteSlopes, of its
        ``slopes`` for a DiscreteTerrain; 0 on the nominal slope of a DiscreteHeights),
        rad.
    height_sigma : float
        Floor-step standard deviation, model length units (of ``terrain`` when it is a
        DiscreteHeights, of its ``heights`` for a DiscreteTerrain; 0: ramps only, or a
        DiscreteHeights of one height).
    gamma : float
        The walker's nominal slope ``model.gamma``, rad: the ramps are ``gamma`` plus
        the drawn deviations (whose mean is 0 for Gaussian slopes, ``terrain.mean``
        for a DiscreteSlopes, ``terrain.slopes.mean`` for a DiscreteTerrain; none with
        a DiscreteHeights).
    max_steps, seed : int
    interrupted : bool
        The run was stopped (``KeyboardInterrupt``) and these are partial results:
        every walk still going is censored at the steps it had completed.
    """

    steps: np.ndarray
    status: np.ndarray
    reasons: np.ndarray
    sigma: float
    gamma: float
    max_steps: int
    seed: int
    interrupted: bool = False
    #: The walker (for provenance and saving); None for hand-built results.
    model: object = field(default=None, repr=False, compare=False)
    #: The DiscreteSlopes, DiscreteHeights or DiscreteTerrain walked on; None for
    #: Gaussian slopes of ``sigma`` and Gaussian floor steps of ``height_sigma``.
    terrain: object = None
    #: Standard deviation of the floor steps, model length units (0: ramps only, or
    #: one floor step of a DiscreteHeights).
    height_sigma: float = 0.0

    def __post_init__(self):
        # Statuses and messages are strings of any length (a loaded file gives <U arrays).
        object.__setattr__(self, "status", np.asarray(self.status, dtype=object))
        object.__setattr__(self, "reasons", np.asarray(self.reasons, dtype=object))

    def __repr__(self):
        lo, hi = self.mfpt_interval()
        part = ", interrupted" if self.interrupted else ""
        n_failed = int(np.sum(self.status == "failed"))
        if n_failed:  # censored integration failures: they would bias the MFPT up if many
            part += f", censored integration failures={n_failed}"
        return (f"FirstPassage(walkers={self.walkers}, failures={self.failures}, "
                f"mfpt={self.mfpt:.6g} steps (95 % {lo:.4g} .. {hi:.4g}), {self._ground()}, "
                f"gamma={self.gamma:.6g} rad, max_steps={self.max_steps}, seed={self.seed}{part})")

    def _ground(self):
        t = self.terrain
        slopes = t.slopes if isinstance(t, DiscreteTerrain) else t
        if isinstance(slopes, DiscreteSlopes):
            text = f"terrain={len(slopes.deviations)} ramps (std {self.sigma:.6g} rad)"
        else:
            text = f"sigma={self.sigma:.6g} rad"
        heights = t.heights if isinstance(t, DiscreteTerrain) else t
        if isinstance(heights, DiscreteHeights):
            text += f", {'' if isinstance(t, DiscreteTerrain) else 'terrain='}{len(heights.heights)} floor steps"
        if self.height_sigma:
            text += f", floor steps std {self.height_sigma:.6g} {_length_unit(self.model)}"
        return text

    def _repr_html_(self):
        from .._display import html_table

        lo, hi = self.mfpt_interval()
        name = type(self.model).__name__ if self.model is not None else "walker"
        rows = [("walkers", str(self.walkers), ""), ("failures", str(self.failures), ""),
                ("MFPT", self.mfpt, "steps"), ("95 % interval", f"{lo:.4g} .. {hi:.4g}", "steps"),
                ("slopes", self._ground(), ""), ("gamma", self.gamma, "rad"),
                ("max_steps", str(self.max_steps), "steps"), ("seed", str(self.seed), "")]
        rows += [(f"status {k}", str(int(np.sum(self.status == k))), "walks")
                 for k in dict.fromkeys(self.status.tolist())]
        return html_table(f"First passage of {name} on random slopes", rows,
                          note="interrupted: partial results" if self.interrupted else "")

    @property
    def walkers(self) -> int:
        return int(self.steps.size)

    @property
    def failed(self) -> np.ndarray:
        """Walks that ended in a failure (a fall, no impact, an invalid step)."""
        return np.isin(self.status, FAILURES)

    @property
    def failures(self) -> int:
        return int(np.sum(self.failed))

    @property
    def attempts(self) -> int:
        """Steps attempted: completed steps plus each failing step."""
        return int(np.sum(self.steps)) + self.failures

    @property
    def mfpt(self) -> float:
        """Mean first-passage time, steps: ``attempts / failures`` (the maximum
        likelihood estimate for a constant per-step failure probability with censored
        walks); ``inf`` if no walk failed (see :meth:`mfpt_interval` for a bound)."""
        return self.attempts / self.failures if self.failures else math.inf

    def mfpt_interval(self, confidence=0.95) -> tuple:
        """``confidence`` interval of the MFPT (steps), from the chi-square interval of
        an exponential mean with ``failures`` events in ``attempts`` steps: two-sided
        (``lo = 2 A / chi2((1 + c) / 2, 2 f + 2)``, ``hi = 2 A / chi2((1 - c) / 2, 2 f)``);
        with no failure, the one-sided lower bound ``2 A / chi2(c, 2)`` and ``inf``."""
        from scipy.stats import chi2

        if not (isinstance(confidence, float) and 0 < confidence < 1):
            raise ValueError(f"confidence must be a float in (0, 1), got {confidence!r}")
        a, f = 2.0 * self.attempts, self.failures
        if not f:
            return float(a / chi2.ppf(confidence, 2)), math.inf
        lo = a / chi2.ppf(0.5 + confidence / 2, 2 * f + 2)
        hi = a / chi2.ppf(0.5 - confidence / 2, 2 * f)
        return float(lo), float(hi)

    def survival(self) -> tuple:
        """Kaplan-Meier estimate of the probability to complete ``k`` steps:
        ``(k, S)`` for ``k = 0`` to the last step attempted by any walk (a failing
        step counts as attempted, so a fall at the last step shows).  A straight line
        in ``log S`` is the metastable (geometric) regime the MFPT estimate assumes."""
        fail = self.failed
        k = np.arange(int(np.max(self.steps + fail, initial=0)) + 1)
        S = np.ones(k.size)
        for j in range(1, k.size):
            at_risk = np.sum(self.steps >= j) + np.sum((self.steps == j - 1) & fail)
            died = np.sum((self.steps == j - 1) & fail)
            S[j] = S[j - 1] * (1.0 - died / at_risk) if at_risk else S[j - 1]
        return k, S


class _Discrete:
    """A discrete distribution of one terrain quantity per step (the field
    ``_field``, in ``_unit``), independent per step: what the Markov chain of
    :func:`hybridgait.analysis.markov_mfpt` walks on and :func:`first_passage` can
    draw from."""

    _field, _unit, _what = "deviations", "rad", "ramps"

    @property
    def kind(self) -> str:
        """What the cells are: ``"ramps"`` or ``"floor steps"``."""
        return self._what

    @property
    def values(self) -> np.ndarray:
        """The terrain's values (``deviations`` or ``heights``), increasing."""
        return np.asarray(getattr(self, self._field))

    def __repr__(self):
        v = getattr(self, self._field)
        return (f"{type(self).__name__}({len(v)} {self._what}, {self._field} {v[0]:.4g} .. "
                f"{v[-1]:.4g} {self._unit}, mean {self.mean:.3g}, std {self.std:.4g} {self._unit})")

    def __post_init__(self):
        d = np.asarray(getattr(self, self._field), float)
        p = np.asarray(self.probabilities, float)
        if d.ndim != 1 or d.size == 0 or d.shape != p.shape:
            raise ValueError(f"{self._field} and probabilities must be non-empty sequences of one "
                             f"length, got {len(np.atleast_1d(d))} and {len(np.atleast_1d(p))}")
        if not (np.all(np.isfinite(d)) and np.all(np.diff(d) > 0)):
            raise ValueError(f"{self._field} must be finite and strictly increasing ({self._unit}), "
                             f"got {d}")
        if not (np.all(p >= 0) and abs(p.sum() - 1.0) < 1e-12):
            raise ValueError(f"probabilities must be >= 0 and sum to 1, got {p} (sum {p.sum()!r})")
        object.__setattr__(self, self._field, tuple(map(float, d)))
        object.__setattr__(self, "probabilities", tuple(map(float, p)))

    @classmethod
    def gaussian(cls, sigma, n=7):
        """``n`` equal-probability bins of ``N(0, sigma^2)`` at their conditional means."""
        from scipy.stats import norm

        if not (isinstance(sigma, (int, float, np.floating)) and not isinstance(sigma, bool)
                and math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be a finite number > 0 {cls._unit}, got {sigma!r}")
        _check_count("n", n)
        edges = norm.ppf(np.linspace(0.0, 1.0, n + 1))
        means = (norm.pdf(edges[:-1]) - norm.pdf(edges[1:])) * n  # E[z | bin] with P(bin) = 1/n
        means[n // 2] = 0.0 if n % 2 else means[n // 2]  # exactly the nominal ground
        return cls(tuple(sigma * means), tuple(np.full(n, 1.0 / n)))

    @property
    def mean(self) -> float:
        return float(np.dot(self.values, self.probabilities))

    @property
    def std(self) -> float:
        p = np.asarray(self.probabilities)
        return float(np.sqrt(np.dot(p, (self.values - self.mean) ** 2)))

    def sample(self, rng, size) -> np.ndarray:
        """``size`` values drawn with ``rng`` (one uniform number each)."""
        cum = np.cumsum(self.probabilities)
        k = np.searchsorted(cum, rng.random(size), side="right")
        return self.values[np.minimum(k, len(cum) - 1)]

    @property
    def cells(self) -> tuple:
        """``(deviations, heights)`` of every cell (rad, model length units): one
        array each, zeros for the quantity this terrain does not vary."""
        v = self.values
        return (v, np.zeros(v.size)) if self._field == "deviations" else (np.zeros(v.size), v)

    @property
    def _components(self) -> tuple:
        """``((disturbance, std), ...)`` of :func:`gait_sensitivity`: what this terrain varies."""
        return (("slope" if self._field == "deviations" else "height", self.std),)

    def _counts(self) -> str:
        return f"{self._what.replace(' ', '_')}={len(self.values)}"


@dataclass(frozen=True, repr=False)
class DiscreteSlopes(_Discrete):
    """Terrain of finitely many slopes: ramp ``k`` deviates from the walker's nominal
    slope by ``deviations[k]`` rad with probability ``probabilities[k]``, independently
    per step (the discretized terrain of Byl and Tedrake 2009, and what the Markov
    chain of :func:`hybridgait.analysis.markov_mfpt` walks on).

    ``DiscreteSlopes.gaussian(sigma, n)`` splits the normal distribution of standard
    deviation ``sigma`` into ``n`` bins of equal probability, each at its conditional
    mean (so the mean is 0 and, for odd ``n``, the middle ramp is the nominal slope;
    the spread is slightly below ``sigma``, see :attr:`std`).
    """

    deviations: tuple
    probabilities: tuple


@dataclass(frozen=True, repr=False)
class DiscreteHeights(_Discrete):
    """Terrain of finitely many floor steps on the nominal slope: each footfall lands
    ``heights[k]`` above the ramp's extension through the stance foot (vertical,
    positive up, model length units; :func:`terrain_step`'s ``height``) with
    probability ``probabilities[k]``, independently per step.

    ``DiscreteHeights.gaussian(sigma, n)`` bins ``N(0, sigma^2)`` as
    :meth:`DiscreteSlopes.gaussian` does.  :func:`first_passage` and
    :func:`~hybridgait.analysis.markov_mfpt` take it as their ``terrain``.
    """

    _field, _unit, _what = "heights", "length units", "floor steps"

    heights: tuple
    probabilities: tuple


@dataclass(frozen=True, repr=False)
class DiscreteTerrain:
    """Ramps and floor steps at once: each footfall draws its ramp from ``slopes`` and,
    independently, its floor step on that ramp from ``heights`` (both independent per
    step), so a cell is a (ramp, floor step) pair of probability
    ``slopes.probabilities[i] * heights.probabilities[j]``.

    The cells are ordered ramp-major: cell ``i * len(heights.heights) + j`` is ramp
    ``i`` with floor step ``j`` (:attr:`cells`, :attr:`probabilities`), so a
    :class:`~hybridgait.analysis.MarkovMFPT`'s per-cell arrays reshape to
    ``(ramps, floor steps, ...)``.  A floor step of height ``h`` on ramp ``gamma_k``
    lands ``h cos(gamma_k)`` off the ramp's line, as in :func:`terrain_step`.
    :func:`first_passage` draws the ramps from each walk's first stream and the floor
    steps from its second, so its walks have the ramps of ``slopes`` alone and the
    floor steps of ``heights`` alone.
    """

    slopes: DiscreteSlopes
    heights: DiscreteHeights

    def __post_init__(self):
        if not isinstance(self.slopes, DiscreteSlopes):
            raise ValueError(f"slopes must be a DiscreteSlopes, got {type(self.slopes).__name__}")
        if not isinstance(self.heights, DiscreteHeights):
            raise ValueError(f"heights must be a DiscreteHeights, got {type(self.heights).__name__}")

    kind = "ramps and floor steps"

    @property
    def probabilities(self) -> tuple:
        """Probability of every cell, ramp-major."""
        return tuple(map(float, np.outer(self.slopes.probabilities, self.heights.probabilities).ravel()))

    @property
    def cells(self) -> tuple:
        """``(deviations, heights)`` of every cell (rad, model length units), ramp-major."""
        d, h = np.meshgrid(self.slopes.values, self.heights.values, indexing="ij")
        return d.ravel(), h.ravel()

    @property
    def _components(self) -> tuple:
        return (("slope", self.slopes.std), ("height", self.heights.std))

    def _counts(self) -> str:
        return f"ramps={len(self.slopes.values)}, floor_steps={len(self.heights.values)}"

    def __repr__(self):
        return f"DiscreteTerrain(slopes={self.slopes!r}, heights={self.heights!r})"


def _gaussian(sigma):
    """``draw(rng, n)``: ``n`` normal draws of standard deviation ``sigma``."""
    return lambda rng, n: sigma * rng.standard_normal(n)


def _check_count(name, v, low=1):
    if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= low):
        raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")


def _draws(model, sigma, terrain, height_sigma):
    """What :func:`first_passage` draws per step, checked: ``(draw, draw_height, sigma,
    height_sigma)``, ``draw(rng, n)`` the ramp deviations (rad) and ``draw_height(rng,
    n)`` the floor steps (model length units; None without floor steps), and the two
    standard deviations the result reports."""
    if isinstance(height_sigma, bool) or not isinstance(height_sigma, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(height_sigma) and height_sigma >= 0):
        raise ValueError(f"height_sigma must be a finite number >= 0 (floor step standard deviation, "
                         f"model length units), got {height_sigma!r}")
    height_sigma = float(height_sigma)
    if terrain is not None:
        _check_discrete_terrain(model, terrain)
    if height_sigma:
        _check_floor_steps(model)
    draw_height = _gaussian(height_sigma) if height_sigma else None
    if isinstance(terrain, (DiscreteHeights, DiscreteTerrain)):  # discrete floor steps
        what = type(terrain).__name__
        if height_sigma:
            raise ValueError(f"give the floor steps once: terrain={what}(...) or height_sigma, not both")
        if sigma is not None and (isinstance(sigma, bool) or sigma != 0):
            ramps = ("walks on the nominal slope" if isinstance(terrain, DiscreteHeights)
                     else "draws its ramps from its own slopes")
            raise ValueError(f"terrain={what}(...) {ramps}: sigma must be None or 0 (Gaussian slopes "
                             f"cannot be added to it), got {sigma!r}")
        if isinstance(terrain, DiscreteTerrain):
            draw, sigma = terrain.slopes.sample, terrain.slopes.std
            draw_height, height_sigma = terrain.heights.sample, terrain.heights.std
        else:
            draw_height, height_sigma, sigma = terrain.sample, terrain.std, 0.0
            draw = lambda rng, n: np.zeros(n)  # noqa: E731
    else:
        if sigma is None and terrain is None and height_sigma:
            sigma = 0.0  # floor steps on the nominal slope
        if (sigma is None) == (terrain is None):
            raise ValueError("give exactly one of sigma (Gaussian slopes) and terrain (DiscreteSlopes, "
                             "or DiscreteTerrain with floor steps), or floor steps alone (height_sigma "
                             "> 0 or terrain=DiscreteHeights(...))")
    if isinstance(terrain, DiscreteSlopes):
        draw = terrain.sample
        sigma = terrain.std
    elif terrain is None:
        if not (isinstance(sigma, (int, float, np.floating)) and not isinstance(sigma, bool)
                and math.isfinite(sigma) and sigma >= 0):
            raise ValueError(f"sigma must be a finite number >= 0 rad, got {sigma!r}")
        if not abs(model.gamma) + 8.0 * sigma < math.pi / 2:
            raise ValueError(f"sigma must be < (pi/2 - |gamma|) / 8 = "
                             f"{(math.pi / 2 - abs(model.gamma)) / 8:.6g} rad (no drawn ramp near "
                             f"vertical), got {sigma!r}")

        draw = _gaussian(sigma)
    return draw, draw_height, float(sigma), height_sigma


def first_passage(model, start, *, sigma=None, terrain=None, height_sigma=0.0, walkers=100,
                  max_steps=1000, seed=0, backend="scipy", tol=None, method="DOP853",
                  workers=2) -> FirstPassage:
    """Walk ``walkers`` walkers from ``start`` on independent random slopes (and floor
    steps) until they fall or complete ``max_steps`` steps.

    Parameters
    ----------
    model : passive slope walker; its ``gamma`` is the mean slope
    start : LimitCycle or array_like
        Start-of-step state on ``model.gamma`` (normally the gait under study).
    sigma : float
        Standard deviation of each step's ramp slope, rad (Gaussian terrain);
        ``|gamma| + 8 sigma`` must stay below ``pi/2`` so that no drawn ramp is vertical.
    terrain : DiscreteSlopes, DiscreteHeights or DiscreteTerrain
        Instead of ``sigma``: slopes drawn from a discrete distribution (one uniform
        number per step and walker); or, a :class:`DiscreteHeights`, floor steps drawn
        from one on the nominal slope (from the floor-step stream below); or, a
        :class:`DiscreteTerrain`, both: its ramps as a DiscreteSlopes and its floor
        steps as a DiscreteHeights, each from its own stream.  These are the terrains
        :func:`~hybridgait.analysis.markov_mfpt` discretizes.
    height_sigma : float
        Standard deviation of each step's floor step (:func:`terrain_step`'s
        ``height``: vertical, model length units), Gaussian, independent of the slopes
        and drawn from the walk's own stream ``default_rng([seed, i, 1])``, so adding
        floor steps leaves the slopes of every walk unchanged.  With floor steps alone
        (no ``sigma`` or ``terrain``) the ramps are the nominal slope.
    walkers, max_steps, seed : int
    backend : {"scipy", "fast"}
        ``"fast"`` runs every step of all walks still going as one compiled batch
        (:func:`hybridgait.fast.step_map_batch`, ``workers`` threads) and replays only
        the failing steps singly, for their messages.

    Returns
    -------
    FirstPassage
        Interrupting the run (Ctrl-C) returns the walks so far, ``interrupted=True``.
    """
    _check_model(model)
    draw, draw_height, sigma, height_sigma = _draws(model, sigma, terrain, height_sigma)
    _check_count("walkers", walkers)
    _check_count("max_steps", max_steps)
    _check_count("seed", seed, 0)
    _check_count("workers", workers)
    check_options(backend, method)
    if backend == "fast":
        from ..fast import step_map_batch
    _check_cycle_model(model, start, "start")
    s0 = check_state(model, getattr(start, "state", start), "start")
    idx = [model.state_names.index(n) for n in model.slope_angles]
    S = np.tile(s0, (walkers, 1))
    steps = np.zeros(walkers, dtype=np.int64)
    status = np.full(walkers, "survived", dtype=object)
    reasons = np.full(walkers, "", dtype=object)
    alive = np.ones(walkers, dtype=bool)
    rngs = [np.random.default_rng([seed, i]) for i in range(walkers)]
    height_rngs = [np.random.default_rng([seed, i, 1]) for i in range(walkers)] if draw_height else None
    block = min(max_steps, 256)
    devs = np.empty((walkers, block))  # each walk's next ramp deviations, drawn by block
    heights = np.zeros((walkers, block))  # and its floor steps
    interrupted = False

    def end(i, r, k):
        alive[i] = False
        status[i], reasons[i] = r.status, _step_message(k, r.message)

    try:
        for k in range(max_steps):
            rows = np.nonzero(alive)[0]
            if rows.size == 0:
                break
            if k % block == 0:  # the next draws of each walk still going
                for i in rows:
                    devs[i] = draw(rngs[i], block)
                    if height_rngs is not None:
                        heights[i] = draw_height(height_rngs[i], block)
            d = devs[rows, k % block]
            if backend == "fast":
                X = S[rows].copy()
                X[:, idx] += d[:, None]
                # One chunk per thread: the walks still going share the cores.
                params = {"gamma": model.gamma + d}
                if height_rngs is not None:  # floor steps: the landing levels, along each normal
                    params["ground"] = heights[rows, k % block] * np.cos(params["gamma"])
                res = step_map_batch(model, X, params=params, tol=tol,
                                     workers=workers, chunk=max(8, -(-rows.size // workers)))
                ok = res.success
                good = rows[ok]
                S[good] = res.states[ok, 0]
                S[np.ix_(good, idx)] -= d[ok, None]
                steps[good] += 1
                for i, di in zip(rows[~ok], d[~ok]):  # replayed for the message
                    end(i, terrain_step(model, S[i], di, height=heights[i, k % block], tol=tol,
                                        backend="fast"), k)
            else:
                for i, di, hi in zip(rows, d, heights[rows, k % block]):
                    r = terrain_step(model, S[i], di, height=hi, tol=tol, method=method)
                    if r.success:
                        S[i] = r.state
                        steps[i] += 1
                    else:
                        end(i, r, k)
    except KeyboardInterrupt:
        interrupted = True
        status[alive & (steps < max_steps)] = "interrupted"
    return FirstPassage(steps, status, reasons, float(sigma), float(model.gamma), int(max_steps),
                        int(seed), interrupted, model, terrain, height_sigma)
