"""Energy budgets of passive walks (hybridgait.analysis.energetics).

Invariants, not fitted numbers: on a passive walker's period-one gait the slope pays
exactly for the impacts, ``impact_loss = weight * distance * sin(gamma)`` (the
work-energy theorem over one period: the walker's configuration and speed repeat one
step length further down the slope), so the cost of transport is ``sin(gamma)``
(McGeer 1990; Garcia et al. 1998 state it for the simplest walker).  ``weight`` comes
from the model's parameters, the losses from the generated kinetic energy, the
distance from the generated foot positions: three independent pieces the identity
ties together.  Off the gait the balance ``dT = W_gravity - loss`` still closes.
"""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import EnergyBudget, energy_budget

PASSIVE = {
    "compass": lambda: hg.CompassGait(),
    "simplest": lambda: hg.SimplestWalker(),
    "kneed_segmented": lambda: hg.KneedWalker(),
    "kneed_lumped": lambda: hg.KneedWalker(stance_leg="lumped"),
    "rimless": lambda: hg.RimlessWheel(),
    "asymmetric": lambda: hg.AsymmetricCompassGait(m2=6.0, a2=0.45),
}


@pytest.fixture(scope="module", params=sorted(PASSIVE))
def gait(request):
    model = PASSIVE[request.param]()
    cycle = hg.find_limit_cycle(model)
    assert cycle.success, cycle.message
    return request.param, model, cycle


def test_slope_pays_for_the_impacts_on_a_gait(gait):
    name, model, cycle = gait
    traj = hg.simulate(model, cycle.state, steps=2 * cycle.period)
    b = energy_budget(traj)
    per_map = 2 if name == "asymmetric" else 1  # its step map is a stride
    assert b.footfalls == 2 * cycle.period * per_map
    assert b.distance == pytest.approx(2 * cycle.period * cycle.step_length, rel=1e-9)  # per map
    assert b.impact_loss == pytest.approx(b.weight * b.distance * math.sin(model.gamma), rel=1e-8)
    assert b.gravity_work == pytest.approx(b.impact_loss, rel=1e-8)
    assert b.cost_of_transport == pytest.approx(math.sin(model.gamma), rel=1e-8)
    assert abs(b.kinetic_change) < 1e-8 * b.impact_loss
    assert b.relative_residual < 1e-8
    assert np.all(b.impact_losses > 0) and len(b.impact_losses) == b.impacts
    assert b.actuator_work == b.actuator_positive_work == b.actuator_negative_work == b.external_work == 0.0
    assert b.weight == model.weight and b.energy_unit == model.energy_unit
    assert b.duration == pytest.approx(2 * cycle.period * cycle.step_time, rel=1e-9)
    if name.startswith("kneed"):
        assert b.impact_kinds.count("knee_strike") == b.footfalls
        assert b.impacts == 2 * b.footfalls


def test_budget_of_a_cycle_is_one_period(gait):
    name, model, cycle = gait
    b = energy_budget(cycle)
    assert isinstance(b, EnergyBudget)
    assert b.distance == pytest.approx(cycle.period * cycle.step_length, rel=1e-9)  # a stride for "asymmetric"
    assert b.cost_of_transport == pytest.approx(math.sin(model.gamma), rel=1e-8)


def test_off_the_gait_the_balance_still_closes(compass, compass_cycle):
    x0 = compass_cycle.state + np.array([0.0, 0.0, 0.05, -0.1])
    traj = hg.simulate(compass, x0, steps=3)
    assert traj.success
    b = energy_budget(traj)
    assert abs(b.kinetic_change) > 1e-3 * b.impact_loss  # a transient: the identity is not trivial
    assert b.kinetic_change == pytest.approx(b.gravity_work - b.impact_loss, rel=1e-8, abs=1e-9)
    # The losses are the impacts' own kinetic-energy drops.
    T = lambda x: compass.energy_terms(x)[0]  # noqa: E731
    drops = [T(i.state_minus) - T(i.state_plus) for i in traj.impacts]
    np.testing.assert_allclose(b.impact_losses, drops, rtol=1e-14)


def test_a_fall_has_a_budget_up_to_the_fall(compass):
    traj = hg.simulate(compass, [0.3, -0.3, -2.5, 0.0], steps=3)
    assert traj.status == "fell"
    b = energy_budget(traj)
    assert b.status == "fell"
    assert b.relative_residual < 1e-8
    # It falls before its first footfall: no distance, no cost of transport.
    assert b.footfalls == 0 and b.distance == 0.0 and math.isnan(b.cost_of_transport)


def test_record_false_gives_the_same_budget(compass, compass_cycle):
    full = energy_budget(hg.simulate(compass, compass_cycle.state, steps=2))
    bare = energy_budget(hg.simulate(compass, compass_cycle.state, steps=2, record=False))
    assert bare.impact_loss == pytest.approx(full.impact_loss, rel=1e-12)
    assert bare.gravity_work == pytest.approx(full.gravity_work, rel=1e-12)
    assert bare.distance == pytest.approx(full.distance, rel=1e-12)


def test_fast_backend_gives_the_same_budget(compass, compass_cycle):
    pytest.importorskip("numba")
    ref = energy_budget(hg.simulate(compass, compass_cycle.state, steps=2))
    fast = energy_budget(hg.simulate(compass, compass_cycle.state, steps=2, backend="fast"))
    assert fast.impact_loss == pytest.approx(ref.impact_loss, rel=1e-8)
    assert fast.cost_of_transport == pytest.approx(ref.cost_of_transport, rel=1e-8)


def test_kneed_walker_in_si_units():
    w = hg.KneedWalker()
    cycle = hg.find_limit_cycle(w)
    traj = hg.simulate(w, cycle.state, steps=2)
    b = energy_budget(traj)
    si = energy_budget(w.physical_trajectory(traj))
    assert b.energy_unit == "m1 g a1" and si.energy_unit == "J"
    assert w.energy_scale == pytest.approx(w.m1 * w.g * w.a1)
    assert si.impact_loss == pytest.approx(b.impact_loss * w.energy_scale, rel=1e-12)
    assert si.gravity_work == pytest.approx(b.gravity_work * w.energy_scale, rel=1e-12)
    assert si.distance == pytest.approx(b.distance * w.length_scale, rel=1e-12)
    assert si.weight == pytest.approx((w.m1 * (w.mu + 2.0)) * w.g, rel=1e-12)
    assert si.duration == pytest.approx(b.duration * w.time_scale, rel=1e-12)
    assert si.cost_of_transport == pytest.approx(b.cost_of_transport, rel=1e-12)


def test_weights_from_the_parameters():
    assert hg.CompassGait(mH=7.0, m=2.0, g=9.0).weight == pytest.approx(99.0)
    assert hg.AsymmetricCompassGait(mH=7.0, m1=2.0, m2=3.0, g=10.0).weight == pytest.approx(120.0)
    assert hg.RimlessWheel(m=3.0, g=10.0).weight == pytest.approx(30.0)
    assert hg.KneedWalker(mu=1.5).weight == pytest.approx(3.5)
    assert hg.SimplestWalker().weight == 1.0
    assert hg.Biped7().weight == pytest.approx(62.0 * 9.81)


def test_bad_input(compass, compass_cycle):
    with pytest.raises(ValueError, match="Trajectory"):
        energy_budget(compass_cycle.state)
    traj = hg.simulate(compass, compass_cycle.state, steps=1)
    with pytest.raises(ValueError, match="LimitCycle only"):
        energy_budget(traj, backend="fast")
    import dataclasses
    with pytest.raises(ValueError, match="no model"):
        energy_budget(dataclasses.replace(traj, model=None))
    failed = dataclasses.replace(compass_cycle, success=False, message="did not converge")
    with pytest.raises(ValueError, match="not found"):
        energy_budget(failed)
    with pytest.raises(ValueError, match="cannot be converted"):
        energy_budget(dataclasses.replace(traj, time_unit="min"))


def test_docstring_example():
    import doctest

    from hybridgait.analysis import energetics

    assert doctest.testmod(energetics).failed == 0


@pytest.mark.parametrize("n", range(1, 8))
def test_simpson_on_uneven_samples(n):
    """Exact for quadratics with two or more intervals (linear with one), and the same
    numbers as scipy's rule where scipy has the end correction (1.11 on)."""
    import scipy
    from scipy.integrate import simpson as scipy_simpson

    from hybridgait.analysis.energetics import simpson

    rng = np.random.default_rng(n)
    x = np.cumsum(np.r_[0.3, rng.uniform(0.05, 1.0, n)])
    a, b, c = 0.7, -1.3, 2.1
    if n == 1:
        exact = a * (x[1] - x[0]) + b * (x[1] ** 2 - x[0] ** 2) / 2
        assert simpson(a + b * x, x) == pytest.approx(exact, rel=1e-14)
    else:
        F = lambda s: a * s + b * s ** 2 / 2 + c * s ** 3 / 3  # noqa: E731
        assert simpson(a + b * x + c * x ** 2, x) == pytest.approx(F(x[-1]) - F(x[0]), rel=1e-13)
    y = np.sin(3 * x)
    if tuple(int(v) for v in scipy.__version__.split(".")[:2]) >= (1, 11):
        assert simpson(y, x) == pytest.approx(float(scipy_simpson(y, x=x)), rel=1e-12, abs=1e-14)
    assert simpson(y[:1], x[:1]) == 0.0


def test_budgets_compare_by_value(compass_cycle):
    assert energy_budget(compass_cycle) == energy_budget(compass_cycle)


def test_a_model_without_the_hooks_is_refused(compass, compass_cycle):
    import dataclasses

    from hybridgait.analysis import sweep
    from hybridgait.models.base import Walker

    @dataclasses.dataclass(frozen=True)
    class NoEnergy(hg.CompassGait):
        energy_terms = Walker.energy_terms

    @dataclasses.dataclass(frozen=True)
    class NoWeight(hg.CompassGait):
        weight = Walker.weight

    for cls, hook in ((NoEnergy, "energy_terms"), (NoWeight, "weight")):
        m = cls()
        traj = hg.simulate(m, compass_cycle.state, steps=1)
        with pytest.raises(ValueError, match=f"does not define {hook}"):
            energy_budget(traj)
        with pytest.raises(ValueError, match=f"does not define {hook}"):
            sweep(m, {"gamma": [0.05]}, energetics=True, progress=False)


def test_step_budgets_add_up_to_the_walk(compass, compass_cycle):
    from hybridgait.analysis import step_budgets

    x0 = compass_cycle.state + np.array([0.0, 0.0, 0.05, -0.1])
    walk = hg.simulate(compass, x0, steps=3)
    whole, steps = energy_budget(walk), step_budgets(walk)
    assert len(steps) == 3 and all(b.footfalls == 1 and b.impacts == 1 for b in steps)
    for k in ("impact_loss", "gravity_work", "kinetic_change", "distance", "duration"):
        assert sum(getattr(b, k) for b in steps) == pytest.approx(getattr(whole, k), rel=1e-12)
    assert all(b.relative_residual < 1e-8 for b in steps)
    # Each step's loss is its own impact's kinetic-energy drop; the losses differ
    # along the transient (the gait's is the same every step).
    T = lambda x: compass.energy_terms(x)[0]  # noqa: E731
    np.testing.assert_allclose([b.impact_loss for b in steps],
                               [T(i.state_minus) - T(i.state_plus) for i in walk.impacts], rtol=1e-14)
    # A run without samples is rebuilt from its impacts: the same budgets.
    bare = step_budgets(hg.simulate(compass, x0, steps=3, record=False))
    assert bare == steps
    # A fall: the last piece ends with it.
    fall = step_budgets(hg.simulate(compass, [0.3, -0.3, -2.5, 0.0], steps=3))
    assert [b.status for b in fall] == ["fell"]
    with pytest.raises(ValueError, match="Trajectory"):
        step_budgets(whole)


def test_budget_plot_and_table(compass_cycle):
    import matplotlib.pyplot as plt

    from hybridgait.analysis import step_budgets
    from hybridgait.plotting import plot_energy_budget

    b = energy_budget(compass_cycle)
    ax = b.plot()
    assert len(ax.patches) == len(b.TERMS)
    steps = step_budgets(hg.simulate(compass_cycle.model, compass_cycle.state, steps=2))
    ax = plot_energy_budget(steps)
    assert len(ax.patches) == 2 * len(b.TERMS) and ax.get_legend() is not None
    html = b._repr_html_()
    assert "cost_of_transport" in html and "impact_loss" in html
    with pytest.raises(ValueError, match="no budget"):
        plot_energy_budget([])
    plt.close("all")
