"""The rimless wheel's step-to-step map in closed form, on ramps and floor steps.

From geometry, energy and the impact's angular momentum (point-mass hub): on ramp
``g_k`` (absolute slope, rad) the front foot is ``2 l sin(alpha) sin(th + alpha)``
above the ramp's line through the stance foot, so it lands on the level
``h_k cos(g_k)`` (a floor step ``h_k`` up, vertical) at
``th1 = -alpha + asin(h_k cos(g_k) / (2 l sin alpha))`` from the ramp's normal; the
hub is ``l cos(th - g)`` above the stance foot; the impact multiplies the rate by
``cos 2 alpha`` and turns the new stance spoke to ``th1 + 2 alpha``.  A step fails
when the wheel cannot vault over its stance spoke: from ``psi = th - g_last`` (the
stance spoke from the vertical) it needs ``w^2 > 2 g / l (1 - cos psi)``.
"""
import math

import numpy as np


def stance_angle(m, slope, height):
    """The stance spoke's angle from the normal of ramp ``slope`` (absolute, rad) right
    after landing on it with a floor step ``height`` (model length units)."""
    return m.alpha + np.arcsin(height * np.cos(slope) / (2 * m.l * math.sin(m.alpha)))


def fails(m, w, th, slope):
    """Whether the next step fails from rate ``w`` with the stance spoke at ``th`` from
    the normal of ramp ``slope`` (the one landed on): it cannot vault."""
    psi = th - slope
    return (psi > 0) & (np.asarray(w) ** 2 <= 2 * m.g / m.l * (1 - np.cos(psi)))


def assert_vaulting(m, w, fail_probability, slope, height):
    """The chain's failure probabilities ``fail_probability`` at the rates ``w`` of a
    cell (landed on ramp ``slope``, absolute, with floor step ``height``) are the
    vaulting condition, 0 or 1 whatever the next cell; rates within 1e-9 of the
    threshold are left out (the interpolated image straddles it)."""
    th = stance_angle(m, slope, height)
    psi = th - slope
    threshold = math.sqrt(2 * m.g / m.l * (1 - math.cos(psi))) if psi > 0 else 0.0
    far = np.abs(np.abs(w) - threshold) > 1e-9
    np.testing.assert_allclose(fail_probability[far], fails(m, w, th, slope)[far] * 1.0, rtol=0, atol=1e-14)


def walks(m, omega0, slopes, heights, N, K):
    """Attempts until failure of N walks started on the gait (rate ``omega0``, landed on
    the nominal slope; K where a walk survives K steps) and which walks failed; step
    ``k`` is on the absolute slopes ``slopes(k)`` (N,) with floor steps ``heights(k)``."""
    a, c2, gl = m.alpha, math.cos(2 * m.alpha), 2 * m.g / m.l
    w = np.broadcast_to(np.asarray(omega0, float), (N,)).copy()
    th, prev = np.full(N, a), np.full(N, m.gamma)
    alive, attempts = np.ones(N, bool), np.full(N, K)
    for k in range(K):
        if not alive.any():
            break
        dead = alive & fails(m, w, th, prev)
        attempts[dead] = k + 1
        alive &= ~dead
        g, h = np.broadcast_to(slopes(k), (N,)), np.broadcast_to(heights(k), (N,))
        th1 = stance_angle(m, g, h) - 2 * a
        psi0 = th - prev
        w = np.where(alive, c2 * np.sqrt(np.where(alive, w * w + gl * (np.cos(psi0) - np.cos(th1 - g)), 1.0)),
                     w)
        th = np.where(alive, th1 + 2 * a, th)
        prev = np.where(alive, g, prev)
    return attempts, ~alive


def mfpt(m, omega0, terrain, N=100_000, K=3000, seed=0):
    """Monte Carlo of the closed-form map on a discrete terrain (a DiscreteSlopes,
    DiscreteHeights or DiscreteTerrain): attempts / failures.  Each step draws the
    ramps, then the floor steps, of all N walks from one stream."""
    from hybridgait.analysis import DiscreteHeights, DiscreteSlopes, DiscreteTerrain

    rng = np.random.default_rng(seed)
    slopes = terrain.slopes if isinstance(terrain, DiscreteTerrain) else terrain
    heights = terrain.heights if isinstance(terrain, DiscreteTerrain) else terrain
    attempts, failed = walks(
        m, omega0,
        (lambda k: m.gamma + slopes.sample(rng, N)) if isinstance(slopes, DiscreteSlopes) else (lambda k: m.gamma),
        (lambda k: heights.sample(rng, N)) if isinstance(heights, DiscreteHeights) else (lambda k: 0.0), N, K)
    return attempts.sum() / failed.sum()
