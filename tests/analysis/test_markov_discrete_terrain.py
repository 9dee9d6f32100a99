"""Ramps and floor steps at once (``DiscreteTerrain``): Monte Carlo and the Markov chain.

A cell is a (ramp, floor step) pair, the two drawn independently at every footfall.
Checked here against the rimless wheel's closed form on both at once
(tests/analysis/_rimless.py, which reduces to the closed forms of test_markov.py and
test_markov_floor_steps.py): the walks of ``first_passage`` walk by walk, the chain's
failure probabilities cell by cell, and the chain's MFPT; on the compass gait, the
chain's images and failure probabilities recomputed with the public terrain step.
"""

import numpy as np
import pytest

import _rimless
import hybridgait as hg
from hybridgait.analysis import (DiscreteHeights, DiscreteSlopes, DiscreteTerrain, first_passage, markov_mfpt,
                                 terrain_step)

SLOPES = DiscreteSlopes.gaussian(0.008, 3)
HEIGHTS = DiscreteHeights.gaussian(0.012, 3)
TERRAIN = DiscreteTerrain(SLOPES, HEIGHTS)  # the rimless wheel's MFPT on it: about 13.9 steps


def _backend():
    fast = pytest.importorskip("hybridgait.fast")
    return "fast" if fast.available() else "scipy"


@pytest.fixture(scope="module")
def wheel():
    m = hg.RimlessWheel()
    return m, hg.find_limit_cycle(m)


def test_discrete_terrain_cells_are_the_pairs_ramp_major():
    slopes, heights = DiscreteSlopes.gaussian(0.008, 5), HEIGHTS
    t = DiscreteTerrain(slopes, heights)
    d, h = t.cells
    assert d.size == h.size == 15 == len(t.probabilities)
    np.testing.assert_array_equal(d.reshape(5, 3), np.repeat(np.asarray(slopes.deviations)[:, None], 3, 1))
    np.testing.assert_array_equal(h.reshape(5, 3), np.repeat(np.asarray(heights.heights)[None], 5, 0))
    np.testing.assert_allclose(np.reshape(t.probabilities, (5, 3)),
                               np.outer(slopes.probabilities, heights.probabilities), rtol=1e-15)
    assert sum(t.probabilities) == pytest.approx(1.0, abs=1e-14)
    assert "5 ramps" in repr(t) and "3 floor steps" in repr(t)
    # the single terrains' cells: the quantity they do not vary is zero
    np.testing.assert_array_equal(SLOPES.cells[1], 0.0)
    np.testing.assert_array_equal(HEIGHTS.cells[0], 0.0)
    with pytest.raises(ValueError, match="slopes must be a DiscreteSlopes"):
        DiscreteTerrain(HEIGHTS, HEIGHTS)
    with pytest.raises(ValueError, match="heights must be a DiscreteHeights"):
        DiscreteTerrain(SLOPES, SLOPES)


def test_discrete_terrain_walks_match_closed_form(wheel):
    # The ramps come from each walk's first stream default_rng([seed, i]) as a
    # DiscreteSlopes alone would draw them, the floor steps from its second stream as
    # a DiscreteHeights alone would: one uniform number each per step.
    m, cycle = wheel
    N, K, seed = 12, 150, 3
    fp = first_passage(m, cycle, terrain=TERRAIN, walkers=N, max_steps=K, seed=seed)
    S = np.array([SLOPES.sample(np.random.default_rng([seed, i]), K) for i in range(N)])
    H = np.array([HEIGHTS.sample(np.random.default_rng([seed, i, 1]), K) for i in range(N)])
    attempts, failed = _rimless.walks(m, abs(cycle.state[1]), lambda k: m.gamma + S[:, k],
                                      lambda k: H[:, k], N, K)
    np.testing.assert_array_equal(fp.steps + fp.failed, attempts)
    np.testing.assert_array_equal(fp.failed, failed)
    assert fp.failures >= 6 and fp.terrain == TERRAIN
    assert fp.sigma == pytest.approx(SLOPES.std) and fp.height_sigma == pytest.approx(HEIGHTS.std)
    assert "3 ramps" in repr(fp) and "3 floor steps" in repr(fp)
    with pytest.raises(ValueError, match="give the floor steps once"):
        first_passage(m, cycle, terrain=TERRAIN, height_sigma=0.01)
    with pytest.raises(ValueError, match="draws its ramps from its own slopes"):
        first_passage(m, cycle, terrain=TERRAIN, sigma=0.01)


def test_failure_probability_is_the_vaulting_condition_in_every_cell(wheel):
    # From cell (ramp i, floor step j) the stance spoke is at
    # alpha + asin(h_j cos(g_i) / (2 l sin alpha)) from ramp i's normal, and the next
    # step fails exactly when the wheel cannot vault over it, whatever the next cell.
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=41, span_factor=6.0, backend=_backend())
    w = r.grid[0]
    d, h = TERRAIN.cells
    for c in range(9):
        _rimless.assert_vaulting(m, w, r.fail_probability[c], m.gamma + d[c], h[c])
    assert r.leave_share < 1e-3 and "ramps=3, floor_steps=3" in repr(r)
    html = r._repr_html_()
    assert "slope std" in html and "floor step std" in html


def test_chain_on_ramps_and_floor_steps_converges_to_the_closed_form_mfpt(wheel):
    # Both the grid and the default reachable-set mesh land within 1 % of a closed-form
    # Monte Carlo of 1e5 walks (its own error about 0.3 %).
    m, cycle = wheel
    ref = _rimless.mfpt(m, abs(cycle.state[1]), TERRAIN)
    grid = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=401, span_factor=8.0, backend=_backend())
    mesh = markov_mfpt(m, cycle, terrain=TERRAIN, backend=_backend())
    assert grid.mfpt == pytest.approx(ref, rel=0.01)
    assert mesh.mfpt == pytest.approx(ref, rel=0.01) and mesh.complete


def test_chain_on_ramps_and_floor_steps_is_the_same_on_both_backends(wheel):
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("needs the fast extra")
    m, cycle = wheel
    a = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=31, span_factor=6.0)
    b = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=31, span_factor=6.0, backend="fast")
    assert b.mfpt == pytest.approx(a.mfpt, rel=1e-8)
    np.testing.assert_allclose(b.fail_probability, a.fail_probability, atol=1e-12)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_results_on_ramps_and_floor_steps_round_trip_on_disk(wheel, tmp_path, suffix):
    m, cycle = wheel
    r = markov_mfpt(m, cycle, terrain=TERRAIN, mesh=11, span_factor=6.0, backend=_backend())
    fp = first_passage(m, cycle, terrain=TERRAIN, walkers=5, max_steps=20)
    hg.save({"chain": r, "walks": fp}, tmp_path / f"r{suffix}")
    back = hg.load(tmp_path / f"r{suffix}")
    assert back["chain"].terrain == TERRAIN and back["walks"].terrain == TERRAIN
    assert back["chain"].mfpt == r.mfpt
    np.testing.assert_array_equal(back["chain"].expected_steps, r.expected_steps)
    np.testing.assert_array_equal(back["walks"].steps, fp.steps)


def test_compass_chain_on_ramps_and_floor_steps_recomputes_its_images():
    # Sampled chain states, lifted onto their cell's section (the floor step's section
    # in its ramp's frame) and stepped with the public terrain step on every cell: each
    # image is within the radius of a mesh point, and the chain's failure probability
    # is the direct steps'.
    from scipy.spatial import cKDTree

    from hybridgait.analysis.markov import _cells, _section_at, _stationary_cov, _whitener

    m = hg.CompassGait()
    cycle = hg.find_limit_cycle(m)
    terrain = DiscreteTerrain(DiscreteSlopes.gaussian(0.004, 3), DiscreteHeights.gaussian(0.004, 3))
    r = markov_mfpt(m, cycle, terrain=terrain, radius=1.0, refine=0, backend=_backend())
    assert r.complete and r.leave_share < 1e-2 and r.failed_maps == 0
    assert r.expected_steps.shape == (9, len(r.points))
    zs = m.hybrid.section.reduce(cycle.state)
    white = _whitener(_stationary_cov(m, cycle, terrain, zs, None), zs)
    tree = cKDTree(white(r.points))
    d, h = terrain.cells
    prob = np.asarray(terrain.probabilities)
    dev, level = _cells(m, terrain)  # the chain's own cells: checked against terrain_step below
    np.testing.assert_array_equal(dev, d)
    secs = [_section_at(m, dev[c], level[c]) for c in range(9)]
    rng = np.random.default_rng(5)
    checked = 0
    for p in rng.choice(len(r.points), size=8, replace=False):
        cells = [c for c in range(9) if np.isfinite(secs[c].lift(r.points[p])).all()]
        for c in rng.choice(cells, size=min(2, len(cells)), replace=False):
            s = m.on_ramp(secs[c].lift(r.points[p]), -d[c])  # on the nominal slope's normal
            fails = 0.0
            for i in range(9):
                step = terrain_step(m, s, d[i], height=h[i])
                if not step.success:
                    fails += prob[i]
                    continue
                x = m.on_ramp(step.state, d[i])  # on cell i's ramp
                z = secs[i].reduce(x)
                # terrain_step's footfall (its own level, from the height) is on the
                # chain's section of cell i: the levels agree.
                np.testing.assert_allclose(secs[i].lift(z), x, rtol=0, atol=1e-9)
                dist, _ = tree.query(white(z[None]))
                assert dist[0] <= 1.0 * (1 + 1e-9)
            assert r.fail_probability[c, p] == pytest.approx(fails, abs=1e-12)
            checked += 1
    assert checked >= 12
