"""The Markov-chain MFPT of Byl and Tedrake (2009) against the rimless wheel's closed form.

On a discretized terrain the rimless wheel's step-to-step map is closed-form (see
tests/analysis/test_terrain.py), so a Monte Carlo of 1e5 walks costs a fraction of a
second: it fixes the MFPT to 0.3 %, independently of the library's integration.
"""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import first_passage
from hybridgait.analysis.markov import markov_mfpt
from hybridgait.analysis.terrain import DiscreteSlopes


@pytest.fixture(scope="module")
def wheel():
    m = hg.RimlessWheel()
    return m, hg.find_limit_cycle(m)


TERRAIN = DiscreteSlopes.gaussian(0.012, 7)


def closed_form_walks(m, omega0, terrain, rngs, K):
    """Attempts until failure of each walk (K if it survives), slopes drawn as
    first_passage draws them (one uniform number per step from each walk's rng)."""
    c2, gl = math.cos(2 * m.alpha), 2 * m.g / m.l
    out = []
    for rng in rngs:
        slopes = m.gamma + terrain.sample(rng, K)
        w, prev, n = omega0, m.gamma, K
        for k, gk in enumerate(slopes):
            phi0 = m.alpha - prev
            if phi0 > 0 and w * w <= gl * (1 - math.cos(phi0)):
                n = k + 1
                break
            w = c2 * math.sqrt(w * w + gl * (math.cos(phi0) - math.cos(-m.alpha - gk)))
            prev = gk
        out.append(n)
    return np.array(out)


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
    ref = closed_form_walks(m, abs(cycle.state[1]), TERRAIN,
                            [np.random.default_rng([6, i]) for i in range(12)], 150)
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
        markov_mfpt(m, cycle, terrain=TERRAIN, span=[-1.0])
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
