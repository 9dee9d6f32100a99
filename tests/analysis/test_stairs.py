"""Staircase gaits: the same floor step at every footfall (analysis.stairs).

References checked: the rimless wheel's staircase gait in closed form (its front tip
lands on the level at ``th = -alpha + asin(h cos(gamma) / (2 l sin alpha))``, energy
between the spoke angles, ``cos 2 alpha`` at the impact, so the fixed point and its
multiplier ``cos(2 alpha)^2`` are explicit); the energy balance of a period (impact
loss = weight x descent); the slope's gait as the limit of a vanishing step; the
converged walk over the same staircase.
"""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import StaircaseGait, find_staircase_gait, terrain_step, walk_terrain

MODELS = [hg.CompassGait(), hg.SimplestWalker(gamma=0.009), hg.RimlessWheel(), hg.KneedWalker(),
          hg.AsymmetricCompassGait(m2=5.2)]


def _unit(m):
    return getattr(m, "leg_length", getattr(m, "l", 1.0))


@pytest.mark.parametrize("model", MODELS, ids=lambda m: type(m).__name__)
def test_staircase_gait_dissipates_its_descent(model):
    # Over a period the impacts (every one: the kneed walker's knee strike too) take
    # the weight times the stance foot's vertical drop, L sin(gamma) - k h cos(gamma)^2
    # for k footfalls per map (2 for a stride): energies from the generated T, the
    # descent from geometry.  The simplest walker's gait at 0.009 rad is near its period
    # doubling (0.0151 rad on the slope): 0.002 l down is past it, 0.0005 l is not.
    h = (-0.0005 if isinstance(model, hg.SimplestWalker) else -0.002) * _unit(model)
    g = find_staircase_gait(model, h)
    assert g.success and g.stable, g.message
    r = terrain_step(model, g.state, height=h)
    np.testing.assert_allclose(r.state, g.state, rtol=0, atol=1e-9)
    loss = sum(model.energy_terms(i.state_minus, i.source)[0] - model.energy_terms(i.state_plus, i.target)[0]
               for i in r.impacts)
    assert g.footfalls == (2 if isinstance(model, hg.AsymmetricCompassGait) else 1)
    assert loss == pytest.approx(model.weight * g.descent, rel=1e-7)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: type(m).__name__)
def test_multipliers_tend_to_the_slope_gaits(model):
    # The section's dimension of largest eigenvalues of the full-state Jacobian are
    # the multipliers: at a vanishing step they are the slope gait's (Newton on the
    # section, an independent computation), and the rest vanish.
    cycle = hg.find_limit_cycle(model)
    g = find_staircase_gait(model, 1e-9 * _unit(model))
    np.testing.assert_allclose(np.sort_complex(g.multipliers), np.sort_complex(cycle.multipliers),
                               rtol=0, atol=1e-5)


def test_vanishing_step_is_the_slopes_gait(compass, compass_cycle):
    g = find_staircase_gait(compass, 1e-8)
    np.testing.assert_allclose(g.state, compass_cycle.state, rtol=0, atol=1e-6)
    np.testing.assert_allclose(np.sort_complex(g.multipliers), np.sort_complex(compass_cycle.multipliers),
                               rtol=0, atol=1e-5)


def test_a_walk_down_the_staircase_converges_to_its_gait(compass, compass_cycle):
    h = -0.002
    g = find_staircase_gait(compass, h)
    w = walk_terrain(compass, compass_cycle, heights=np.full(80, h))
    np.testing.assert_allclose(w.states[-1], g.state, rtol=0, atol=1e-9)


def test_level_staircase_is_powered_by_its_descent():
    # Level treads: no slope gait exists (gamma = 0), the steps down power the walk.
    # Start from the gait of the slope of about the same descent per step, described on
    # the level treads; over a period the impact loss is the weight times the rise.
    h = -0.01
    g_eq = math.asin(0.01 / 0.55)
    steep = hg.CompassGait(gamma=g_eq)
    level = hg.CompassGait(gamma=0.0)
    start = steep.on_ramp(hg.find_limit_cycle(steep).state, -g_eq)
    g = find_staircase_gait(level, h, start=start)
    assert g.success and g.stable, g.message
    assert g.descent == pytest.approx(-h, rel=1e-15)
    r = terrain_step(level, g.state, height=h)
    loss = level.energy_terms(r.impacts[-1].state_minus)[0] - level.energy_terms(r.state)[0]
    assert loss == pytest.approx(level.weight * g.descent, rel=1e-8)
    with pytest.raises(ValueError, match="no slope gait to start from"):
        find_staircase_gait(level, h)


def test_rimless_wheel_staircase_gait_in_closed_form():
    m = hg.RimlessWheel()
    a, gam, c2 = m.alpha, m.gamma, math.cos(2 * m.alpha)
    for h in (-0.02, 0.005):
        g = find_staircase_gait(m, h)
        assert g.success, g.message
        th1 = -a + math.asin(h * math.cos(gam) / (2 * m.l * math.sin(a)))
        th0 = th1 + 2 * a
        k = 2 * m.g / m.l * (math.cos(th0 - gam) - math.cos(th1 - gam))
        w = c2 * math.sqrt(k / (1 - c2 * c2))  # w = c2 sqrt(w^2 + k) at the fixed point
        np.testing.assert_allclose(g.state, [th0, -w], rtol=1e-9)
        assert g.multipliers[0] == pytest.approx(c2 * c2, abs=1e-6)
        assert g.step_length == pytest.approx(2 * m.l * math.sin(a) * math.cos(th1 + a), rel=1e-12)


def test_failures_are_statuses_and_bad_input_is_refused(compass, compass_cycle):
    g = find_staircase_gait(compass, 0.3)  # a step up the swing foot never clears
    assert not g.success and g.status in ("fell", "no_impact") and "the start's step" in g.message
    assert "success=False" in repr(g) and np.all(np.isnan(g.state))
    g = find_staircase_gait(compass, -0.002, max_iter=1)
    assert g.status == "not_converged" and g.iterations == 1
    for kw, match in [(dict(height=math.nan), "height must be a finite"),
                      (dict(height=-0.002, max_iter=0), "max_iter must be"),
                      (dict(height=-0.002, dgamma=2.0), "treads' slope"),
                      (dict(height=-0.002, start=[0.1, 0.2]), "start must have shape"),
                      (dict(height=-0.002, backend="gpu"), "backend must be")]:
        with pytest.raises(ValueError, match=match):
            find_staircase_gait(compass, **kw)
    with pytest.raises(ValueError, match="is a gait of CompassGait"):
        find_staircase_gait(compass.with_params(gamma=0.07), -0.002, start=compass_cycle)
    with pytest.raises(ValueError, match="passive slope walker"):
        find_staircase_gait(hg.Biped7(), -0.002)


def test_backends_agree_on_a_staircase_gait(compass):
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra")
    ref = find_staircase_gait(compass, -0.003)
    fst = find_staircase_gait(compass, -0.003, backend="fast")
    np.testing.assert_allclose(fst.state, ref.state, rtol=0, atol=1e-11)
    np.testing.assert_allclose(fst.multipliers, ref.multipliers, rtol=0, atol=1e-6)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_staircase_gait_displays_and_round_trips(compass, tmp_path, suffix):
    g = find_staircase_gait(compass, -0.002)
    assert "StaircaseGait(height=-0.002 m" in repr(g) and "Staircase gait of CompassGait" in g._repr_html_()
    assert g.speed == g.step_length / g.step_time
    hg.save(g, tmp_path / f"g{suffix}")
    back = hg.load(tmp_path / f"g{suffix}")
    assert isinstance(back, StaircaseGait) and back.model == compass
    np.testing.assert_array_equal(back.state, g.state)
    assert back.descent == g.descent


def test_staircase_branch_continues_from_each_gait(compass, compass_cycle):
    from hybridgait.analysis import staircase_gaits

    heights = [0.0, -0.004, -0.008, 0.3, -0.012]
    gaits = staircase_gaits(compass, heights)
    assert [g.success for g in gaits] == [True, True, True, False, True]
    np.testing.assert_allclose(gaits[0].state, compass_cycle.state, rtol=0, atol=1e-9)
    # After the failed entry the branch restarts from the last converged gait.
    np.testing.assert_allclose(gaits[4].state, find_staircase_gait(compass, -0.012).state,
                               rtol=0, atol=1e-9)
    # A multiplier leaves the unit circle through -1 between 0.8 and 1.2 cm down
    # (a period doubling on the staircase, as on a steeper slope).
    assert gaits[2].stable and not gaits[4].stable
    assert np.min(np.real(gaits[4].multipliers)) < -1
    with pytest.raises(ValueError, match="heights must be"):
        staircase_gaits(compass, [])


def test_gait_sensitivity_on_a_staircase(compass):
    # Linearized about the staircase itself: A's nonzero eigenvalues are the staircase
    # gait's multipliers, and a floor step and a tread tilt still act only through the
    # landing instant.  The foot at (L, y_f) lands when y_f cos d + L sin d = h cos(gamma + d)
    # on treads d steeper, so dt/dd = -(L + h sin gamma) / y_f' and dt/dh = cos(gamma) / y_f':
    # B_h = -cos(gamma) / (L + h sin(gamma)) B_slope (on the slope, h = 0, the ratio of
    # test_floor_steps).
    from hybridgait.analysis import gait_sensitivity

    g = find_staircase_gait(compass, -0.004)
    by_h = gait_sensitivity(compass, g, disturbance="height")
    by_s = gait_sensitivity(compass, g)
    eig = np.linalg.eigvals(by_h.A)
    np.testing.assert_allclose(np.sort_complex(eig[np.argsort(-np.abs(eig))][:3]),
                               np.sort_complex(g.multipliers), rtol=0, atol=1e-6)
    gam, h = compass.gamma, g.height
    np.testing.assert_allclose(by_h.B, -math.cos(gam) / (g.step_length + h * math.sin(gam)) * by_s.B,
                               rtol=1e-5, atol=1e-8)
    # A tenth of a millimetre less down, linearly and nonlinearly.
    r = terrain_step(compass, g.state, height=-0.004 + 1e-4)
    np.testing.assert_allclose(r.state - g.state, by_h.B * 1e-4, rtol=0, atol=2e-3 * 1e-4)
    assert by_h.norm() > 0


def test_default_start_is_the_treads_slope_gait():
    # Level model, 3-degree treads through dgamma: the same staircase gait as the
    # 3-degree model's, described from the level normal.
    m = hg.CompassGait()
    level = m.with_params(gamma=0.0)
    a = find_staircase_gait(level, -0.002, dgamma=m.gamma)
    b = find_staircase_gait(m, -0.002)
    np.testing.assert_allclose(a.state, m.on_ramp(b.state, -m.gamma), rtol=0, atol=1e-10)
    assert a.descent == pytest.approx(b.descent, rel=1e-12)


def test_continuation_over_states_off_the_slope_check():
    # The rimless wheel's staircase gaits up a step start beyond th = alpha, which the
    # one-slope start check refuses: continuing from them must not raise.
    from hybridgait.analysis import gait_sensitivity, staircase_gaits

    m = hg.RimlessWheel()
    gaits = staircase_gaits(m, [0.0025, 0.005, 0.0075])
    assert all(g.success for g in gaits) and gaits[-1].state[0] > m.alpha
    assert find_staircase_gait(m, 0.0075, start=gaits[-1]).iterations == 0
    gs = gait_sensitivity(m, gaits[-1], disturbance="height")
    assert gs.height == 0.0075 and "on a staircase" in repr(gs)


def test_beyond_the_fold_is_not_a_fall(compass):
    # The step-up branch ends in a fold (a multiplier through +1) near 1.33 cm; Newton
    # beyond it fails as Newton, not as a physical fall.
    from hybridgait.analysis import staircase_gaits

    near, beyond = staircase_gaits(compass, [0.0132, 0.0134])
    assert near.success and max(np.real(near.multipliers)) > 0.8
    assert not beyond.success and beyond.status in ("not_converged", "diverged", "singular")
    far = find_staircase_gait(compass, 0.014)
    assert far.status in ("not_converged", "diverged", "singular") and "iteration" in far.message
