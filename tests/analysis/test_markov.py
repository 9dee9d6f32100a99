"""The Markov-chain MFPT of Byl and Tedrake (2009) against the rimless wheel's closed form.

On a discretized terrain the rimless wheel's step-to-step map is closed-form (see
tests/analysis/test_terrain.py), so a Monte Carlo of 1e5 walks costs a fraction of a
second: it fixes the MFPT to 0.3 %, independently of the library's integration.
"""
import math

import numpy as np
import pytest

import _rimless
import hybridgait as hg
from hybridgait.analysis import first_passage
from hybridgait.analysis.markov import markov_mfpt
from hybridgait.analysis.terrain import DiscreteSlopes


@pytest.fixture(scope="module")
def wheel():
    m = hg.RimlessWheel()
    return m, hg.find_limit_cycle(m)


TERRAIN = DiscreteSlopes.gaussian(0.012, 7)


def closed_form_mfpt(m, omega0, terrain, N=100_000, K=5000, seed=0, prev0=None):
    """Vectorized Monte Carlo of the closed-form map: attempts / failures.  ``omega0``
    and ``prev0`` (the slope last landed on) may be arrays of N start states."""
    rng = np.random.default_rng(seed)
    c2, gl = math.cos(2 * m.alpha), 2 * m.g / m.l
    w = np.broadcast_to(np.asarray(omega0, float), (N,)).copy()
    prev = np.broadcast_to(np.asarray(m.gamma if prev0 is None else prev0, float), (N,)).copy()
    alive, attempts = np.ones(N, bool), np.full(N, K)
    for k in range(K):
        idx = np.nonzero(alive)[0]
        if idx.size == 0:
            break
        g = m.gamma + terrain.sample(rng, idx.size)
        phi0 = m.alpha - prev[idx]
        dead = (phi0 > 0) & (w[idx] ** 2 <= gl * (1 - np.cos(phi0)))
        attempts[idx[dead]] = k + 1
        alive[idx[dead]] = False
        ok, s = idx[~dead], ~dead
        w[ok] = c2 * np.sqrt(w[ok] ** 2 + gl * (np.cos(phi0[s]) - np.cos(-m.alpha - g[s])))
        prev[ok] = g[s]
    return attempts.sum() / (~alive).sum()


def test_discrete_terrain_walks_match_closed_form(wheel):
    m, cycle = wheel
    fp = first_passage(m, cycle, terrain=TERRAIN, walkers=12, max_steps=150, seed=6)
    # first_passage draws each walk's ramps from its own stream default_rng([seed, i])
    # (one uniform number a step); the closed form walks them (tests/analysis/_rimless.py).
    S = np.array([TERRAIN.sample(np.random.default_rng([6, i]), 150) for i in range(12)])
    ref, _ = _rimless.walks(m, abs(cycle.state[1]), lambda k: m.gamma + S[:, k], lambda k: 0.0, 12, 150)
    np.testing.assert_array_equal(fp.steps + fp.failed, ref)
    assert fp.terrain == TERRAIN and fp.sigma == pytest.approx(TERRAIN.std)


def test_gaussian_bins():
    t = DiscreteSlopes.gaussian(0.01, 7)
    assert t.mean == pytest.approx(0.0, abs=1e-18) and t.deviations[3] == 0.0
    assert 0.95 * 0.01 < t.std < 0.01  # conditional means shrink the spread a little
    np.testing.assert_allclose(t.deviations, -np.array(t.deviations[::-1]), atol=1e-17)
    with pytest.raises(ValueError, match="strictly increasing"):
        DiscreteSlopes((0.01, 0.0), (0.5, 0.5))
    with pytest.raises(ValueError, match="sum to 1"):
        DiscreteSlopes((0.0, 0.01), (0.5, 0.6))


def test_failure_probability_is_the_vaulting_condition(wheel):
    # From (landed on ramp j, rate w) the next step fails exactly when the wheel cannot
    # vault over its stance spoke, whichever ramp comes next: probability 0 or 1.
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=30)
    (w,) = r.grid
    for j, dj in enumerate(TERRAIN.deviations):
        phi0 = m.alpha - (m.gamma + dj)
        threshold = math.sqrt(2 * m.g / m.l * (1 - math.cos(phi0)))
        far = np.abs(np.abs(w) - threshold) > 1e-9
        np.testing.assert_allclose(r.fail_probability[j][far], (np.abs(w) <= threshold)[far] * 1.0,
                                   rtol=0, atol=1e-14)
    assert r.leave_share == 0.0 and np.isclose(r.quasi_stationary.sum(), 1.0)


def test_chain_converges_to_the_closed_form_mfpt(wheel):
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra (78 000 maps)")
    m, cycle = wheel
    ref = closed_form_mfpt(m, abs(cycle.state[1]), TERRAIN)
    r = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=1600, backend="fast")
    assert r.mfpt == pytest.approx(ref, rel=0.01)
    assert r.maps == 7 * 7 * 1600 + 7 and r.failed_maps == 0
    assert "MarkovMFPT(mfpt=" in repr(r)
    # The metastable MFPT is the expected time to failure from the quasi-stationary
    # distribution (the chain's left eigenvector): start closed-form walks from it.
    rng = np.random.default_rng(1)
    pick = rng.choice(r.quasi_stationary.size, size=100_000, p=r.quasi_stationary.ravel())
    j, g = np.unravel_index(pick, r.quasi_stationary.shape)
    meta = closed_form_mfpt(m, np.abs(r.grid[0][g]), TERRAIN, seed=2,
                            prev0=m.gamma + np.asarray(TERRAIN.deviations)[j])
    assert r.metastable_mfpt == pytest.approx(meta, rel=0.02)
    assert r.metastable_mfpt < r.mfpt  # a long-lived walker fails sooner than a fresh one


def test_no_reachable_failure_is_an_infinite_mfpt(wheel):
    # A single ramp (the nominal slope): the gait never falls, and the mesh states
    # that do fall (too slow to vault) form no closed set: the chain must not return
    # the garbage of a singular solve.
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=DiscreteSlopes((0.0,), (1.0,)), mesh=30)
    assert r.mfpt == math.inf and r.metastable_mfpt == math.inf
    assert np.all(np.isfinite(r.expected_steps[r.fail_probability[...] > 0]))
    assert r.leave_share == 0.0


def test_markov_mfpt_rejects_bad_input(wheel, compass, compass_cycle):
    m, cycle = wheel
    with pytest.raises(ValueError, match="terrain must be a DiscreteSlopes"):
        markov_mfpt(m, cycle, terrain=0.01)
    with pytest.raises(ValueError, match="mesh must be"):
        markov_mfpt(m, cycle, terrain=TERRAIN, mesh=1)
    with pytest.raises(ValueError, match="mesh must be"):
        markov_mfpt(compass, compass_cycle, terrain=TERRAIN, mesh=(5, 5))
    with pytest.raises(ValueError, match="span must be"):
        markov_mfpt(m, cycle, terrain=TERRAIN, mesh=21, span=[-1.0])
    with pytest.raises(ValueError, match="backend"):
        markov_mfpt(m, cycle, terrain=TERRAIN, backend="gpu")
    with pytest.raises(ValueError, match="converged period-one"):
        markov_mfpt(m, cycle.state, terrain=TERRAIN)
    with pytest.raises(ValueError, match="exactly one of sigma"):
        first_passage(m, cycle, sigma=0.01, terrain=TERRAIN)


def test_chain_result_round_trips_on_disk(wheel, tmp_path):
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=20)
    hg.save(r, tmp_path / "chain.npz")
    back = hg.load(tmp_path / "chain.npz")
    assert back.mfpt == r.mfpt and back.terrain == TERRAIN and back.model == m
    np.testing.assert_array_equal(back.expected_steps, r.expected_steps)
    np.testing.assert_array_equal(back.grid[0], r.grid[0])


# --- The reachable-set mesh -------------------------------------------------------

COMPASS_TERRAIN = DiscreteSlopes.gaussian(0.0045, 7)


def _backend():
    fast = pytest.importorskip("hybridgait.fast")
    return "fast" if fast.available() else "scipy"


def _whitened(model, cycle, terrain):
    """The chain's metric, from the public linearization: ``w = W (z - z*)`` with
    ``W' W`` the inverse stationary covariance of the section coordinates."""
    from hybridgait.analysis import gait_sensitivity

    sec = model.hybrid.section
    zs = sec.reduce(cycle.state)
    x0 = np.asarray(cycle.state, float)
    Rz = np.array([sec.reduce(x0 + e) - zs for e in np.eye(x0.size)]).T
    P = Rz @ gait_sensitivity(model, cycle).gramian() @ Rz.T * terrain.std ** 2
    L = np.linalg.cholesky(P)
    return lambda Z: np.linalg.solve(L, (np.atleast_2d(Z) - zs).T).T


@pytest.fixture(scope="module")
def compass_chain(compass, compass_cycle):
    return markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, mesh="reachable", radius=1.0,
                       refine=0, backend=_backend())


def _check_images_are_covered(r, m, cycle, white, radius, seed):
    """The image of sampled mesh states, from every last ramp on every next ramp,
    recomputed with the public terrain step, is within ``radius`` of a mesh point, and
    the chain's failure probabilities are the direct steps'."""
    from hybridgait.analysis import terrain_step

    W = white(r.points)
    dev, prob = np.asarray(COMPASS_TERRAIN.deviations), np.asarray(COMPASS_TERRAIN.probabilities)
    sec = [m.with_params(gamma=m.gamma + v).hybrid.section for v in dev]
    rng = np.random.default_rng(seed)
    for p in rng.choice(len(r.points), size=12, replace=False):
        for j in rng.choice(7, size=2, replace=False):
            s = m.on_ramp(sec[j].lift(r.points[p]), -dev[j])  # nominal frame
            fails = 0.0
            for i in range(7):
                step = terrain_step(m, s, dev[i])
                if not step.success:
                    fails += prob[i]
                    continue
                z = sec[i].reduce(m.on_ramp(step.state, dev[i]))
                assert np.min(np.linalg.norm(W - white(z), axis=1)) <= radius * (1 + 1e-9)
            assert r.fail_probability[j, p] == pytest.approx(fails, abs=1e-12)


def test_reachable_mesh_is_spaced_and_covers_every_image(compass, compass_cycle, compass_chain):
    # Byl and Tedrake's mesh: it starts at the gait, no two points are within
    # ``radius`` of each other, and the image of every mesh point, from every last ramp
    # on every next ramp, is within ``radius`` of a mesh point.  The images are
    # recomputed here with the public terrain step, independently of the chain.
    from scipy.spatial.distance import pdist

    r, m = compass_chain, compass
    white = _whitened(m, compass_cycle, COMPASS_TERRAIN)
    W = white(r.points)
    assert r.mesh_kind == "reachable" and r.complete and r.grid == ()
    np.testing.assert_array_equal(r.points[0], m.hybrid.section.reduce(compass_cycle.state))
    assert 50 < len(r.points) < 1000 and r.expected_steps.shape == (7, len(r.points))
    assert pdist(W).min() > 1.0
    _check_images_are_covered(r, m, compass_cycle, white, radius=1.0, seed=3)
    assert r.leave_share == 0.0 and r.failed_maps == 0
    assert r.maps == 49 * len(r.points) + 7
    assert "reachable" in repr(r) and "reachable points" in r._repr_html_()


def test_reachable_mesh_rises_towards_monte_carlo(compass, compass_cycle, compass_chain):
    # The compass gait's 3-D section (docs/terrain.md, where a 25^3 grid gives 24
    # steps against about 51 by Monte Carlo): the reachable-set mesh is within 20 %
    # of a 1000-walker Monte Carlo at 800 points and rises towards it as its radius
    # shrinks from 1 to 0.5 (uniform meshes, not refined).
    fine = markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, mesh="reachable", radius=0.5,
                       refine=0, backend=_backend())
    mc = first_passage(compass, compass_cycle, terrain=COMPASS_TERRAIN, walkers=1000,
                       max_steps=3000, seed=1, backend=_backend())
    lo, hi = mc.mfpt_interval(0.99)
    assert compass_chain.mfpt < fine.mfpt < hi
    assert fine.mfpt > 0.8 * lo
    assert 500 < len(fine.points) < 1200 and fine.complete
    # All of an image's probability to its nearest point: on this mesh already within
    # Monte Carlo's 99 % interval (it is not monotone in the radius, docs/terrain.md).
    near = markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, radius=0.5, refine=0,
                       interpolation="nearest", backend=_backend())
    np.testing.assert_array_equal(near.points, fine.points)  # the same mesh
    assert lo < near.mfpt < hi and near.interpolation == "nearest" and "nearest" in repr(near)


def test_refinement_extends_the_mesh_and_keeps_its_guarantees(compass, compass_cycle, compass_chain):
    # Goal-oriented refinement adds points to the base mesh (it keeps every base point,
    # in order, and its round 0 is the unrefined chain), keeps every image within the
    # base radius of a point, and never puts two points closer than the finest
    # spacing it used; ``history`` records every round.
    from scipy.spatial.distance import pdist

    base, m = compass_chain, compass
    r = markov_mfpt(m, compass_cycle, terrain=COMPASS_TERRAIN, radius=1.0, refine=4, backend=_backend())
    np.testing.assert_array_equal(r.points[: len(base.points)], base.points)
    assert r.refinements == 4 and len(r.history) == 5 and r.complete
    assert r.history[0].mfpt == pytest.approx(base.mfpt, rel=1e-12)
    assert r.history[0].points == len(base.points) and r.history[0].spacing == 1.0
    assert all(a.points < b.points and a.maps < b.maps and a.spacing > b.spacing
               for a, b in zip(r.history, r.history[1:]))
    last = r.history[-1]
    assert (last.points, last.maps, last.mfpt, last.metastable_mfpt) == (len(r.points), r.maps, r.mfpt,
                                                                         r.metastable_mfpt)
    assert r.maps == 49 * len(r.points) + 7  # every point mapped once, the gait's first step once
    white = _whitened(m, compass_cycle, COMPASS_TERRAIN)
    assert pdist(white(r.points)).min() > last.spacing
    _check_images_are_covered(r, m, compass_cycle, white, radius=1.0, seed=5)
    assert "4 refinements" in repr(r) and "4 refinements" in r._repr_html_()


def test_refinement_reaches_monte_carlo_where_the_uniform_mesh_does_not(compass, compass_cycle):
    # From the same base mesh (radius 0.5, 800 points, 41.6 steps, below a 1000-walker
    # Monte Carlo's 99 % interval), six rounds of refinement (about 3000 points, fewer
    # than the uniform mesh at radius 0.3, which gives 47 steps: docs/terrain.md) land
    # inside it, rising round by round.
    base = markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, radius=0.5, refine=0,
                       backend=_backend())
    r = markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, radius=0.5, refine=6,
                    backend=_backend())
    mc = first_passage(compass, compass_cycle, terrain=COMPASS_TERRAIN, walkers=1000,
                       max_steps=3000, seed=1, backend=_backend())
    lo, hi = mc.mfpt_interval(0.99)
    assert base.mfpt < lo < r.mfpt < hi
    assert len(r.points) < 3114
    rounds = [h.mfpt for h in r.history]
    assert rounds[0] == pytest.approx(base.mfpt, rel=1e-12) and rounds[-1] == r.mfpt
    assert all(b > a for a, b in zip(rounds, rounds[1:]))


@pytest.mark.slow
def test_reachable_mesh_reaches_the_monte_carlo_mfpt(compass, compass_cycle):
    # At radius 0.2 (about 10 000 points, 480 000 maps) the chain is within 5 % of a
    # Monte Carlo of 20 000 walkers (2 % at 95 %), from below.
    backend = _backend()
    coarse = markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, mesh="reachable",
                         radius=0.3, refine=0, backend=backend)
    fine = markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, mesh="reachable",
                       radius=0.2, refine=0, backend=backend)
    mc = first_passage(compass, compass_cycle, terrain=COMPASS_TERRAIN, walkers=20_000,
                       max_steps=3000, seed=1, backend=backend)
    assert coarse.mfpt < fine.mfpt < mc.mfpt_interval(0.99)[1]
    assert fine.mfpt == pytest.approx(mc.mfpt, rel=0.05)
    # The default (radius 0.5, ten rounds of refinement, about 8 500 points): within
    # the Monte Carlo's 99 % interval and 1.5 % of its estimate.
    refined = markov_mfpt(compass, compass_cycle, terrain=COMPASS_TERRAIN, backend=backend)
    lo, hi = mc.mfpt_interval(0.99)
    assert lo < refined.mfpt < hi and refined.mfpt == pytest.approx(mc.mfpt, rel=0.015)
    assert refined.mesh_size < fine.mesh_size


def test_reachable_mesh_on_a_1d_section_matches_the_closed_form(wheel):
    # On the rimless wheel's 1-D section the reachable-set mesh interpolates linearly
    # between neighbours.  By default (radius 0.05 sd, ten rounds of refinement, about
    # 800 points) it is within 1 % of the closed-form Monte Carlo, as the 1600-point
    # grid is, and so is the nearest-point chain (its refinement marks by the
    # interpolation's indicator on its own expected steps, so its mesh differs).
    m, cycle = wheel
    ref = closed_form_mfpt(m, abs(cycle.state[1]), TERRAIN)
    r = markov_mfpt(m, cycle, terrain=TERRAIN, backend=_backend())
    assert r.mesh_kind == "reachable" and r.radius == 0.05 and r.refinements == 10
    assert 400 < len(r.points) < 2000
    assert r.mfpt == pytest.approx(ref, rel=0.01)
    assert r.complete and r.leave_share == 0.0 and np.isclose(r.quasi_stationary.sum(), 1.0)
    assert r.history[0].mfpt != pytest.approx(ref, rel=0.01)  # the base mesh alone is not
    near = markov_mfpt(m, cycle, terrain=TERRAIN, interpolation="nearest", backend=_backend())
    assert near.mfpt == pytest.approx(ref, rel=0.01) and "10 refinements" in repr(near)


def test_a_capped_reachable_mesh_says_so(compass, compass_cycle):
    # Stopped at max_points, the mesh has gaps (inside its hull, too): exactly the
    # images farther than ``radius`` from every point count as leaving it, recomputed
    # here with the public terrain step.
    from hybridgait.analysis import terrain_step

    m = compass
    r = markov_mfpt(m, compass_cycle, terrain=COMPASS_TERRAIN, radius=0.5, refine=0, max_points=300,
                    backend=_backend())
    assert len(r.points) == 300 and not r.complete and "incomplete" in repr(r)
    assert 0.0 < r.leave_share < 1.0
    white = _whitened(m, compass_cycle, COMPASS_TERRAIN)
    W = white(r.points)
    dev, prob = np.asarray(COMPASS_TERRAIN.deviations), np.asarray(COMPASS_TERRAIN.probabilities)
    sec = [m.with_params(gamma=m.gamma + v).hybrid.section for v in dev]
    uncovered = 0
    for p in np.random.default_rng(4).choice(300, size=25, replace=False):
        j = 3
        s = m.on_ramp(sec[j].lift(r.points[p]), -dev[j])
        leave = 0.0
        for i in range(7):
            step = terrain_step(m, s, dev[i])
            if step.success:
                z = sec[i].reduce(m.on_ramp(step.state, dev[i]))
                if np.min(np.linalg.norm(W - white(z), axis=1)) > 0.5 * (1 + 1e-9):
                    leave += prob[i]
                    uncovered += 1
        assert r.leave_probability[j, p] == pytest.approx(leave, abs=1e-12)
    assert uncovered > 0


def test_reachable_mesh_rejects_bad_input(wheel):
    m, cycle = wheel
    with pytest.raises(ValueError, match="radius must be"):
        markov_mfpt(m, cycle, terrain=TERRAIN, mesh="reachable", radius=0.0)
    with pytest.raises(ValueError, match="span sets a rectangular"):
        markov_mfpt(m, cycle, terrain=TERRAIN, span=[0.1])  # the default mesh is "reachable"
    with pytest.raises(ValueError, match="mesh must be 'reachable', an integer >= 2"):
        markov_mfpt(m, cycle, terrain=TERRAIN, mesh="adaptive")
    for kw in ({"radius": 0.5}, {"max_points": 3}, {"refine": 2}):
        with pytest.raises(ValueError, match="radius, refine and max_points set the reachable-set mesh"):
            markov_mfpt(m, cycle, terrain=TERRAIN, mesh=50, **kw)
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="refine must be an integer >= 0"):
            markov_mfpt(m, cycle, terrain=TERRAIN, refine=bad)
    for bad in (0, 1.5, math.nan, True):
        with pytest.raises(ValueError, match=r"refine_fraction must be a number in \(0, 1\]"):
            markov_mfpt(m, cycle, terrain=TERRAIN, refine_fraction=bad)
    with pytest.warns(UserWarning, match="only 1 points"):
        r = markov_mfpt(m, cycle, terrain=TERRAIN, radius=1000.0)
    assert r.mesh_size == 1
    with pytest.raises(ValueError, match="max_points"):
        markov_mfpt(m, cycle, terrain=TERRAIN, mesh="reachable", max_points=0)
    with pytest.raises(ValueError, match="interpolation must be"):
        markov_mfpt(m, cycle, terrain=TERRAIN, interpolation="linear")
    with pytest.raises(ValueError, match="radius must be"):
        markov_mfpt(m, cycle, terrain=TERRAIN, radius=True)
    with pytest.raises(ValueError, match="different slopes"):
        markov_mfpt(m, cycle, terrain=DiscreteSlopes((0.0,), (1.0,)))


def test_nearest_point_weights_are_one_hot_on_both_meshes(wheel):
    from hybridgait.analysis.markov import _Grid, _Scattered

    grid = (np.linspace(0.0, 1.0, 5), np.linspace(-1.0, 1.0, 3))
    Z = np.array([[0.3, 0.4], [0.6, -0.9], [0.99, 0.0]])
    corners, weights, inside = _Grid(grid, "nearest").locate(Z)
    assert inside.all() and np.all(weights.sum(axis=1) == 1.0) and np.all(weights.max(axis=1) == 1.0)
    pts = _Grid(grid).points
    for z, c, w in zip(Z, corners, weights):
        np.testing.assert_array_equal(pts[c[w == 1.0][0]],
                                      pts[np.argmin(np.linalg.norm((pts - z) / [0.25, 1.0], axis=1))])
    rng = np.random.default_rng(2)
    P = rng.normal(size=(60, 2))
    sc = _Scattered(P, lambda X: np.asarray(X, float), 0.5, "nearest")
    Q = rng.normal(size=(40, 2))
    corners, weights, _ = sc.locate(Q)
    np.testing.assert_array_equal(corners[:, 0], np.argmin(np.linalg.norm(P[None] - Q[:, None], axis=2), axis=1))
    assert np.all(weights[:, 0] == 1.0) and np.all(weights[:, 1:] == 0.0)
    # Barycentric weights reproduce the point they interpolate.
    corners, weights, inside = _Scattered(P, lambda X: np.asarray(X, float), 0.5).locate(Q)
    hull = inside & (weights[:, 1:] > 0).any(axis=1)
    np.testing.assert_allclose(np.einsum("nk,nkd->nd", weights[hull], P[corners[hull]]), Q[hull],
                               atol=1e-12)


def test_reachable_chain_round_trips_on_disk(wheel, tmp_path):
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=TERRAIN, mesh="reachable", radius=0.1, backend=_backend())
    hg.save(r, tmp_path / "chain.json")
    back = hg.load(tmp_path / "chain.json")
    assert back.mesh_kind == "reachable" and back.radius == 0.1 and back.mfpt == r.mfpt
    assert back.history == r.history and back.refinements == 10
    np.testing.assert_array_equal(back.points, r.points)
    assert back.mesh_size == r.mesh_size == len(r.points)


def _substochastic(n, keep, seed=0):
    """A random sparse chain whose every row sums to ``keep``: from every state the
    expected steps to failure are exactly ``1 / (1 - keep)``."""
    from scipy import sparse

    rng = np.random.default_rng(seed)
    T = sparse.random(n, n, density=0.005, random_state=rng, format="csr") + sparse.identity(n) * 0.01
    return sparse.diags(keep / np.asarray(T.sum(axis=1)).ravel()) @ T


@pytest.mark.parametrize("keep", [0.995, 1.0 - 1e-8])
def test_expected_steps_solver_and_its_error_bound(monkeypatch, keep):
    # The iterative solve alone (the LU fallback made to fail), on chains whose answer
    # is known: m = 1 / (1 - keep) from every state, up to 1e8 steps.  Its bound
    # |r|_inf holds state by state, and rounding keeps it near 1e-16 * m.
    import scipy.sparse.linalg
    from scipy import sparse

    from hybridgait.analysis.markov import _expected_steps

    def no_lu(*args, **kwargs):
        raise AssertionError("the iterative solve should have been enough")

    monkeypatch.setattr(scipy.sparse.linalg, "spsolve", no_lu)
    A = (sparse.identity(1000) - _substochastic(1000, keep)).tocsc()
    m, bound = _expected_steps(A)
    exact = 1.0 / (1.0 - keep)
    assert np.max(np.abs(m - exact) / exact) <= max(bound, 1e-12)
    assert bound <= max(1e-10, 1e-14 * exact)


def test_states_that_can_reach_a_never_failing_set_walk_forever():
    # State 0 fails with probability 0.5, else enters state 1, which never fails:
    # its expected time to failure is infinite, not 1.
    from scipy import sparse

    from hybridgait.analysis.markov import _solve

    T = sparse.csr_matrix(np.array([[0.0, 0.5], [0.0, 1.0]]))
    m, lam, q, bound = _solve(T, np.array([0.5, 0.0]))
    assert np.all(np.isinf(m)) and lam == 1.0 and not q.any()
    # Without the escape the same state takes exactly two steps on average.
    T = sparse.csr_matrix(np.array([[0.5, 0.0], [0.0, 1.0]]))
    m, *_ = _solve(T, np.array([0.5, 0.0]))
    assert m[0] == pytest.approx(2.0, rel=1e-12) and np.isinf(m[1])


def test_an_unconverged_eigenvalue_is_nan_not_a_number(monkeypatch):
    # ARPACK giving up must not crash the chain nor pass for an answer: the expected
    # steps still come from the linear solve, the eigenvalue and distribution are NaN.
    import scipy.sparse.linalg as sl

    from hybridgait.analysis.markov import _solve

    def no_convergence(*args, **kwargs):
        raise sl.ArpackNoConvergence("no convergence", np.array([]), np.zeros((600, 0)))

    monkeypatch.setattr(sl, "eigs", no_convergence)
    m, lam, q, bound = _solve(_substochastic(600, 0.9).tocsr(), np.full(600, 0.1))
    np.testing.assert_allclose(m, 10.0, rtol=1e-9)
    assert math.isnan(lam) and np.isnan(q).all() and bound <= 1e-10


def test_an_interrupted_refinement_returns_the_last_round_solved(wheel, interrupt_after):
    """Ctrl-C during refinement round 3 returns round 2's chain (the same as refine=2),
    marked interrupted; during the base mesh there is nothing to return."""
    from hybridgait.analysis import markov

    m, cycle = wheel
    two = markov_mfpt(m, cycle, terrain=TERRAIN, refine=2, backend=_backend())
    interrupt_after(markov, "_refined_points", 3, once=True)
    r = markov_mfpt(m, cycle, terrain=TERRAIN, refine=10, backend=_backend())
    assert r.interrupted and r.refinements == 2 and "interrupted" in repr(r)
    assert r.mfpt == two.mfpt and len(r.points) == len(two.points) and not two.interrupted
    assert [h.mfpt for h in r.history] == [h.mfpt for h in two.history]
    assert [h.points for h in r.history] == [h.points for h in two.history]

    interrupt_after(markov, "_explore", 1)
    with pytest.raises(KeyboardInterrupt):
        markov_mfpt(m, cycle, terrain=TERRAIN, backend=_backend())
