"""The Markov chain of Byl and Tedrake (2009) on floor steps (``DiscreteHeights``).

After a floor step the post-impact state is off the slope's Poincaré section: its
trailing foot lies on the old level, below or above the new stance foot.  The chain
keeps the section's coordinates and lifts them onto each floor step's own section
(``Walker.hybrid_on_ground(level).section``).  Checked here:

- every model's post-impact state of a floor step lies on that section (lift and
  reduce are inverse there, to rounding), with the trailing foot on its level behind
  the stance foot, from the model's generated points;
- configurations that no footfall on a level reaches have no lift (NaN), and the chain
  gives those (cell, point) pairs no weight;
- Monte Carlo on discrete floor steps (``first_passage(terrain=DiscreteHeights)``)
  reproduces the rimless wheel's closed form walk by walk, and the chain converges to
  its MFPT; its failure probabilities are the closed form's vaulting condition;
- the compass gait's chain rises towards the Monte Carlo MFPT as it is refined, covers
  the images of sampled states, and recomputes its failure probabilities with the public terrain step.
"""
import math

import numpy as np
import pytest

import _rimless
import hybridgait as hg
from hybridgait.analysis import DiscreteHeights, first_passage, markov_mfpt, terrain_step

MODELS = [hg.CompassGait(), hg.SimplestWalker(gamma=0.009), hg.RimlessWheel(), hg.KneedWalker(),
          hg.AsymmetricCompassGait(m2=5.2)]


def _name(m):
    return type(m).__name__


def _backend():
    fast = pytest.importorskip("hybridgait.fast")
    return "fast" if fast.available() else "scipy"


@pytest.fixture(scope="module", params=MODELS, ids=_name)
def gait(request):
    m = request.param
    return m, hg.find_limit_cycle(m)


def trailing_foot(model, x):
    """The trailing foot right after a footfall, from the model's generated points (the
    rimless wheel's rear spoke tip: the front spoke's tip mirrored about the stance
    spoke, whose points are at ``th`` and ``th + 2 alpha``)."""
    pts = model.points(x)
    if isinstance(model, hg.RimlessWheel):
        hub, front = pts["hub"], pts["front_foot"]
        d = np.array([math.sin(x[0]), -math.cos(x[0])])  # hub to stance foot, unit
        v = front - hub
        return hub + 2 * np.dot(v, d) * d - v  # the reflection of the front spoke
    return pts["swing_foot"]


@pytest.mark.parametrize("h", [-0.006, 0.003])
def test_post_impact_states_lie_on_the_floor_step_section(gait, h):
    m, cycle = gait
    h = h / 10 if isinstance(m, hg.SimplestWalker) else h  # its legs are 1, its steps 0.2
    level = h * math.cos(m.gamma)
    r = terrain_step(m, cycle.state, 0.0, height=h)
    assert r.success
    sec = m.hybrid_on_ground(level).section
    assert sec.names == m.hybrid.section.names and sec is not m.hybrid.section
    np.testing.assert_allclose(sec.lift(sec.reduce(r.state)), r.state, rtol=0, atol=1e-12)
    x_f, y_f = trailing_foot(m, r.state)
    assert y_f == pytest.approx(-level, abs=1e-11) and x_f < 0
    # Off the slope's section: the slope section's lift puts the foot elsewhere.
    assert np.max(np.abs(m.hybrid.section.lift(sec.reduce(r.state)) - r.state)) > 1e-4
    assert m.hybrid_on_ground(0.0).section is m.hybrid.section


def test_a_footfall_that_no_configuration_reaches_has_no_lift():
    # The compass gait's trailing foot is l (cos th_sw - cos th_st) below the stance
    # foot: a step up of g needs cos th_st <= 1 - g / l.  With the stance leg
    # along the slope normal, only a step down lands, and its trailing foot is behind: the lift
    # finds it where Newton's method from the slope section (th_sw = -th_st, the
    # foot beside the stance foot, where its height is stationary) cannot.
    m = hg.CompassGait()
    up = m.hybrid_on_ground(0.01).section
    assert np.all(np.isnan(up.lift(np.array([0.05, -1.0, -0.5]))))  # needs cos th_st <= 0.99
    x = up.lift(np.array([0.2, -1.0, -0.5]))
    assert trailing_foot(m, x)[1] == pytest.approx(-0.01, abs=1e-13) and trailing_foot(m, x)[0] < 0
    down = m.hybrid_on_ground(-0.002).section
    # 1e-4 and 1e-5: a start so flat that Newton's first step throws the leg turns away
    for th in (0.0, 1e-4, 1e-5, -0.004, 0.3, -0.3):
        x = down.lift(np.array([th, -1.0, -0.5]))
        x_f, y_f = trailing_foot(m, x)
        assert y_f == pytest.approx(0.002, abs=1e-13) and x_f < 0
        np.testing.assert_array_equal(x[[0, 2, 3]], [th, -1.0, -0.5])
        # the trailing leg swings back, by the closed form
        assert x[1] == pytest.approx(-math.acos(math.cos(th) - 0.002 / (m.a + m.b)), abs=1e-12)


def test_discrete_heights():
    t = DiscreteHeights.gaussian(0.01, 5)
    assert t.heights[2] == 0.0 and t.mean == pytest.approx(0.0, abs=1e-18)
    assert 0.9 * 0.01 < t.std < 0.01
    np.testing.assert_array_equal(t.values, t.heights)
    assert "5 floor steps" in repr(t) and "length units" in repr(t)
    with pytest.raises(ValueError, match="heights must be finite and strictly increasing"):
        DiscreteHeights((0.01, 0.0), (0.5, 0.5))
    with pytest.raises(ValueError, match="sum to 1"):
        DiscreteHeights((0.0, 0.01), (0.5, 0.6))
    with pytest.raises(ValueError, match="sigma must be a finite number > 0 length units"):
        DiscreteHeights.gaussian(-0.01)
    draws = t.sample(np.random.default_rng(0), 20_000)
    assert set(np.unique(draws)) == set(t.heights)
    assert abs(np.mean(draws == t.heights[0]) - 0.2) < 0.02


# -- the rimless wheel, in closed form (tests/analysis/_rimless.py) ---------------------
@pytest.fixture(scope="module")
def wheel():
    m = hg.RimlessWheel()
    return m, hg.find_limit_cycle(m)


WHEEL_TERRAIN = DiscreteHeights.gaussian(0.02, 7)


def test_discrete_floor_step_walks_match_closed_form(wheel):
    # first_passage draws each walk's floor steps from its own second stream
    # default_rng([seed, i, 1]) (one uniform number a step); the slopes stay nominal.
    m, cycle = wheel
    fp = first_passage(m, cycle, terrain=WHEEL_TERRAIN, walkers=12, max_steps=150, seed=4)
    H = np.array([WHEEL_TERRAIN.sample(np.random.default_rng([4, i, 1]), 150) for i in range(12)])
    attempts, failed = _rimless.walks(m, abs(cycle.state[1]), lambda k: m.gamma, lambda k: H[:, k], 12, 150)
    np.testing.assert_array_equal(fp.steps + fp.failed, attempts)
    np.testing.assert_array_equal(fp.failed, failed)
    assert fp.failures >= 6 and fp.sigma == 0 and fp.height_sigma == pytest.approx(WHEEL_TERRAIN.std)
    assert fp.terrain == WHEEL_TERRAIN and "7 floor steps" in repr(fp)
    same = first_passage(m, cycle, terrain=WHEEL_TERRAIN, sigma=0.0, walkers=12, max_steps=150, seed=4)
    np.testing.assert_array_equal(same.steps, fp.steps)  # sigma=0 is the nominal slope it walks on
    with pytest.raises(ValueError, match="give the floor steps once"):
        first_passage(m, cycle, terrain=WHEEL_TERRAIN, height_sigma=0.01)
    with pytest.raises(ValueError, match="walks on the nominal slope"):
        first_passage(m, cycle, terrain=WHEEL_TERRAIN, sigma=0.01)


def test_failure_probability_is_the_vaulting_condition_on_each_level(wheel):
    # From (landed on floor step j, rate w) the stance spoke is at
    # th_j = alpha + asin(h_j cos(gamma) / (2 l sin alpha)) and the next step fails
    # exactly when the wheel cannot vault over it, whatever the next step: 0 or 1.
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=WHEEL_TERRAIN, mesh=30)
    (w,) = r.grid
    for j, h in enumerate(WHEEL_TERRAIN.heights):
        _rimless.assert_vaulting(m, w, r.fail_probability[j], m.gamma, h)
    assert r.leave_share == 0.0 and "floor_steps=7" in repr(r)
    html = r._repr_html_()
    assert "floor steps" in html
    std_row = html.split("floor step std")[1].split("</tr>")[0]
    assert f"{WHEEL_TERRAIN.std:.6g}"[:5] in std_row and ">m<" in std_row.replace(" ", "")


def test_chain_on_floor_steps_converges_to_the_closed_form_mfpt(wheel):
    # The grid and the refined reachable-set mesh (default settings) both land within
    # 1 % of a closed-form Monte Carlo of 1e5 walks (its own error about 0.3 %).
    m, cycle = wheel
    ref = _rimless.mfpt(m, abs(cycle.state[1]), WHEEL_TERRAIN)
    grid = markov_mfpt(m, cycle, terrain=WHEEL_TERRAIN, mesh=800, backend=_backend())
    reach = markov_mfpt(m, cycle, terrain=WHEEL_TERRAIN, backend=_backend())
    assert grid.mfpt == pytest.approx(ref, rel=0.01)
    assert reach.mfpt == pytest.approx(ref, rel=0.01)
    assert grid.maps == 49 * 800 + 7 and grid.failed_maps == 0


def test_floor_step_chain_is_the_same_on_both_backends(wheel):
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra")
    m, cycle = wheel
    a = markov_mfpt(m, cycle, terrain=WHEEL_TERRAIN, mesh=40)
    b = markov_mfpt(m, cycle, terrain=WHEEL_TERRAIN, mesh=40, backend="fast")
    np.testing.assert_array_equal(a.fail_probability, b.fail_probability)
    np.testing.assert_allclose(b.expected_steps, a.expected_steps, rtol=1e-6)
    assert b.mfpt == pytest.approx(a.mfpt, rel=1e-7)


def test_floor_step_chain_round_trips_on_disk(wheel, tmp_path):
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=WHEEL_TERRAIN, mesh=20)
    hg.save(r, tmp_path / "chain.json")
    back = hg.load(tmp_path / "chain.json")
    assert back.terrain == WHEEL_TERRAIN and isinstance(back.terrain, DiscreteHeights)
    assert back.mfpt == r.mfpt
    np.testing.assert_array_equal(back.expected_steps, r.expected_steps)


# -- the compass gait: a 3-D section, a reachable-set mesh ---------------------------
COMPASS_HEIGHTS = DiscreteHeights.gaussian(0.006, 7)


@pytest.fixture(scope="module")
def compass():
    m = hg.CompassGait()
    return m, hg.find_limit_cycle(m)


@pytest.fixture(scope="module")
def compass_chain(compass):
    m, cycle = compass
    return markov_mfpt(m, cycle, terrain=COMPASS_HEIGHTS, radius=1.0, refine=3, backend=_backend())


def test_compass_chain_on_floor_steps_covers_and_recomputes_its_images(compass, compass_chain):
    # Every sampled chain state's image, recomputed with the public terrain step from
    # the state lifted onto its own floor step's section, is within the radius of a
    # mesh point, and the chain's failure probability is the direct steps'.  Half of
    # the mesh has the stance leg ahead of the slope normal: on a step up no footfall
    # reaches those points (their trailing foot would be in front), and the chain
    # gives them no weight, so that next to nothing leaves the mesh.
    from scipy.spatial import cKDTree

    from hybridgait.analysis.markov import _stationary_cov, _whitener

    m, cycle = compass
    r = compass_chain
    assert r.complete and r.leave_share < 1e-2 and r.failed_maps == 0
    zs = m.hybrid.section.reduce(cycle.state)
    white = _whitener(_stationary_cov(m, cycle, COMPASS_HEIGHTS, zs, None), zs)
    tree = cKDTree(white(r.points))
    heights, prob = np.asarray(COMPASS_HEIGHTS.heights), np.asarray(COMPASS_HEIGHTS.probabilities)
    secs = [m.hybrid_on_ground(h * math.cos(m.gamma)).section for h in heights]
    up = [j for j, h in enumerate(heights) if h > 0]
    ahead = r.points[:, 0] < 0
    assert 0.2 < ahead.mean() < 0.8
    for j in up:
        assert all(np.isnan(secs[j].lift(z)).all() for z in r.points[ahead][:20])
        # no state: never reached, and reported as such
        none = np.array([np.isnan(secs[j].lift(z)).all() for z in r.points])
        assert np.isnan(r.expected_steps[j, none]).all() and np.isfinite(r.expected_steps[j, ~none]).all()
        np.testing.assert_allclose(r.leave_probability[j, none], 1.0, rtol=1e-14)
        assert np.all(r.quasi_stationary[j, none] == 0.0)
    rng = np.random.default_rng(2)
    checked = 0
    for p in rng.choice(np.flatnonzero(~ahead), size=10, replace=False):
        states = [j for j in range(7) if np.isfinite(secs[j].lift(r.points[p])).all()]
        for j in rng.choice(states, size=2, replace=False):
            s = secs[j].lift(r.points[p])
            fails = 0.0
            for i in range(7):
                step = terrain_step(m, s, 0.0, height=heights[i])
                if not step.success:
                    fails += prob[i]
                    continue
                dist, _ = tree.query(white(m.hybrid.section.reduce(step.state)[None]))
                assert dist[0] <= 1.0 * (1 + 1e-9)
            assert r.fail_probability[j, p] == pytest.approx(fails, abs=1e-12)
            checked += 1
    assert checked == 20


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_a_chain_with_no_state_points_round_trips_on_disk(compass_chain, tmp_path, suffix):
    # NaN expected steps (the no-state pairs) survive both formats.
    r = compass_chain
    assert np.isnan(r.expected_steps).any()
    hg.save(r, tmp_path / f"chain{suffix}")
    back = hg.load(tmp_path / f"chain{suffix}")
    np.testing.assert_array_equal(back.expected_steps, r.expected_steps)  # NaN where NaN
    assert back.terrain == COMPASS_HEIGHTS and back.mfpt == r.mfpt and back.history == r.history


def test_compass_chain_on_floor_steps_rises_towards_monte_carlo(compass, compass_chain):
    # Refinement raises the MFPT round by round towards a 4000-walker Monte Carlo on
    # the same discrete floor steps (about 8.2 steps), from below (interpolation
    # smears the boundary of the states that fall, docs/terrain.md): after three
    # rounds from radius 1 within 5 % below its 99 % interval.
    m, cycle = compass
    mc = first_passage(m, cycle, terrain=COMPASS_HEIGHTS, walkers=4000, max_steps=3000, seed=1,
                       backend=_backend())
    lo, hi = mc.mfpt_interval(0.99)
    rounds = [h.mfpt for h in compass_chain.history]
    assert len(rounds) == 4 and all(b > a for a, b in zip(rounds, rounds[1:]))
    assert 0.95 * lo < compass_chain.mfpt < hi


@pytest.mark.slow
def test_compass_chain_on_floor_steps_reaches_monte_carlo(compass):
    # The default mesh (radius 0.5, ten rounds of refinement) lands within the 99 %
    # interval of a 20 000-walker Monte Carlo.
    m, cycle = compass
    r = markov_mfpt(m, cycle, terrain=COMPASS_HEIGHTS, backend=_backend())
    mc = first_passage(m, cycle, terrain=COMPASS_HEIGHTS, walkers=20_000, max_steps=3000, seed=1,
                       backend=_backend())
    lo, hi = mc.mfpt_interval(0.99)
    assert lo < r.mfpt < hi and r.leave_share < 1e-2
