"""Continuation, bifurcation detection and branch switching on the simplest walker."""
from dataclasses import dataclass

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import Branch, continue_cycles, switch_branch
from hybridgait.hybrid import Guard, HybridSystem, Phase, ResetResult, Section, Transition

# Garcia, Chatterjee, Ruina & Coleman (1998): the long-period gait period-doubles near
# gamma = 0.0151 (quoted to that precision).
GARCIA_PD = 0.0151


@pytest.fixture(scope="module")
def branch(simplest, simplest_cycle):
    return continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.017, step=5e-4)


def test_branch_records_every_point(branch):
    assert isinstance(branch, Branch) and branch.success and branch.status == "reached_stop"
    n = len(branch)
    assert branch.values[0] == 0.009 and branch.values[-1] == pytest.approx(0.017, abs=1e-15)
    assert branch.multipliers.shape == (n, 3) and branch.states.shape == (n, 4)
    assert np.all(branch.stable == (branch.spectral_radius < 1))
    assert np.all(np.isfinite(branch.step_time)) and np.all(branch.speed > 0)
    df = branch.to_dataframe()
    assert list(df["gamma"]) == list(branch.values) and "multiplier_0" in df


def test_period_doubling_located_near_garcia(branch):
    (pd,) = [b for b in branch.bifurcations if b.kind == "period_doubling"]
    assert abs(pd.value - GARCIA_PD) < 1e-4
    # The critical multiplier sits on -1 to the accuracy of the Jacobian.
    assert np.min(np.abs(pd.cycle.multipliers + 1)) < 1e-7
    assert abs(pd.cycle.gamma if hasattr(pd.cycle, "gamma") else pd.value) > 0
    # Stability is lost there and only there.
    assert np.all(branch.stable[branch.values < pd.value]) and not np.any(branch.stable[branch.values > pd.value])


def test_a_crossing_whose_location_fails_is_reported_not_dropped(simplest, branch):
    """When the corrector fails inside the bracket of a sign change, the bifurcation is
    still reported (``located=False``, at the end point nearer the zero, the whole chord
    as its bracket); before, it vanished from the branch."""
    from hybridgait.analysis.continuation import _locate_all, _Problem

    prob = _Problem(simplest, "gamma", 1, hg.Tolerances(), "DOP853", None, "scipy", None)

    from hybridgait.analysis.continuation import _InvalidParameter

    class FailingCorrector:
        def correct(self, pred, e):
            return None

        def __getattr__(self, name):
            return getattr(prob, name)

    class CorrectorLeavingTheRange(FailingCorrector):
        def correct(self, pred, e):
            raise _InvalidParameter("the corrector crossed the parameter's edge")

    us = [np.r_[simplest.hybrid.section.reduce(c.state), v] for v, c in zip(branch.values, branch.cycles)]
    Js = [c.jacobian for c in branch.cycles]
    (pd,) = [b for b in _locate_all(FailingCorrector(), us, Js, 1e-10, "pseudo-arclength")
             if b.kind == "period_doubling"]
    (ref,) = [b for b in branch.bifurcations if b.kind == "period_doubling"]
    assert not pd.located and ref.located and pd.index == ref.index
    assert pd.value in (branch.values[pd.index], branch.values[pd.index + 1])
    assert abs(pd.value - ref.value) < abs(branch.values[pd.index + 1] - branch.values[pd.index])
    assert pd.cycle.success and "not located" in repr(pd)
    (pd2,) = [b for b in _locate_all(CorrectorLeavingTheRange(), us, Js, 1e-10, "pseudo-arclength")
              if b.kind == "period_doubling"]
    assert not pd2.located and pd2.value == pd.value


def test_natural_and_arclength_agree(simplest, simplest_cycle, branch):
    nat = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.016, method="natural", step=1e-3)
    assert nat.success
    (a,) = [b.value for b in nat.bifurcations if b.kind == "period_doubling"]
    (b,) = [b.value for b in branch.bifurcations if b.kind == "period_doubling"]
    assert abs(a - b) < 1e-7


def test_switch_to_period_two(simplest, branch):
    (pd,) = [b for b in branch.bifurcations if b.kind == "period_doubling"]
    b2 = switch_branch(simplest, "gamma", pd, stop=0.0165, step=3e-4)
    assert b2.period == 2 and len(b2) > 3
    c = b2.cycles[-1]
    assert c.period == 2 and c.stable
    # The two steps of the limping gait differ; both return to the start after two steps.
    assert abs(c.steps[0].step_time - c.steps[1].step_time) > 1e-3
    assert np.allclose(c.steps[1].state, c.state, atol=1e-8)


def test_find_limit_cycle_any_period(simplest, simplest_cycle):
    c3 = hg.find_limit_cycle(simplest, simplest_cycle.state, period=3)
    assert c3.success and c3.period == 3
    # A period-1 cycle is also a period-3 cycle with cubed multipliers.
    assert np.allclose(np.sort_complex(c3.multipliers), np.sort_complex(simplest_cycle.multipliers ** 3), atol=1e-8)
    # ... and the result says so; a true period-2 gait does not.
    assert "repeats after 1 step" in c3.message and c3.least_period == 1 and c3.period == 3
    w = hg.SimplestWalker(gamma=0.0165)
    p1 = hg.find_limit_cycle(w)
    x2 = hg.simulate(w, p1.state + np.array([1e-3, -1e-3, 0, 0]), steps=400, record=False).impacts[-1].state_plus
    c2 = hg.find_limit_cycle(w, x2, period=2)
    assert c2.success and "repeats" not in c2.message and c2.least_period == 2
    # A period-1 gait found by a period-3 search does not start a period-3 branch.
    with pytest.raises(ValueError, match="start is a period-1 gait found by a period-3 search"):
        continue_cycles(simplest, "gamma", start=c3, stop=0.0095)


def test_bad_input_raises(simplest, simplest_cycle):
    with pytest.raises(ValueError, match="param must be one of"):
        continue_cycles(simplest, "slope", start=simplest_cycle, stop=0.02)
    with pytest.raises(ValueError, match="method"):
        continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.02, method="secant")
    with pytest.raises(ValueError, match="stop must differ"):
        continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.009)
    with pytest.raises(ValueError, match="LimitCycle"):
        continue_cycles(simplest, "gamma", start=simplest_cycle.state, stop=0.02)
    for name in ("step", "min_step", "max_step"):
        with pytest.raises(ValueError, match=f"{name} must be a finite number > 0"):
            continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.02, **{name: "abc"})


def test_a_branch_starts_at_the_edge_of_its_parameter_range():
    """The massless rimless wheel (``I = 0``, the edge of ``I >= 0``) continues in ``I``:
    ``dF/dp`` is then the one-sided second-order difference into the range (the
    central one evaluated the wheel at ``I < 0`` and raised a private exception).  Its
    points are the gaits Newton finds at their parameter values."""
    w = hg.RimlessWheel(I=0.0)
    c = hg.find_limit_cycle(w)
    for method in ("pseudo-arclength", "natural"):
        br = continue_cycles(w, "I", start=c, stop=0.05, method=method, max_points=8)
        assert br.status in ("reached_stop", "max_points") and len(br) > 3 and br.values[0] == 0.0
        assert np.all(np.diff(br.values) > 0)
        k = len(br) // 2
        direct = hg.find_limit_cycle(w.with_params(I=br.values[k]), br.cycles[k].state)
        np.testing.assert_allclose(br.cycles[k].state, direct.state, atol=1e-9)


def test_a_branch_table_keeps_its_parameter_column_named_like_a_measure(simplest, simplest_cycle):
    """A parameter named like a measure (the closed loop's commanded ``step_length``)
    keeps its column; the measure gets the ``_cycle`` suffix, as in sweep tables."""
    import dataclasses

    pytest.importorskip("pandas")
    br = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.0095, max_points=4)
    named = dataclasses.replace(br, param="step_length", values=np.linspace(0.15, 0.16, len(br)))
    df = named.to_dataframe()
    np.testing.assert_array_equal(df["step_length"], named.values)
    np.testing.assert_array_equal(df["step_length_cycle"], br.step_length)


def test_switch_branch_refuses_a_closed_loop(simplest, branch):
    pd = [b for b in branch.bifurcations if b.kind == "period_doubling"][0]
    with pytest.raises(ValueError, match="passive walkers"):
        switch_branch(simplest, "gamma", pd, stop=0.0185, controller=object())


@pytest.mark.slow
def test_period_doubling_cascade_is_feigenbaum_like(simplest, simplest_cycle):
    br = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.0185, step=5e-4)
    values = []
    pd = [b for b in br.bifurcations if b.kind == "period_doubling"][0]
    for _ in range(3):
        values.append(pd.value)
        nxt = switch_branch(simplest, "gamma", pd, stop=0.0185)
        pd = [b for b in nxt.bifurcations if b.kind == "period_doubling"][0]
    values.append(pd.value)
    d = np.diff(values)
    ratios = d[:-1] / d[1:]
    assert np.all(np.diff(values) > 0)
    # Feigenbaum's delta = 4.669...; the first ratios of a cascade approach it.
    assert 4.0 < ratios[-1] < 5.5


@pytest.mark.parametrize("backend", ["scipy", "fast"])
def test_section_follows_the_parameter_rimless_wheel(backend):
    """The rimless wheel's section lifts to the stance angle ``th = alpha``: continued
    to smaller spoke angles, each branch point must be lifted with the section at its
    own ``alpha`` (the start one's would put the spoke beyond ``alpha``, outside the
    state domain).  Reference: the closed-form fixed point of the rimless wheel
    (``fixed_point_rate``, McGeer 1990)."""
    if backend == "fast":
        pytest.importorskip("numba")
    wheel = hg.RimlessWheel()
    start = hg.find_limit_cycle(wheel, wheel.default_guess(), backend=backend)
    br = continue_cycles(wheel, "alpha", start=start, stop=0.36, step=0.01, detect=False,
                         backend=backend)
    assert br.success and br.values[-1] == 0.36 and len(br.values) >= 4
    for value, c in zip(br.values, br.cycles):
        w = wheel.with_params(alpha=value)
        assert c.state[0] == pytest.approx(value, abs=1e-12)
        assert c.state[1] == pytest.approx(w.fixed_point_rate(), abs=1e-8)


@dataclass(frozen=True)
class _VerticalAngles(hg.CompassGait):
    """The compass gait in angles from the vertical (Goswami et al.'s own convention):
    ``x_v = x + (gamma, gamma, 0, 0)``.  Its post-impact surface is
    ``th_st + th_sw = 2 gamma``: its Poincaré section moves with the slope."""

    @property
    def shift(self):
        return np.array([self.gamma, self.gamma, 0.0, 0.0])

    def step_length(self, x_minus):
        return super().step_length(np.asarray(x_minus) - self.shift)

    def validate_state(self, x, name="x0"):
        super().validate_state(np.asarray(x) - self.shift, name)

    def default_guess(self):
        return super().default_guess() + self.shift

    def _build_hybrid(self):
        base, s, g2 = super()._build_hybrid(), self.shift, 2 * self.gamma
        ph = base.phases["swing"]
        wrap = lambda f: (lambda t, x: f(t, x - s))  # noqa: E731
        guards = tuple(Guard(g.name, wrap(g.fun), g.direction, g.kind,
                             None if g.armed is None else wrap(g.armed), g.reason) for g in ph.guards)
        swing = Phase("swing", ph.state_names, wrap(ph.rhs), guards, jacobian=wrap(ph.jacobian))
        tr = base.transitions[0]

        def reset(t, x):
            r = tr.reset(t, x - s)
            return ResetResult(r.state + s, r.impulse, r.ok, r.reason)

        heel = Transition("swing", tr.guard, "swing", reset, ends_step=True,
                          reset_jacobian=wrap(tr.reset_jacobian))
        section = Section(("th_st", "dth_st", "dth_sw"), reduce=lambda x: np.array([x[0], x[2], x[3]]),
                          lift=lambda z: np.array([z[0], g2 - z[0], z[1], z[2]]))
        return HybridSystem(base.state_names, {"swing": swing}, (heel,), "swing", section)


def test_branch_switching_on_a_walker_whose_section_moves_with_the_parameter():
    """The compass gait's period doubling in the slope (Goswami et al. 1996), located,
    switched and continued in angles from the vertical: every point of the period-two
    branch is a full-state fixed point of two steps, on the post-impact surface of its
    own slope, and is the compass gait's period-two gait, shifted.  (A guess lifted with
    another slope's section is re-reduced by Newton at the right one, so a stale section
    only misleads the predictor here; where it leaves the state domain, the rimless
    wheel's test above fails on it.)"""
    walker = _VerticalAngles()
    br = continue_cycles(walker, "gamma", start=hg.find_limit_cycle(walker), stop=0.08, step=0.004)
    pd = [b for b in br.bifurcations if b.kind == "period_doubling"]
    plain_br = continue_cycles(hg.CompassGait(), "gamma", start=hg.find_limit_cycle(hg.CompassGait()),
                               stop=0.08, step=0.004)
    assert len(pd) == 1 and pd[0].value == pytest.approx(plain_br.bifurcations[0].value, abs=1e-8)
    two = switch_branch(walker, "gamma", pd[0], stop=0.079, step=0.0005)
    assert two.success and len(two.values) >= 3 and two.values[-1] == 0.079
    for value, c in zip(two.values, two.cycles):
        m = walker.with_params(gamma=value)
        x = c.state
        assert x[0] + x[1] == pytest.approx(2 * value, abs=1e-12)  # its own slope's surface
        once = hg.step_map(m, x)
        twice = hg.step_map(m, once.state)
        assert np.max(np.abs(twice.state - x)) < 1e-8 < 1e-5 < np.max(np.abs(once.state - x))
        # The same gait as the compass gait's, in its own angles.
        cg = hg.CompassGait(gamma=value)
        plain = hg.find_limit_cycle(cg, x - m.shift, period=2)
        np.testing.assert_allclose(plain.state, x - m.shift, atol=1e-8)
