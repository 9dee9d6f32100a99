"""The compass gait with unequal legs, whose step map is a stride of two footfalls.

References: with equal legs it is the compass gait of Goswami, Thuilot & Espiau
(1996), whose published numbers ``tests/test_regression.py`` checks; here the stride
map must be exactly two of its steps.  With unequal legs there is no published
number to compare with: the checks are invariants (energy in each phase, angular
momentum through each heel strike, the mirror symmetry between the legs, the exact
Jacobian against finite differences, the scaling law).
"""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hybridgait as hg
from hybridgait.analysis import (bifurcation_diagram, continue_cycles, section_jacobian,
                                 section_map_jacobian, step_jacobian, switch_branch)
from hybridgait.hybrid.integrate import integrate_phase
from hybridgait.models._generated import asymmetric_compass_gait as gen
from hybridgait.models._generated import compass_gait as cg_gen

pos = st.floats(0.1, 10.0)
frac = st.floats(0.05, 0.95)
rate = st.floats(-3.0, 3.0)


@st.composite
def walkers(draw):
    l = draw(st.floats(0.2, 2.0))
    return hg.AsymmetricCompassGait(mH=draw(pos), m1=draw(pos), a1=draw(frac) * l, m2=draw(pos),
                                    a2=draw(frac) * l, l=l, gamma=draw(st.floats(-0.3, 0.3)),
                                    g=draw(st.floats(1.0, 20.0)))


@pytest.fixture(scope="module")
def symmetric():
    cg = hg.CompassGait()
    return cg, hg.find_limit_cycle(cg), hg.AsymmetricCompassGait.from_compass_gait(cg)


def test_equal_legs_a_stride_is_two_compass_gait_steps(symmetric):
    """Goswami et al.'s symmetric gait is the stride map's fixed point; the stride's
    multipliers are the squares of the step's, its time and length twice the step's."""
    cg, step_cycle, walker = symmetric
    assert walker.symmetric
    stride = hg.find_limit_cycle(walker)
    assert stride.success and stride.stable
    np.testing.assert_allclose(stride.state, step_cycle.state, atol=1e-9)
    assert stride.step_time == pytest.approx(2 * step_cycle.step_time, rel=1e-10)
    assert stride.step_length == pytest.approx(2 * step_cycle.step_length, rel=1e-10)
    assert stride.speed == pytest.approx(step_cycle.speed, rel=1e-10)
    np.testing.assert_allclose(np.sort_complex(stride.multipliers), np.sort_complex(step_cycle.multipliers ** 2),
                               atol=1e-7)
    steps = walker.stride_steps(stride)
    np.testing.assert_allclose(steps.step_times, [step_cycle.step_time] * 2, rtol=1e-10)
    np.testing.assert_allclose(steps.step_lengths, [step_cycle.step_length] * 2, rtol=1e-10)
    assert abs(steps.time_asymmetry) < 1e-10 and abs(steps.length_asymmetry) < 1e-10


@pytest.mark.parametrize("params", [(10.0, 5.0, 0.5, 5.0, 0.5, 1.0, 9.81, 0.05),
                                    (3.0, 1.5, 0.3, 1.5, 0.3, 1.0, 9.0, -0.1)])
def test_equal_legs_equations_are_the_compass_gaits(params):
    """Two derivations (per-role legs, and the compass gait's shared leg) agree."""
    mH, m, a, _, _, l, g, gamma = params
    p_cg = (mH, m, a, l - a, g, gamma)
    rng = np.random.default_rng(7)
    for _ in range(5):
        x = rng.uniform(-1, 1, 4).tolist()
        np.testing.assert_allclose(gen.rhs(0.0, x, params), cg_gen.rhs(0.0, x, p_cg), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gen.energy(x, params), cg_gen.energy(x, p_cg), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gen.impact_heel(x[:2], params), cg_gen.impact_heel(x[:2], p_cg),
                                   rtol=1e-12, atol=1e-12)


@given(walkers(), st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), rate, rate, st.sampled_from([1, 2]))
def test_energy_conserved_in_each_phase(walker, q1, q2, w1, w2, stance):
    ph = walker.hybrid.phases[f"stance_{stance}"]
    x0 = np.array([q1, q2, w1, w2])
    res = integrate_phase(ph.rhs, 0.0, x0, (), 0.3 * math.sqrt(walker.l / walker.g), hg.Tolerances())
    E0, E1 = walker.energy(x0, stance), walker.energy(res.x_end, stance)
    scale = walker.g * (walker.mH + walker.m1 + walker.m2) * walker.l + abs(E0)
    assert abs(E1 - E0) / scale < 1e-9


@given(walkers(), st.floats(0.05, 0.6), rate, rate, st.sampled_from([1, 2]))
def test_heel_strike_conserves_angular_momentum_with_the_legs_in_their_roles(walker, alpha, w1, w2, stance):
    """About the new contact point for the whole walker, about the hip for the
    trailing leg, with each leg's own mass before (stance leg ``stance``) and after
    (the legs swapped); kinetic energy is never created."""
    xm = np.array([-alpha, alpha, w1, w2])
    xp = walker.heel_strike(xm, stance).state
    legs = {1: (walker.m1, walker.a1), 2: (walker.m2, walker.a2)}
    u = lambda th: np.array([-math.sin(th), math.cos(th)])  # noqa: E731

    def masses(q, st_leg):
        (ms, a_s), (mw, a_w) = legs[st_leg], legs[3 - st_leg]
        hip = walker.l * u(q[0])
        return [(walker.mH, hip), (ms, a_s * u(q[0])), (mw, hip - (walker.l - a_w) * u(q[1]))]

    def momentum(q, dq, st_leg, about, which=(0, 1, 2)):
        h, H = 1e-7, 0.0
        for i in which:
            m, r = masses(q, st_leg)[i]
            v = (masses(q + h * dq, st_leg)[i][1] - masses(q - h * dq, st_leg)[i][1]) / (2 * h)
            d = r - about
            H += m * (d[0] * v[1] - d[1] * v[0])
        return H

    after = 3 - stance
    scale = (walker.mH + walker.m1 + walker.m2) * walker.l ** 2 * (abs(w1) + abs(w2) + 1)
    foot = walker.points(xm)["swing_foot"]
    assert abs(momentum(xp[:2], xp[2:], after, np.zeros(2))
               - momentum(xm[:2], xm[2:], stance, foot)) < 1e-7 * scale
    h_before = momentum(xm[:2], xm[2:], stance, walker.points(xm)["hip"], which=(1,))
    h_after = momentum(xp[:2], xp[2:], after, walker.points(xp)["hip"], which=(2,))
    assert abs(h_after - h_before) < 1e-7 * scale
    T = lambda x, s: walker.energy(x, s) - walker.energy(np.r_[x[:2], 0.0, 0.0], s)  # noqa: E731
    assert T(xp, after) <= T(xm, stance) * (1 + 1e-12) + 1e-12


@pytest.fixture(scope="module")
def heavy_leg():
    walker = hg.AsymmetricCompassGait(m2=5.2)
    cycle = hg.find_limit_cycle(walker)
    assert cycle.success
    return walker, cycle


def test_unequal_legs_walk_asymmetrically(heavy_leg):
    walker, cycle = heavy_leg
    steps = walker.stride_steps(cycle)
    assert steps.time_asymmetry > 0.01 and steps.length_asymmetry < -0.01
    assert sum(steps.step_times) == pytest.approx(cycle.step_time, rel=1e-12)
    assert sum(steps.step_lengths) == pytest.approx(cycle.step_length, rel=1e-12)
    # The stride is one map with two heel strikes, the first inside the step.
    r = hg.step_map(walker, cycle.state)
    assert [(i.source, i.target, i.ends_step, i.footfall) for i in r.impacts] == [
        ("stance_1", "stance_2", False, True), ("stance_2", "stance_1", True, True)]


def test_swapping_the_legs_shifts_the_gait_by_one_step(heavy_leg):
    """Relabelling is an involution: the walker with legs 1 and 2 exchanged walks the
    same gait started half a stride later (its fixed point is the mid-stride state),
    with the two steps exchanged."""
    walker, cycle = heavy_leg
    mirror = walker.with_params(m1=walker.m2, a1=walker.a2, m2=walker.m1, a2=walker.a1)
    mid = hg.step_map(walker, cycle.state).impacts[0].state_plus
    other = hg.find_limit_cycle(mirror, mid)
    assert other.success and other.iterations <= 1
    np.testing.assert_allclose(other.state, mid, atol=1e-9)
    np.testing.assert_allclose(mirror.stride_steps(other).step_times, walker.stride_steps(cycle).step_times[::-1],
                               rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(other.multipliers), np.sort_complex(cycle.multipliers), atol=1e-7)


def test_exact_stride_jacobian_saltates_at_the_mid_stride_heel_strike(heavy_leg):
    walker, cycle = heavy_leg
    z = walker.hybrid.section.reduce(cycle.state)
    _, J, (sj,) = section_map_jacobian(walker, z)
    np.testing.assert_allclose(J, section_jacobian(walker, z), atol=1e-6)
    assert sj.step_length == pytest.approx(cycle.step_length, rel=1e-10)
    full = step_jacobian(walker, cycle.state)
    assert full.step_time == pytest.approx(cycle.step_time, rel=1e-10)


def test_period_doubling_of_the_stride_in_the_leg_mass():
    """Loading leg 2 drives a stride multiplier through -1, located on the branch as a
    period doubling, where a gait of period two strides (four steps) branches off."""
    walker = hg.AsymmetricCompassGait()
    br = continue_cycles(walker, "m2", start=hg.find_limit_cycle(walker), stop=5.6, step=0.05, progress=False)
    assert br.success
    pd = [b for b in br.bifurcations if b.kind == "period_doubling"]
    assert len(pd) == 1 and 5.0 < pd[0].value < 5.6
    assert np.min(np.abs(pd[0].cycle.multipliers + 1)) < 1e-6
    before = [c for v, c in zip(br.values, br.cycles) if v < pd[0].value]
    after = [c for v, c in zip(br.values, br.cycles) if v > pd[0].value]
    assert all(c.stable for c in before) and not any(c.stable for c in after)
    # Switching at it: a stable gait of two different strides (supercritical).
    two = switch_branch(walker, "m2", pd[0], stop=5.43, step=0.02, progress=False)
    assert two.success and two.values[0] > pd[0].value and two.cycles[0].period == 2
    assert all(c.stable for c in two.cycles)
    m, x = walker.with_params(m2=two.values[-1]), two.cycles[-1].state
    first, second = (m.stride_steps(s) for s in two.cycles[-1].steps)
    assert abs(first.step_times[0] - second.step_times[0]) > 1e-3
    once = hg.step_map(m, x)
    twice = hg.step_map(m, once.state)
    assert np.max(np.abs(twice.state - x)) < 1e-8 < 1e-4 < np.max(np.abs(once.state - x))
    pytest.importorskip("numba")
    # The compiled stride (two phases, footfall inside the step) finds the same point.
    fast = continue_cycles(walker, "m2", start=hg.find_limit_cycle(walker, backend="fast"), stop=5.6,
                           step=0.05, progress=False, backend="fast")
    pd_fast = [b for b in fast.bifurcations if b.kind == "period_doubling"]
    assert len(pd_fast) == 1 and pd_fast[0].value == pytest.approx(pd[0].value, abs=1e-7)


def test_scaling_law():
    """Goswami et al. Table 3: k times larger, the same angles, rates / sqrt(k), step
    time * sqrt(k), stride length * k."""
    walker, k = hg.AsymmetricCompassGait(m2=5.1, a2=0.45), 2.5
    c = hg.find_limit_cycle(walker)
    big = hg.find_limit_cycle(walker.scaled(k))
    np.testing.assert_allclose(big.state, c.state * [1, 1, k ** -0.5, k ** -0.5], atol=1e-9)
    assert big.step_time == pytest.approx(c.step_time * math.sqrt(k), rel=1e-9)
    assert big.step_length == pytest.approx(c.step_length * k, rel=1e-9)


def test_plots_and_diagram_count_both_footfalls(heavy_leg):
    walker, cycle = heavy_leg
    traj = hg.simulate(walker, cycle.state, steps=2)
    assert len(traj.footfalls) == 4 and len(traj.heel_strikes) == 2
    from hybridgait.plotting.animation import _piece_offsets

    offsets, parity = _piece_offsets(walker, traj)
    L1, L2 = walker.stride_steps(cycle).step_lengths
    np.testing.assert_allclose(np.diff(offsets), [L1, L2, L1, L2], rtol=1e-9)
    assert list(parity) == [0, 1, 0, 1, 0]
    d = bifurcation_diagram(walker, "gamma", [walker.gamma], transient=1, record=2, x0=cycle.state)
    np.testing.assert_allclose(d.step_length[0], [cycle.step_length] * 2, rtol=1e-9)


def test_bad_parameters_and_unsupported_uses_are_clear_errors(heavy_leg):
    with pytest.raises(ValueError, match=r"a2 must be in \(0, l\) = \(0, 1.0\) m"):
        hg.AsymmetricCompassGait(a2=1.0)
    with pytest.raises(ValueError, match="m1 must be > 0 kg"):
        hg.AsymmetricCompassGait(m1=0.0)
    with pytest.raises(ValueError, match="needs a CompassGait, got SimplestWalker"):
        hg.AsymmetricCompassGait.from_compass_gait(hg.SimplestWalker())
    with pytest.raises(ValueError, match="changes leg 2 only"):
        hg.AsymmetricCompassGait.from_compass_gait(hg.CompassGait(), m1=3.0)
    with pytest.raises(ValueError, match="leg must be 1 or 2"):
        hg.AsymmetricCompassGait().p_stance(3)
    walker, cycle = heavy_leg
    fell = hg.step_map(walker, np.array([0.3, -0.3, 3.0, 0.0]))
    assert fell.status == "fell"
    with pytest.raises(ValueError, match="needs a completed stride"):
        walker.stride_steps(fell)


def test_results_on_disk_keep_the_model_and_the_footfalls(heavy_leg, tmp_path):
    walker, cycle = heavy_leg
    traj = hg.simulate(walker, cycle.state, steps=1)
    for ext in ("json", "npz"):
        hg.save(traj, tmp_path / f"t.{ext}")
        back = hg.load(tmp_path / f"t.{ext}")
        assert back.model == walker
        assert [(i.ends_step, i.footfall) for i in back.impacts] == [(False, True), (True, True)]


def test_compiled_batches_with_per_row_leg_masses(heavy_leg):
    """The stride kernel reads each row's parameters with the legs exchanged in its
    second phase: a batch over ``m2`` against single reference maps."""
    pytest.importorskip("numba")
    from hybridgait import fast

    walker, cycle = heavy_leg
    m2 = np.array([5.0, 5.2, 6.0])
    res = fast.step_map_batch(walker, np.tile(cycle.state, (3, 1)), steps=1, keep=1, params={"m2": m2})
    for k, v in enumerate(m2):
        ref = hg.step_map(walker.with_params(m2=v), cycle.state)
        np.testing.assert_allclose(res.states[k, -1], ref.state, atol=1e-12)
