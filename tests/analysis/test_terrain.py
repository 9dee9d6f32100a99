"""Walking on random slopes: ramps per step, gait sensitivity, first-passage times.

References checked: the rimless wheel's closed-form step-to-step map (McGeer 1990;
Coleman 1998), which on a ramp per step is still closed-form, so every terrain walk
and every first-passage time of the library can be recomputed independently; and
the invariants of the terrain map (energy and rotation of the frame, the landing
constraint, the linear response against the nonlinear one).  No published MFPT or
gait sensitivity norm is reproduced (docs/validation.md says why).
"""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import step_jacobian
from hybridgait.analysis.terrain import (DiscreteSlopes, FirstPassage, first_passage, gait_sensitivity,
                                         gait_sensitivity_norm, terrain_step, walk_terrain)

SLOPE_MODELS = [hg.CompassGait(), hg.SimplestWalker(gamma=0.009), hg.RimlessWheel(),
                hg.KneedWalker(), hg.AsymmetricCompassGait(m2=5.2)]


@pytest.fixture(scope="module")
def wheel():
    m = hg.RimlessWheel()
    return m, hg.find_limit_cycle(m)


@pytest.fixture(scope="module")
def compass_gs(compass, compass_cycle):
    return gait_sensitivity(compass, compass_cycle)


# -- the frame change -----------------------------------------------------------------
@pytest.mark.parametrize("model", SLOPE_MODELS, ids=lambda m: type(m).__name__)
def test_on_ramp_keeps_the_configuration(model):
    x = np.asarray(model.default_guess(), float)
    for d in (-0.03, 0.011, 0.05):
        y = model.on_ramp(x, d)
        # The same configuration and velocities: same energy on the steeper ramp.
        assert model.with_params(gamma=model.gamma + d).energy(y) == pytest.approx(model.energy(x),
                                                                                 rel=1e-13)
        np.testing.assert_allclose(model.on_ramp(y, -d), x, rtol=0, atol=1e-15)  # inverse pair
        moved = [model.state_names.index(n) for n in model.slope_angles]
        np.testing.assert_allclose((y - x)[moved], d, rtol=1e-12)
        kept = np.setdiff1d(np.arange(x.size), moved)
        np.testing.assert_array_equal(y[kept], x[kept])  # rates (and relative angles) unchanged


def test_on_ramp_and_terrain_refuse_a_model_without_slope_angles():
    robot = hg.Biped7()
    with pytest.raises(ValueError, match="cannot be put on a ramp"):
        robot.on_ramp(np.zeros(len(robot.state_names)), 0.01)
    with pytest.raises(ValueError, match="passive slope walker"):
        first_passage(robot, np.zeros(len(robot.state_names)), sigma=0.01)


def test_flat_terrain_is_the_step_map(compass, compass_cycle):
    r0 = hg.step_map(compass, compass_cycle.state)
    r1 = terrain_step(compass, compass_cycle.state, 0.0)
    np.testing.assert_array_equal(r0.state, r1.state)
    assert r0.step_time == r1.step_time
    w = walk_terrain(compass, compass_cycle, np.full(3, compass.gamma))
    assert w.success and w.steps_done == 3
    np.testing.assert_allclose(w.states[-1], compass_cycle.state, atol=1e-9)


def test_landing_lies_on_the_ramp(compass, compass_cycle):
    # After landing on ramp gamma + d both feet are on it: th_st + th_sw = 0 on the
    # ramp, so in the nominal frame th_st + th_sw = -2 d.
    for d in (-0.01, 0.004, 0.02):
        r = terrain_step(compass, compass_cycle.state, d)
        assert r.success
        assert r.state[0] + r.state[1] == pytest.approx(-2 * d, abs=1e-12)


def test_constant_ramp_converges_to_that_slopes_gait(compass, compass_cycle):
    d = 0.004
    w = walk_terrain(compass, compass_cycle, np.full(40, compass.gamma + d))
    steep = hg.find_limit_cycle(compass.with_params(gamma=compass.gamma + d))
    assert w.success
    np.testing.assert_allclose(w.states[-1], compass.on_ramp(steep.state, -d), atol=1e-7)
    assert w.step_times[-1] == pytest.approx(steep.step_time, rel=1e-7)


# -- the rimless wheel, in closed form ------------------------------------------------
def wheel_closed_form(m, omega0, slopes):
    """Post-impact |rate| after each step on ramps ``slopes``, from energy and the
    impact's angular momentum, or the index of the step that rolls back."""
    c2 = math.cos(2 * m.alpha)
    w, prev, out = omega0, m.gamma, []
    for k, gk in enumerate(slopes):
        phi0, phi1 = m.alpha - prev, -m.alpha - gk  # spoke angles from the vertical
        if phi0 > 0 and w * w <= 2 * m.g / m.l * (1 - math.cos(phi0)):
            return out, k  # cannot vault over the stance spoke
        w = c2 * math.sqrt(w * w + 2 * m.g / m.l * (math.cos(phi0) - math.cos(phi1)))
        out.append(w)
        prev = gk
    return out, None


def test_rimless_wheel_walk_matches_closed_form(wheel):
    m, cycle = wheel
    slopes = m.gamma + 0.02 * np.random.default_rng(7).standard_normal(25)
    w = walk_terrain(m, cycle, slopes)
    ref, fell = wheel_closed_form(m, abs(cycle.state[1]), slopes)
    n = w.steps_done
    assert n == len(ref) and (fell is None) == w.success
    np.testing.assert_allclose(np.abs(w.states[1:, 1]), ref, rtol=1e-9)
    # The angle after each landing: alpha on the ramp it landed on.
    np.testing.assert_allclose(w.states[1:, 0], m.alpha + m.gamma - slopes[:n], atol=1e-11)


def test_rimless_wheel_first_passage_matches_closed_form(wheel):
    m, cycle = wheel
    fp = first_passage(m, cycle, sigma=0.01, walkers=24, max_steps=200, seed=3)
    assert fp.failures > 5  # the test needs falls to compare
    for i in range(fp.walkers):
        z = np.random.default_rng([3, i]).standard_normal(200)
        ref, fell = wheel_closed_form(m, abs(cycle.state[1]), m.gamma + 0.01 * z)
        assert fp.steps[i] == len(ref)
        assert fp.status[i] == ("survived" if fell is None else "fell")
    assert all(r.startswith(f"step {s}: rolled back") for r, s, f in
               zip(fp.reasons, fp.steps, fp.failed) if f)


# -- linearization ------------------------------------------------------------------
def test_sensitivity_state_jacobian_is_the_exact_step_jacobian(compass, compass_cycle, compass_gs):
    exact = step_jacobian(compass, compass_cycle.state)
    np.testing.assert_allclose(compass_gs.A, exact.jacobian, atol=2e-6)
    np.testing.assert_allclose(compass_gs.C[0], exact.time_gradient, atol=2e-6)
    # The nonzero eigenvalues of A are the gait's multipliers.
    ev = np.linalg.eigvals(compass_gs.A)
    for mu in compass_cycle.multipliers:
        assert np.min(np.abs(ev - mu)) < 1e-5
    # Landing on the ramp: d(th_st + th_sw)/d(slope) = -2, and no start state changes it.
    assert compass_gs.B[0] + compass_gs.B[1] == pytest.approx(-2.0, abs=1e-6)
    np.testing.assert_allclose(compass_gs.A[0] + compass_gs.A[1], 0.0, atol=1e-6)


def test_linear_response_matches_one_disturbed_step(compass, compass_cycle, compass_gs):
    d, n = 1e-5, 8
    slopes = np.full(n, compass.gamma)
    slopes[0] += d
    w = walk_terrain(compass, compass_cycle, slopes)
    lin = compass_gs.impulse_response(n)
    np.testing.assert_allclose((w.step_times - compass_cycle.step_time) / d, lin[:, 0],
                               atol=2e-3 * np.max(np.abs(lin)))
    np.testing.assert_allclose((w.step_lengths - compass_cycle.step_length) / d, lin[:, 1],
                               atol=2e-3 * np.max(np.abs(lin)))


def test_norm_is_the_sum_of_the_impulse_response(compass_gs):
    h = compass_gs.impulse_response(400)  # |multipliers| < 0.6: converged long before
    assert compass_gs.norm() == pytest.approx(math.sqrt(np.sum(h ** 2)), rel=1e-10)
    assert compass_gs.norm(["step_time"]) == pytest.approx(math.sqrt(np.sum(h[:, 0] ** 2)), rel=1e-10)


def test_gait_sensitivity_norm_scales_with_the_walker(compass, compass_cycle, compass_gs):
    # Scale law (Table 3 of the kneed-walker paper): times scale with sqrt(k), lengths
    # with k, angles not at all; so the step-time GSN scales with sqrt(k).
    k = 4.0
    big = compass.scaled(k)
    cyc = hg.find_limit_cycle(big)
    gsn = gait_sensitivity_norm(big, cyc, indicators=["step_time"])
    assert gsn == pytest.approx(math.sqrt(k) * compass_gs.norm(["step_time"]), rel=1e-5)


def test_gait_sensitivity_rejects_bad_input(compass, compass_cycle, compass_gs):
    with pytest.raises(ValueError, match="indicators must be"):
        gait_sensitivity(compass, compass_cycle, indicators=["speed"])
    with pytest.raises(ValueError, match="indicators must be"):
        compass_gs.norm(["dth_st"])
    two = hg.find_limit_cycle(compass, compass_cycle.state, period=2)
    with pytest.raises(ValueError, match="period-one"):
        gait_sensitivity(compass, two)
    with pytest.raises(ValueError, match="steps must be"):
        compass_gs.impulse_response(0)
    with pytest.raises(ValueError, match="not a fixed point"):
        gait_sensitivity(compass, compass_cycle.state * 1.01)


def test_unstable_gait_has_no_norm(compass_gs):
    from dataclasses import replace

    unstable = replace(compass_gs, A=1.2 * np.eye(4))
    assert unstable.spectral_radius == pytest.approx(1.2)
    with pytest.raises(ValueError, match="not stable"):
        unstable.norm()
    with pytest.raises(ValueError, match="sigma must be"):
        compass_gs.stationary_std(-1.0)


def test_stationary_spread_matches_monte_carlo(compass, compass_cycle, compass_gs):
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra")
    sigma, N, burn, K = 2e-4, 400, 15, 45
    rng = np.random.default_rng(11)
    S = np.tile(compass_cycle.state, (N, 1))
    times = []
    for k in range(K):
        d = sigma * rng.standard_normal(N)
        X = S.copy()
        X[:, :2] += d[:, None]
        res = fast.step_map_batch(compass, X, params={"gamma": compass.gamma + d})
        assert res.success.all()
        S = res.states[:, 0].copy()
        S[:, :2] -= d[:, None]
        if k >= burn:
            times.append(res.step_times[:, 0])
    std = compass_gs.stationary_std(sigma)
    # 400 x 30 correlated samples: the spread is estimated to about 2 %.
    assert np.std(np.concatenate(times)) == pytest.approx(std["step_time"], rel=0.06)
    assert np.std(S[:, 2]) == pytest.approx(std["dth_st"], rel=0.15)


# -- first passage -------------------------------------------------------------------
def test_first_passage_backends_agree(compass, compass_cycle):
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra")
    kw = dict(sigma=0.008, walkers=6, max_steps=60, seed=5)
    ref = first_passage(compass, compass_cycle, **kw)
    fst = first_passage(compass, compass_cycle, backend="fast", **kw)
    np.testing.assert_array_equal(ref.steps, fst.steps)
    np.testing.assert_array_equal(ref.status, fst.status)
    assert ref.failures >= 3
    assert [r.split(" at t")[0] for r in ref.reasons] == [r.split(" at t")[0] for r in fst.reasons]


def test_zero_noise_never_falls(wheel):
    m, cycle = wheel
    fp = first_passage(m, cycle, sigma=0.0, walkers=2, max_steps=30)
    assert list(fp.status) == ["survived", "survived"] and fp.failures == 0
    assert fp.mfpt == math.inf
    lo, hi = fp.mfpt_interval()
    # No failure in 60 attempts: P(no failure | MFPT = lo) = exp(-60 / lo) = 0.05.
    assert hi == math.inf and lo == pytest.approx(60 / -math.log(0.05), rel=1e-9)
    k, S = fp.survival()
    assert k[-1] == 30 and np.all(S == 1.0)


def test_mfpt_counts_attempts_and_survival_by_hand():
    # Walks: fell at step 4 (3 done), fell at step 6 (5 done), survived 10, fell at
    # step 1 (0 done).  Attempts 3 + 5 + 10 + 0 + 3 failing steps = 21, failures 3.
    fp = FirstPassage(np.array([3, 5, 10, 0]), np.array(["fell", "fell", "survived", "fell"], dtype=object),
                      np.full(4, "", dtype=object), 0.01, 0.0, 10, 0)
    assert fp.attempts == 21 and fp.failures == 3 and fp.mfpt == 7.0
    k, S = fp.survival()
    # At risk for step 1: 4, one falls; steps 2-4: 3, one falls at 4; steps 5-6: 2, one
    # falls at 6; steps 7-10: 1, none.
    expected = [1, 3 / 4, 3 / 4, 3 / 4, 3 / 4 * 2 / 3, 1 / 2, 1 / 2 * 1 / 2] + [1 / 4] * 4
    np.testing.assert_allclose(S, expected, rtol=1e-15)
    assert k[-1] == 10


def test_mfpt_interval_covers_at_its_confidence():
    # 2000 experiments of 40 geometric walks (p = 0.05) censored at 30 steps: the
    # 90 % interval must cover 1/p in 90 % of them (binomial sd 0.7 %).
    p, n, cap = 0.05, 40, 30
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(2000):
        life = rng.geometric(p, n)
        fell = life - 1 < cap
        fp = FirstPassage(np.minimum(life - 1, cap), np.where(fell, "fell", "survived").astype(object),
                          np.full(n, "", dtype=object), 0.01, 0.0, cap, 0)
        lo, hi = fp.mfpt_interval(0.9)
        hits += lo <= 1 / p <= hi
    assert 0.87 < hits / 2000 < 0.93


def test_mfpt_estimate_of_a_geometric_walk():
    # Synthetic walks with a known per-step failure probability p: the estimate and
    # its interval must find MFPT = 1/p, with censoring at max_steps.
    p, N, cap = 0.02, 4000, 60
    rng = np.random.default_rng(1)
    life = rng.geometric(p, N)  # step at which each walk fails
    steps = np.minimum(life - 1, cap)
    status = np.where(life - 1 < cap, "fell", "survived").astype(object)
    fp = FirstPassage(steps, status, np.full(N, "", dtype=object), 0.01, 0.0, cap, 0)
    assert fp.mfpt == pytest.approx(1 / p, rel=0.05)
    lo, hi = fp.mfpt_interval(0.99)
    assert lo < 1 / p < hi
    k, S = fp.survival()
    assert S[0] == 1.0 and np.all(np.diff(S) <= 0)
    np.testing.assert_allclose(S[1:40], (1 - p) ** k[1:40], rtol=0.06)


def test_first_passage_is_reproducible_and_partial_on_interrupt(wheel, interrupt_after):
    m, cycle = wheel
    a = first_passage(m, cycle, sigma=0.01, walkers=4, max_steps=40, seed=9)
    b = first_passage(m, cycle, sigma=0.01, walkers=6, max_steps=40, seed=9)
    np.testing.assert_array_equal(a.steps, b.steps[:4])  # walker i's slopes are its own
    from hybridgait.analysis import terrain

    interrupt_after(terrain, "terrain_step", 51)
    part = first_passage(m, cycle, sigma=0.01, walkers=4, max_steps=40, seed=9)
    assert part.interrupted and "interrupted" in set(part.status)
    assert 0 < part.steps.sum() <= 50
    assert np.all(part.steps <= a.steps)


@pytest.mark.parametrize("kw, match", [
    (dict(sigma=-0.1), "sigma must be"),
    (dict(sigma=0.5), "sigma must be <"),
    (dict(sigma=0.01, walkers=0), "walkers must be"),
    (dict(sigma=0.01, max_steps=2.5), "max_steps must be"),
    (dict(sigma=0.01, seed=-1), "seed must be"),
    (dict(sigma=0.01, backend="gpu"), "backend must be"),
    (dict(sigma=0.01, workers=0), "workers must be"),
])
def test_first_passage_rejects_bad_input(wheel, kw, match):
    m, cycle = wheel
    with pytest.raises(ValueError, match=match):
        first_passage(m, cycle, **kw)


def test_walk_terrain_rejects_bad_slopes(compass, compass_cycle):
    with pytest.raises(ValueError, match="slopes must be"):
        walk_terrain(compass, compass_cycle, [0.05, 2.0])
    with pytest.raises(ValueError, match="slopes must be"):
        walk_terrain(compass, compass_cycle, [])


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_results_round_trip_on_disk(wheel, tmp_path, suffix):
    m, cycle = wheel
    fp = first_passage(m, cycle, sigma=0.01, walkers=5, max_steps=50, seed=4)
    gs = gait_sensitivity(m, cycle)
    w = walk_terrain(m, cycle, m.gamma + 0.01 * np.arange(3))
    for obj in (fp, gs, w):
        hg.save(obj, tmp_path / f"r{suffix}")
        back = hg.load(tmp_path / f"r{suffix}")
        assert type(back) is type(obj)
    hg.save(fp, tmp_path / f"fp{suffix}")
    f2 = hg.load(tmp_path / f"fp{suffix}")
    np.testing.assert_array_equal(f2.steps, fp.steps)
    assert list(f2.status) == list(fp.status) and f2.mfpt == fp.mfpt and f2.model == m
    hg.save(gs, tmp_path / f"gs{suffix}")
    assert hg.load(tmp_path / f"gs{suffix}").norm() == gs.norm()
    assert "mfpt=" in repr(fp) and "gsn=" in repr(gs) and "First passage" in fp._repr_html_()


def test_kneed_walker_trips_on_both_backends_alike():
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra")
    m = hg.KneedWalker()
    cycle = hg.find_limit_cycle(m)
    kw = dict(sigma=0.01, walkers=3, max_steps=40, seed=1)
    ref = first_passage(m, cycle, **kw)
    fst = first_passage(m, cycle, backend="fast", **kw)
    np.testing.assert_array_equal(ref.steps, fst.steps)
    assert ref.failures == 3 and set(ref.status) == {"invalid"}  # the swing foot trips
    assert all("before knee strike" in r for r in fst.reasons)


def test_cycles_of_another_model_are_refused(compass, compass_cycle):
    steep = compass.with_params(gamma=0.07)
    for call in (lambda: gait_sensitivity(steep, compass_cycle),
                 lambda: first_passage(steep, compass_cycle, sigma=0.001, walkers=1, max_steps=1),
                 lambda: walk_terrain(steep, compass_cycle, [0.07])):
        with pytest.raises(ValueError, match="is a gait of CompassGait"):
            call()


def test_displays_carry_units_and_stay_short(compass, compass_cycle, compass_gs):
    assert "gsn=11.71" in repr(compass_gs) and "(s, m) per rad" in repr(compass_gs)
    assert compass_gs.norm("step_time") == compass_gs.norm(["step_time"])  # a name, not its letters
    assert "Gait sensitivity of CompassGait" in compass_gs._repr_html_()
    w = walk_terrain(compass, compass_cycle, compass.gamma + 0.001 * np.arange(20))
    assert len(repr(w)) < 200 and "nominal gamma" in repr(w) and "Walk of CompassGait" in w._repr_html_()
    np.testing.assert_allclose(w.deviations, 0.001 * np.arange(20), atol=1e-15)
    std = compass_gs.stationary_std(1e-3)
    assert all(type(v) is float for v in std.values())
    fp = first_passage(compass, compass_cycle, terrain=DiscreteSlopes.gaussian(0.01, 5), walkers=2,
                       max_steps=30)
    assert "terrain=5 ramps" in repr(fp) and "(step 0," not in fp.reasons[0]
    assert "5 ramps" in repr(DiscreteSlopes.gaussian(0.01, 5))
