"""Energy budget and cost of transport of a simulated walk.

Bookkeeping (model energy units, :attr:`~hybridgait.models.base.Walker.energy_unit`)
    The walker's mechanical energy in a frame fixed to the ground is
    ``E = T + V + weight * h``, with ``(T, V)`` from the model's
    :meth:`~hybridgait.models.base.Walker.energy_terms` (``V`` measured from the
    current stance foot) and ``h`` the height of that foot: every footfall moves the
    stance foot by the step length ``s`` along the slope, ``dh = -s sin(gamma)``.
    Between impacts ``dE/dt`` is the power of the joint torques and of the external
    forces; at an impact the configuration (hence the potential energy) is
    continuous and the kinetic energy drops.  So over a walk

    ``T_end - T_start = gravity_work + actuator_work + external_work - impact_loss``

    with ``gravity_work = -(V + weight h)_end + (V + weight h)_start``,
    ``impact_loss = sum (T- - T+)`` over the impacts (heel and knee strikes; the
    identity transitions at the edges of a push's window are not impacts), and the
    two works the time integrals of the powers the model records as the signals
    ``"power"`` and ``"external_power"`` (the 7-link biped; zero for the passive
    walkers).  :attr:`EnergyBudget.residual` is what is left of that identity:
    integration error, plus the quadrature of the powers on the recorded samples
    (composite Simpson on each stretch between impacts, :func:`simpson`; pass
    ``max_step`` to ``simulate`` to refine it).  For a passive walker it needs no
    samples at all (a run with ``record=False`` gives the same budget).

Cost of transport
    ``cost_of_transport = (actuator_positive_work + max(gravity_work, 0)) /
    (weight * distance)``: the energy put in per unit weight and unit distance, with
    ``distance`` the sum of the step lengths (along the ground).  Negative actuator
    work (braking) is not credited back, and external forces (pushes) are not counted
    as an input.  For a passive walker on a period-one gait it is ``sin(gamma)``
    (the slope pays for the impacts); for an actuated walker on a gait on level
    ground (gravity's work zero over a period) it is the specific mechanical cost of
    transport ``c_mt`` of Collins, Ruina, Tedrake and Wisse (2005, Science 307).  On a
    transient, a drop of the centre of mass counts as an input (a walk from the
    biped's rest pose lowers it by about 1 mm).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..hybrid.trajectory import Trajectory

__all__ = ["EnergyBudget", "energy_budget", "step_budgets", "period_trajectory", "check_energy_hooks",
           "simpson"]


@dataclass(frozen=True)
class EnergyBudget:
    """Where the mechanical energy of a walk went (see :mod:`hybridgait.analysis.energetics`).

    Energies in ``energy_unit`` (J for SI models), ``weight`` in the matching force
    unit, ``distance`` in the model's length unit, ``duration`` in the trajectory's
    time unit.

    Attributes
    ----------
    duration, distance : float
        Time walked and the sum of the step lengths of its footfalls.
    footfalls, impacts : int
        Number of footfalls and of impacts (knee strikes included; the edges of a
        push's window are transitions, not impacts).
    kinetic_change : float
        ``T_end - T_start``.
    gravity_work : float
        Work of gravity (positive walking downhill).
    impact_loss : float
        Kinetic energy lost at the impacts (>= 0 for plastic impacts).
    impact_losses : ndarray
        The loss of each impact, in order (``impact_kinds`` names them).
    actuator_work, actuator_positive_work, actuator_negative_work : float
        Net, positive and negative (<= 0) work of the joint torques.
    external_work : float
        Work of the external forces (pushes).
    residual : float
        ``kinetic_change - (gravity_work + actuator_work + external_work - impact_loss)``.
    weight : float
        The walker's weight ``M g``.
    cost_of_transport : float
        ``(actuator_positive_work + max(gravity_work, 0)) / (weight * distance)``; NaN
        without a footfall.
    status : str
        The trajectory's status (a budget of a fall is the budget up to the fall).
    """

    duration: float
    distance: float
    footfalls: int
    impacts: int
    kinetic_change: float
    gravity_work: float
    impact_loss: float
    actuator_work: float
    actuator_positive_work: float
    actuator_negative_work: float
    external_work: float
    residual: float
    weight: float
    cost_of_transport: float
    status: str
    energy_unit: str = "J"
    impact_losses: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)
    impact_kinds: tuple = field(default=(), repr=False)

    @property
    def scale(self) -> float:
        """The largest term of the balance (for a relative residual)."""
        return max(abs(self.kinetic_change), abs(self.gravity_work), self.impact_loss,
                   abs(self.actuator_positive_work), abs(self.actuator_negative_work),
                   abs(self.external_work))

    @property
    def relative_residual(self) -> float:
        """``|residual| / scale`` (0 for a walk with nothing in its budget)."""
        s = self.scale
        return abs(self.residual) / s if s > 0 else 0.0

    #: The terms of the balance, in the order ``plot`` and the HTML table show them.
    TERMS = ("gravity_work", "actuator_positive_work", "actuator_negative_work", "external_work",
             "impact_loss", "kinetic_change", "residual")

    def _repr_html_(self):
        from .._display import html_table

        rows = [(k, getattr(self, k), self.energy_unit) for k in self.TERMS]
        rows += [("distance", self.distance, ""), ("footfalls", str(self.footfalls), ""),
                 ("impacts", str(self.impacts), ""), ("cost_of_transport", self.cost_of_transport, "")]
        return html_table("EnergyBudget", rows, note=f"status {self.status}; balance: kinetic_change = "
                          "gravity + actuators + external - impact_loss + residual")

    def plot(self, *, ax=None, **kwargs):
        """Bars of the balance's terms; see :func:`hybridgait.plotting.plot_energy_budget`."""
        from ..plotting.energy import plot_energy_budget

        return plot_energy_budget(self, ax=ax, **kwargs)

    def __repr__(self):
        u = self.energy_unit
        return (f"EnergyBudget({self.footfalls} footfalls, distance {self.distance:.6g}, "
                f"impact loss {self.impact_loss:.6g} {u}, gravity {self.gravity_work:.6g} {u}, "
                f"actuators {self.actuator_work:.6g} {u} (+{self.actuator_positive_work:.6g}), "
                f"external {self.external_work:.6g} {u}, residual {self.residual:.2g} {u}, "
                f"cost of transport {self.cost_of_transport:.6g}, status {self.status!r})")


def simpson(y, x) -> float:
    """``int y dx`` by the composite Simpson rule on the (non-uniform) samples ``x``.

    Pairs of intervals ``(h0, h1)`` take the three-point rule exact for quadratics;
    with an odd number of intervals the last one takes Cartwright's correction (the
    quadratic through the last three samples), as ``scipy.integrate.simpson`` does
    from scipy 1.11 (1.10 averaged two rules instead: written here so the budget does
    not depend on the scipy version).  One interval: the trapezoid.
    """
    y, x = np.asarray(y, float), np.asarray(x, float)
    n = len(x) - 1  # intervals
    if n < 1:
        return 0.0
    if n == 1:
        return float(0.5 * (y[0] + y[1]) * (x[1] - x[0]))
    h = np.diff(x)
    m = n if n % 2 == 0 else n - 1
    h0, h1 = h[0:m:2], h[1:m:2]
    y0, y1, y2 = y[0:m:2], y[1:m + 1:2], y[2:m + 1:2]
    s = (h0 + h1) / 6.0
    total = float(np.sum(s * ((2.0 - h1 / h0) * y0 + (h0 + h1) ** 2 / (h0 * h1) * y1 + (2.0 - h0 / h1) * y2)))
    if n % 2:
        a, b = h[-2], h[-1]
        total += float((2 * b * b + 3 * a * b) / (6 * (a + b)) * y[-1] + (b * b + 3 * a * b) / (6 * a) * y[-2]
                       - b ** 3 / (6 * a * (a + b)) * y[-3])
    return total


def _work(trajectory, key, energy_scale, time_scale):
    """``(net, positive, negative)`` integrals of the power signal ``key`` over the
    samples, in model units (zeros without the signal): :func:`simpson` on each
    stretch between impacts (where both samples share a time, so nothing is
    integrated across a jump)."""
    P = trajectory.signals.get(key)
    if P is None:
        return 0.0, 0.0, 0.0
    P = np.asarray(P, float) / energy_scale * time_scale
    t = np.asarray(trajectory.t, float) / time_scale
    cuts = np.flatnonzero(np.diff(t) <= 0.0) + 1
    net = pos = 0.0
    for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, len(t)]):
        net += simpson(P[lo:hi], t[lo:hi])
        pos += simpson(np.maximum(P[lo:hi], 0.0), t[lo:hi])
    return float(net), float(pos), float(net - pos)


def impact_loss(model, impact, state=np.asarray) -> float:
    """Kinetic energy ``T(x-) - T(x+)`` an :class:`~hybridgait.hybrid.Impact` takes
    (the model's energy unit), each side in its own phase; ``state`` converts the
    recorded states to the model's units (identity by default)."""
    return float(model.energy_terms(state(impact.state_minus), impact.source)[0]
                 - model.energy_terms(state(impact.state_plus), impact.target)[0])


def check_energy_hooks(model):
    """``ValueError`` unless ``model`` defines what a budget needs: ``energy_terms``,
    ``weight`` and ``step_length`` (every walker of the library does)."""
    from ..models.base import Walker

    name = type(model).__name__
    if getattr(type(model), "energy_terms", Walker.energy_terms) is Walker.energy_terms:
        raise ValueError(f"energy_budget: {name} does not define energy_terms")
    try:
        model.weight
    except NotImplementedError:
        raise ValueError(f"energy_budget: {name} does not define weight") from None
    if not callable(getattr(model, "step_length", None)):
        raise ValueError(f"energy_budget: {name} does not define step_length")


def step_budgets(trajectory, model=None) -> tuple:
    """One :class:`EnergyBudget` per step of a trajectory: the samples from the start of
    each step to just after the impact that ends it (the last one up to the end, a fall
    included).  Their losses, works and distances add up to :func:`energy_budget`'s.

    The step boundaries are the recorded impacts' sample pairs (each impact is in the
    samples twice, at one time); a ``record=False`` run (its first and last samples
    only) is rebuilt from its impacts, which is all a passive walker's budget needs.
    Useful for transients: how a push's energy is worked off step by step.
    """
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory must be a hybridgait Trajectory (from simulate), got "
                         f"{type(trajectory).__name__}")
    if len(trajectory.t) == 2 and trajectory.impacts and not trajectory.signals:
        trajectory = _from_impacts(trajectory)
    t = np.asarray(trajectory.t, float)
    pairs = np.flatnonzero(np.diff(t) == 0.0)
    if len(pairs) != len(trajectory.impacts):
        raise ValueError(f"step_budgets: the trajectory's samples hold {len(pairs)} impact pairs for "
                         f"{len(trajectory.impacts)} impacts (samples edited or joined by hand?)")
    pieces, lo, first = [], 0, 0
    for k, (i, imp) in enumerate(zip(pairs, trajectory.impacts)):
        if imp.ends_step:
            pieces.append((lo, int(i) + 2, first, k + 1))
            lo, first = int(i) + 1, k + 1
    if lo < len(t) - 1 or not pieces:
        pieces.append((lo, len(t), first, len(trajectory.impacts)))
    out = []
    for a, b, ia, ib in pieces:
        part = dataclasses.replace(
            trajectory, t=trajectory.t[a:b], x=trajectory.x[a:b], phase=trajectory.phase[a:b],
            impacts=trajectory.impacts[ia:ib], steps=sum(1 for i in trajectory.impacts[ia:ib] if i.ends_step),
            signals={n: np.asarray(v)[a:b] for n, v in trajectory.signals.items()},
            status=trajectory.status if b == len(t) else "completed")
        out.append(energy_budget(part, model))
    return tuple(out)


def period_trajectory(model, cycle, *, controller=None, tol=None, backend="scipy") -> Trajectory:
    """One period of ``cycle`` (``cycle.period`` step maps) simulated and recorded from
    its state: the walk :func:`energy_budget` takes the budget of (its status says
    whether the period completed)."""
    from ..hybrid.simulate import simulate

    return simulate(model, cycle.state, steps=cycle.period, controller=controller, tol=tol, backend=backend)


def _from_impacts(traj):
    """The samples of an unrecorded run rebuilt from its impacts: the start, each
    impact's pre- and post-impact states, the end."""
    names = list(traj.phase_names)
    ts, xs, ph = [traj.t[0]], [traj.x[0]], [traj.phase[0]]
    for imp in traj.impacts:
        ts += [imp.t, imp.t]
        xs += [imp.state_minus, imp.state_plus]
        ph += [names.index(imp.source), names.index(imp.target)]
    if traj.t[-1] != ts[-1]:
        ts.append(traj.t[-1])
        xs.append(traj.x[-1])
        ph.append(traj.phase[-1])
    return dataclasses.replace(traj, t=np.array(ts, float), x=np.array(xs, float), phase=np.array(ph))


def energy_budget(trajectory, model=None, *, controller=None, tol=None, backend="scipy") -> EnergyBudget:
    """The :class:`EnergyBudget` of a simulated walk, or of one period of a gait.

    Parameters
    ----------
    trajectory : Trajectory or LimitCycle
        A :class:`~hybridgait.hybrid.Trajectory` from :func:`~hybridgait.simulate`
        (either backend).  A model with joint torques (the 7-link biped) needs the
        recorded samples (``record=True``, the default) to integrate their power; a
        passive walker does not.  A normalized walker's trajectory converted to SI
        (``KneedWalker.physical_trajectory``) gives the budget in joules and metres
        (and ``duration`` in seconds).  A :class:`~hybridgait.LimitCycle` is
        simulated over one period (``cycle.period`` step maps) from its state first.
    model : Walker, optional
        The walker (default: the one the trajectory or cycle carries).
    controller, tol, backend
        Only for a cycle: passed to :func:`~hybridgait.simulate` (the closed loop's
        controller, the integration tolerances, ``"scipy"`` or ``"fast"``).

    Returns
    -------
    EnergyBudget

    Examples
    --------
    >>> import math
    >>> import hybridgait as hg
    >>> from hybridgait.analysis import energy_budget
    >>> walker = hg.CompassGait()
    >>> b = energy_budget(hg.find_limit_cycle(walker))
    >>> round(b.cost_of_transport, 9) == round(math.sin(walker.gamma), 9)
    True
    """
    from .limit_cycle import LimitCycle

    is_cycle = isinstance(trajectory, LimitCycle)
    if not (is_cycle or isinstance(trajectory, Trajectory)):
        raise ValueError(f"trajectory must be a hybridgait Trajectory (from simulate) or a LimitCycle, "
                         f"got {type(trajectory).__name__}")
    if not is_cycle and (controller is not None or tol is not None or backend != "scipy"):
        raise ValueError("energy_budget: controller, tol and backend apply to a LimitCycle only "
                         "(a trajectory is already simulated)")
    if is_cycle and not trajectory.success:
        raise ValueError(f"energy_budget: the limit cycle was not found ({trajectory.message})")
    model = trajectory.model if model is None else model
    if model is None:
        raise ValueError(f"energy_budget: the {'limit cycle' if is_cycle else 'trajectory'} carries "
                         "no model; pass model=")
    check_energy_hooks(model)
    if is_cycle:
        trajectory = period_trajectory(model, trajectory, controller=controller, tol=tol, backend=backend)
        if not trajectory.success:
            hint = ("; a closed-loop cycle needs its controller=" if controller is None
                    and hasattr(model, "joint_power") else "")
            raise ValueError(f"energy_budget: one period from the cycle's state did not complete "
                             f"({trajectory.status}: {trajectory.message}){hint}")
    energy_scale, length_scale, time_scale = 1.0, 1.0, 1.0
    unit = getattr(model, "energy_unit", "J")
    if trajectory.time_unit is not None and trajectory.time_unit != getattr(model, "time_unit", None):
        if trajectory.time_unit != "s" or not hasattr(model, "energy_scale"):
            raise ValueError(f"energy_budget: a trajectory in time unit {trajectory.time_unit!r} of a "
                             f"{type(model).__name__} (model unit {model.time_unit!r}) cannot be converted")
        energy_scale, length_scale, time_scale = model.energy_scale, model.length_scale, model.time_scale
        unit = "J"
    if len(trajectory.t) == 0:
        raise ValueError("energy_budget: the trajectory has no samples")

    def state(x):
        # A trajectory in SI: rates back to the model's own unit.
        x = np.array(x, float)
        if time_scale != 1.0:
            x[..., len(x) // 2:] *= time_scale
        return x

    phases = trajectory.phase_names
    weight = float(model.weight)
    slope = float(getattr(model, "gamma", 0.0))
    T0, V0 = model.energy_terms(state(trajectory.x[0]), phases[trajectory.phase[0]])
    T1, V1 = model.energy_terms(state(trajectory.x[-1]), phases[trajectory.phase[-1]])

    losses, kinds, distance, footfalls = [], [], 0.0, 0
    for imp in trajectory.impacts:
        if np.array_equal(imp.state_minus, imp.state_plus) and not imp.footfall:
            continue  # an identity transition (a push's window edge), not an impact
        losses.append(impact_loss(model, imp, state))
        kinds.append(imp.kind)
        if imp.footfall:
            footfalls += 1
            distance += float(model.step_length(state(imp.state_minus)))
    # The stance foot's height after the footfalls: -distance sin(gamma).
    gravity = -(V1 - weight * distance * math.sin(slope)) + V0

    if hasattr(model, "joint_power") and "power" not in trajectory.signals:
        raise ValueError(f"energy_budget: the power of a {type(model).__name__}'s torques and forces is "
                         "integrated on the recorded samples, and this trajectory has none (signals "
                         "'power'): simulate with record=True (a file saved by an older version: "
                         "simulate again)")
    works = {key: _work(trajectory, key, energy_scale, time_scale) for key in ("power", "external_power")}
    act, act_pos, act_neg = works["power"]
    ext = works["external_power"][0]
    loss = float(sum(losses))
    dT = T1 - T0
    residual = dT - (gravity + act + ext - loss)
    supplied = act_pos + max(gravity, 0.0)
    cot = supplied / (weight * distance) if distance > 0 else math.nan
    e = energy_scale
    return EnergyBudget(
        duration=float(trajectory.t[-1] - trajectory.t[0]), distance=distance * length_scale,
        footfalls=footfalls, impacts=len(losses), kinetic_change=dT * e, gravity_work=gravity * e,
        impact_loss=loss * e, actuator_work=act * e, actuator_positive_work=act_pos * e,
        actuator_negative_work=act_neg * e, external_work=ext * e, residual=residual * e,
        weight=weight * e / length_scale, cost_of_transport=cot, status=trajectory.status,
        energy_unit=unit, impact_losses=np.array(losses) * e, impact_kinds=tuple(kinds))
