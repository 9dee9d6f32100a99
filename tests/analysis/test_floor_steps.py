"""Floor steps: footfalls on ground above or below the ramp's extension.

The floor height variations of Hobbelen and Wisse (2007, "A disturbance rejection
measure for limit cycle walkers: the gait sensitivity norm").  No published number is
reproduced (their walkers' parameters and indicator weights differ from ours);
the checks are invariants that the offset landing guard must satisfy:

- at a vanishing offset it lands where the models' factored heel-strike guards do;
- the foot lands on the offset level, in front of the stance foot;
- a floor step and a ramp act on the walker only through the landing instant (the
  motion before the footfall does not depend on the ground), so their sensitivities
  are parallel, with the ratio of the two landing-time derivatives, ``-cos(gamma) / L``;
- on a staircase (the same step down every step) the walker settles into a gait whose
  impact loss is its weight times the vertical descent of a step;
- the rimless wheel stays closed-form on floor steps: every post-impact state of a
  walk and every fall step of a first-passage run are recomputed by hand.
"""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis.terrain import (GaitSensitivity, first_passage, gait_sensitivity,
                                         gait_sensitivity_norm, terrain_step, walk_terrain)

#: The walkers whose step map is one footfall (the stride map lands twice).
ONE_FOOTFALL = [hg.CompassGait(), hg.SimplestWalker(gamma=0.009), hg.RimlessWheel(), hg.KneedWalker()]
MODELS = ONE_FOOTFALL + [hg.AsymmetricCompassGait(m2=5.2)]


def _name(m):
    return type(m).__name__


def landing_foot(model, x_minus):
    """The striking foot's (x, y) in the stance foot's slope frame, from the model's
    generated points (independent of the guards)."""
    key = "front_foot" if isinstance(model, hg.RimlessWheel) else "swing_foot"
    return model.points(x_minus)[key]


@pytest.fixture(scope="module", params=MODELS, ids=_name)
def gait(request):
    m = request.param
    return m, hg.find_limit_cycle(m)


def test_no_floor_step_is_the_slope_walkers_own_system(gait):
    # Level 0 is the model's own hybrid system (its factored guards), not a rebuilt one
    # with the landing guard at 0, whose value is not zero right after an impact.
    m, cycle = gait
    assert m.hybrid_on_ground(0.0) is m.hybrid
    assert m.hybrid_on_ground(1e-3) is not m.hybrid
    w = walk_terrain(m, cycle, [m.gamma] * 2)
    np.testing.assert_array_equal(w.heights, [0.0, 0.0])


def test_offset_guard_lands_where_the_factored_guard_does(gait):
    # Two formulations of the footfall: the factored angle guard on the slope line and
    # the generated foot height on an offset level; at a 1e-9 offset they must agree
    # to first order in the offset (the landing-time sensitivity is O(1) here).
    m, cycle = gait
    r0 = terrain_step(m, cycle.state, 0.0)
    for h in (1e-9, -1e-9):
        r = terrain_step(m, cycle.state, height=h)
        assert r.success, r.message
        assert abs(r.step_time - r0.step_time) < 1e-7
        np.testing.assert_allclose(r.state, r0.state, rtol=0, atol=1e-7)


@pytest.mark.parametrize("h", [-0.01, 0.003])
def test_the_foot_lands_on_the_floor_step(gait, h):
    m, cycle = gait
    h = h * getattr(m, "leg_length", getattr(m, "l", 1.0))
    r = terrain_step(m, cycle.state, height=h)
    assert r.success, r.message
    footfalls = [i for i in r.impacts if i.footfall]
    assert len(footfalls) == (2 if isinstance(m, hg.AsymmetricCompassGait) else 1)
    for imp in footfalls:  # a stride lands both footfalls on a step of h
        x, y = landing_foot(m, imp.state_minus)
        assert x > 0  # in front of the stance foot
        # The level h above the ramp's line (vertically) is h cos(gamma) along its normal.
        assert y == pytest.approx(h * math.cos(m.gamma), abs=1e-9)
    # The step length is where the foot landed, along the ramp (the sum over a stride).
    assert r.step_length == pytest.approx(sum(landing_foot(m, i.state_minus)[0] for i in footfalls),
                                          abs=1e-12)


@pytest.mark.parametrize("model", ONE_FOOTFALL, ids=_name)
def test_floor_step_and_ramp_act_through_the_landing_instant(model):
    # Before the footfall the walker moves as if there were no ground ahead, so both
    # disturbances only move the landing instant t along one motion: the next state
    # responds along one direction.  With the foot at (x_f, y_f), a step h lands at
    # y_f = h cos(gamma) (dt/dh = cos(gamma) / y_f'), a ramp d steeper at
    # y_f = -x_f d (dt/dd = -x_f / y_f'): B_h = B_d dt/dh / (dt/dd) = -cos(gamma) / x_f B_d.
    cycle = hg.find_limit_cycle(model)
    by_slope = gait_sensitivity(model, cycle)
    by_height = gait_sensitivity(model, cycle, disturbance="height")
    ratio = -math.cos(model.gamma) / cycle.step_length
    np.testing.assert_allclose(by_height.B, ratio * by_slope.B, rtol=1e-5, atol=1e-8)
    t = by_height.indicators.index("step_time")
    assert by_height.D[t] == pytest.approx(ratio * by_slope.D[t], rel=1e-5)
    np.testing.assert_allclose(by_height.A, by_slope.A, rtol=0, atol=1e-6)  # the same step map
    assert by_height.disturbance == "height" and by_slope.disturbance == "slope"


def test_linear_response_to_a_floor_step(compass, compass_cycle):
    gs = gait_sensitivity(compass, compass_cycle, disturbance="height")
    h = 1e-4
    r = terrain_step(compass, compass_cycle.state, height=h)
    np.testing.assert_allclose(r.state - compass_cycle.state, gs.B * h, rtol=0, atol=2e-3 * h)
    assert r.step_time - compass_cycle.step_time == pytest.approx(gs.D[0] * h, rel=2e-3)
    assert gait_sensitivity_norm(compass, compass_cycle, disturbance="height") == gs.norm()
    # Hobbelen and Wisse's norm per unit floor height, over all later steps.
    resp = gs.impulse_response(400)
    assert gs.norm() == pytest.approx(math.sqrt(np.sum(resp ** 2)), rel=1e-10)


def test_staircase_gait_dissipates_its_descent(compass, compass_cycle):
    # The same step down every step: the walk settles into a staircase gait, and over a
    # step of it the impact loss is the weight times the vertical descent of the stance
    # foot, L sin(gamma) - h cos(gamma)^2 for a landing at slope coordinate L on the
    # line h lower (the energies come from the generated T, the descent from geometry).
    h = -0.002
    w = walk_terrain(compass, compass_cycle, heights=np.full(80, h))
    assert w.success
    s = w.states[-1]
    np.testing.assert_allclose(w.states[-2], s, rtol=0, atol=1e-12)  # settled
    r = terrain_step(compass, s, height=h)
    T_minus = compass.energy_terms(r.impacts[-1].state_minus)[0]
    T_plus = compass.energy_terms(r.state)[0]
    g = compass.gamma
    descent = r.step_length * math.sin(g) - h * math.cos(g) ** 2
    assert T_minus - T_plus == pytest.approx(compass.weight * descent, rel=1e-9)
    # Steps down feed the walker: it walks faster than on the plain slope.
    assert r.speed > compass_cycle.step_length / compass_cycle.step_time


def test_a_step_too_high_is_a_status(compass, compass_cycle):
    r = terrain_step(compass, compass_cycle.state, height=0.3)
    assert not r.success and r.status in ("fell", "no_impact")
    w = walk_terrain(compass, compass_cycle, heights=[0.0, 0.3, 0.0])
    assert w.steps_done == 1 and w.status == r.status
    assert "floor step 0.3" in w.message and w.message.startswith("step 1:")


def test_floor_steps_reject_bad_input(compass, compass_cycle):
    for bad in (math.nan, math.inf, "0.01", True):
        with pytest.raises(ValueError, match="height must be a finite real number"):
            terrain_step(compass, compass_cycle.state, height=bad)
    with pytest.raises(ValueError, match="heights must have one value per step"):
        walk_terrain(compass, compass_cycle, [0.05, 0.05], heights=[0.0])
    with pytest.raises(ValueError, match="heights must be a finite"):
        walk_terrain(compass, compass_cycle, heights=[0.0, math.nan])
    with pytest.raises(ValueError, match="give slopes"):
        walk_terrain(compass, compass_cycle)
    with pytest.raises(ValueError, match="disturbance must be one of"):
        gait_sensitivity(compass, compass_cycle, disturbance="push")
    with pytest.raises(ValueError, match="ground must be finite"):
        compass.hybrid_on_ground(math.inf)
    with pytest.raises(ValueError, match="cannot land on offset ground"):
        hg.Biped7().hybrid_on_ground(0.01)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_floor_step_results_round_trip_and_show_their_unit(compass, compass_cycle, tmp_path, suffix):
    gs = gait_sensitivity(compass, compass_cycle, disturbance="height")
    assert gs.unit == "m" and "per m" in repr(gs) and "floor height" in gs._repr_html_()
    w = walk_terrain(compass, compass_cycle, heights=[-0.001, 0.001])
    assert "floor steps -0.001 .. 0.001" in repr(w) and "floor steps" in w._repr_html_()
    hg.save(gs, tmp_path / f"gs{suffix}")
    back = hg.load(tmp_path / f"gs{suffix}")
    assert isinstance(back, GaitSensitivity) and back.disturbance == "height"
    assert back.norm() == gs.norm()
    hg.save(w, tmp_path / f"w{suffix}")
    np.testing.assert_array_equal(hg.load(tmp_path / f"w{suffix}").heights, w.heights)
    # A slope-only walk saved before floor steps existed has no heights: zeros.
    old = type(w)(w.slopes, w.states, w.step_times, w.step_lengths, w.status, w.message, compass)
    np.testing.assert_array_equal(old.heights, [0.0, 0.0])


# -- the rimless wheel, in closed form ------------------------------------------------
def wheel_on_floor_steps(m, omega0, heights):
    """Post-impact ``(|rate|, th)`` after each step of a rimless wheel on its nominal
    slope with floor steps ``heights``, from geometry, energy and the impact's angular
    momentum; and the index of the step where it cannot vault over its stance spoke.

    The front foot is ``2 l sin(alpha) sin(th + alpha)`` above the slope line through
    the stance foot, so it lands on the level ``h cos(gamma)`` (along the normal) at
    ``th = -alpha + asin(h cos(gamma) / (2 l sin alpha))``; the hub is ``l cos(th - gamma)``
    above the stance foot; the impact multiplies the rate by ``cos 2 alpha`` (point-mass
    hub) and turns the new stance spoke to ``th + 2 alpha``.
    """
    a, g, c2 = m.alpha, m.gamma, math.cos(2 * m.alpha)
    w, th, out = omega0, a, []
    for k, h in enumerate(heights):
        psi0 = th - g
        if psi0 > 0 and w * w <= 2 * m.g / m.l * (1 - math.cos(psi0)):
            return out, k
        th1 = -a + math.asin(h * math.cos(g) / (2 * m.l * math.sin(a)))
        w = c2 * math.sqrt(w * w + 2 * m.g / m.l * (math.cos(psi0) - math.cos(th1 - g)))
        th = th1 + 2 * a
        out.append((w, th))
    return out, None


@pytest.fixture(scope="module")
def wheel():
    m = hg.RimlessWheel()
    return m, hg.find_limit_cycle(m)


def test_rimless_wheel_on_floor_steps_matches_closed_form(wheel):
    m, cycle = wheel
    heights = 0.004 * np.random.default_rng(11).standard_normal(30)
    w = walk_terrain(m, cycle, heights=heights)
    ref, fell = wheel_on_floor_steps(m, abs(cycle.state[1]), heights)
    assert w.steps_done == len(ref) and (fell is None) == w.success
    ref = np.array(ref)
    np.testing.assert_allclose(np.abs(w.states[1:, 1]), ref[:, 0], rtol=1e-9)
    np.testing.assert_allclose(w.states[1:, 0], ref[:, 1], atol=1e-11)


def test_first_passage_on_floor_steps_matches_closed_form(wheel):
    m, cycle = wheel
    hs = 0.006
    fp = first_passage(m, cycle, height_sigma=hs, walkers=12, max_steps=150, seed=5)
    assert fp.failures >= 3 and fp.sigma == 0 and fp.height_sigma == hs
    for i in range(fp.walkers):  # the heights of walk i come from its own stream
        z = np.random.default_rng([5, i, 1]).standard_normal(150)
        ref, fell = wheel_on_floor_steps(m, abs(cycle.state[1]), hs * z)
        assert fp.steps[i] == len(ref)
        assert fp.status[i] == ("survived" if fell is None else "fell")
    assert "floor steps std 0.006 m" in repr(fp)


def test_floor_steps_leave_the_slopes_of_each_walk(compass, compass_cycle):
    # The slope stream is the same with and without floor steps: with a vanishing
    # floor-step spread the walks are the slope walks (to the 1e-300 step).
    kw = dict(sigma=0.003, walkers=4, max_steps=60, seed=2)
    plain = first_passage(compass, compass_cycle, **kw)
    both = first_passage(compass, compass_cycle, height_sigma=1e-300, **kw)
    np.testing.assert_array_equal(plain.steps, both.steps)
    assert list(plain.status) == list(both.status)
    # Every walk of a floor-step run is the walk over its drawn terrain.
    fp = first_passage(compass, compass_cycle, height_sigma=0.002, **kw)
    for i in range(fp.walkers):
        n = min(fp.steps[i] + 1, kw["max_steps"])
        slopes = compass.gamma + 0.003 * np.random.default_rng([2, i]).standard_normal(n)
        heights = 0.002 * np.random.default_rng([2, i, 1]).standard_normal(n)
        w = walk_terrain(compass, compass_cycle, slopes, heights=heights)
        assert w.steps_done == fp.steps[i]


def test_first_passage_floor_steps_reject_bad_input(compass, compass_cycle):
    for bad in (-0.01, math.nan, "0.01", True):
        with pytest.raises(ValueError, match="height_sigma must be a finite number >= 0"):
            first_passage(compass, compass_cycle, height_sigma=bad, walkers=1, max_steps=1)
    with pytest.raises(ValueError, match="or floor steps alone"):
        first_passage(compass, compass_cycle, walkers=1, max_steps=1)


# -- the compiled backend ---------------------------------------------------------------
def _needs_fast():
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra")
    return fast


@pytest.mark.parametrize("h", [-0.01, 0.003])
def test_backends_land_alike_on_floor_steps(gait, h):
    # The compiled guards compute the same foot height (L (cos th_st - cos th_sw), the
    # rimless wheel's 2 l sin(alpha) sin(th + alpha), the kneed walker's generated
    # points) and are located by the same Brent search: the same algorithm, so the
    # backends agree far below the integration tolerance.
    fast = _needs_fast()
    m, cycle = gait
    h = h * getattr(m, "leg_length", getattr(m, "l", 1.0))
    ref = terrain_step(m, cycle.state, 0.002, height=h)
    fst = terrain_step(m, cycle.state, 0.002, height=h, backend="fast")
    assert ref.success and fst.success, (ref.message, fst.message)
    np.testing.assert_allclose(fst.state, ref.state, rtol=0, atol=1e-12)
    assert abs(fst.step_time - ref.step_time) < 1e-12
    assert fst.step_length == pytest.approx(ref.step_length, abs=1e-12)
    # The same landing through a batch row with its level (params={"ground": ...}).
    d = 0.002
    ramp = m.with_params(gamma=m.gamma + d)
    res = fast.step_map_batch(ramp, m.on_ramp(cycle.state, d)[None],
                              params={"ground": [h * math.cos(ramp.gamma)]}, workers=1)
    assert res.success[0]
    np.testing.assert_allclose(res.states[0, 0], m.on_ramp(ref.state, d), rtol=0, atol=1e-12)
    if isinstance(m, hg.CompassGait):
        a = gait_sensitivity(m, cycle, disturbance="height")
        b = gait_sensitivity(m, cycle, disturbance="height", backend="fast")
        np.testing.assert_allclose(b.B, a.B, rtol=0, atol=1e-6)
        assert b.norm() == pytest.approx(a.norm(), rel=1e-7)


def test_first_passage_on_floor_steps_backends_agree(compass, compass_cycle):
    _needs_fast()
    kw = dict(sigma=0.002, height_sigma=0.002, walkers=6, max_steps=60, seed=3)
    ref = first_passage(compass, compass_cycle, **kw)
    fst = first_passage(compass, compass_cycle, backend="fast", **kw)
    assert ref.failures >= 2
    np.testing.assert_array_equal(ref.steps, fst.steps)
    np.testing.assert_array_equal(ref.status, fst.status)
    assert [r.split(" at t")[0] for r in ref.reasons] == [r.split(" at t")[0] for r in fst.reasons]


def test_compiled_floor_steps_refuse_what_cannot_land(compass, compass_cycle):
    fast = _needs_fast()
    from hybridgait.control import TwistingWalkingController

    robot = hg.Biped7()
    with pytest.raises(ValueError, match="cannot land on offset ground"):
        fast.step_map_fast(robot, robot.default_guess(), controller=TwistingWalkingController(robot),
                           ground=0.01)
    with pytest.raises(ValueError, match="ground must be finite"):
        fast.step_map_fast(compass, compass_cycle.state, ground=math.nan)


def test_kneed_knee_strike_sees_the_level_in_front():
    # "Knee locks with the swing foot already below the ground": in front of the stance
    # foot the ground is the landing level, on both backends.
    m = hg.KneedWalker()
    r = hg.step_map(m, hg.find_limit_cycle(m).state)
    knee = r.impacts[0]
    assert knee.kind == "knee_strike"
    x_f, y_f = m.swing_foot(knee.state_minus)
    assert x_f > 0 and y_f > 0  # the gait's knee locks with the foot in front, above the slope
    assert m.knee_strike(knee.state_minus, ground=y_f - 0.01).ok
    low = m.knee_strike(knee.state_minus, ground=y_f + 0.01)
    assert not low.ok and "below the ground in front of" in low.reason
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        return
    from hybridgait.fast._api import bind

    b = bind(m)
    for level, code in ((y_f - 0.01, 0), (y_f + 0.01, 2)):
        p = b.p.copy()
        p[-1] = level
        assert b.mod.reset(0, 0, knee.t, knee.state_minus, p, np.empty(4), np.empty(3)) == code


def test_walk_heights_reject_what_is_not_a_sequence_of_numbers(compass, compass_cycle):
    for bad in ([True, False], ["0.01", "0.0"], [[0.0, 0.0]], "0.01"):
        with pytest.raises(ValueError, match="heights must be"):
            walk_terrain(compass, compass_cycle, heights=bad)
    fast = pytest.importorskip("hybridgait.fast")
    if fast.available():
        from hybridgait.fast._api import _param_rows, kernel_params

        with pytest.raises(ValueError, match="cannot land on offset ground"):
            _param_rows(hg.Biped7(), kernel_params(hg.Biped7()), {"ground": [0.01]}, 1)


@pytest.mark.parametrize("model", MODELS, ids=_name)
def test_every_step_of_a_rough_walk_closes_its_energy_balance(model):
    # Random ramps and floor steps: over step k, E_k - E_(k+1) + W descent_k = loss_k,
    # with E = T + V of the start states in the nominal frame (V from the stance foot),
    # the stance foot's vertical drop from geometry and the impacts' losses from T.
    # Ties the slope frames, the floor steps' vertical convention and the energies.
    cycle = hg.find_limit_cycle(model)
    rng = np.random.default_rng(4)
    u = _unit_length(model)
    slopes = model.gamma + 0.002 * rng.standard_normal(8)
    heights = 0.002 * u * rng.standard_normal(8)
    w = walk_terrain(model, cycle, slopes, heights=heights)
    assert w.steps_done >= 3, w.message
    phase = "stance_1" if isinstance(model, hg.AsymmetricCompassGait) else None
    E = np.array([sum(model.energy_terms(s, phase)) if phase else model.energy(s) for s in w.states])
    np.testing.assert_allclose(E[:-1] - E[1:] + model.weight * w.descents, w.impact_losses,
                               rtol=1e-8, atol=1e-10 * model.weight * u)
    assert np.all(w.impact_losses > 0)
    assert list(w.footfalls) == [2 if phase else 1] * w.steps_done


def _unit_length(m):
    return getattr(m, "leg_length", getattr(m, "l", 1.0))
