"""Continuation, bifurcation detection and branch switching on the simplest walker."""
import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import Branch, continue_cycles, switch_branch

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


def test_bad_input_raises(simplest, simplest_cycle):
    with pytest.raises(ValueError, match="param must be one of"):
        continue_cycles(simplest, "slope", start=simplest_cycle, stop=0.02)
    with pytest.raises(ValueError, match="method"):
        continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.02, method="secant")
    with pytest.raises(ValueError, match="stop must differ"):
        continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.009)
    with pytest.raises(ValueError, match="LimitCycle"):
        continue_cycles(simplest, "gamma", start=simplest_cycle.state, stop=0.02)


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
