"""Limit cycles of the validation models against published and closed-form values."""
import math

import numpy as np
import pytest

import hybridgait as hg


def test_simplest_walker_garcia_fixed_point(simplest_cycle):
    """Garcia, Chatterjee, Ruina & Coleman (1998), gamma = 0.009: the stable gait starts
    each step at theta = 0.20031090049483, dtheta = -0.19983247291764 (stance angle from
    the slope normal).  Agreement is limited by the Newton tolerance (1e-9) and the
    integration tolerance (rtol 1e-11)."""
    c = simplest_cycle
    assert c.success, c.message
    assert c.state[0] == pytest.approx(0.20031090049483, abs=1e-8)
    assert c.state[2] == pytest.approx(-0.19983247291764, abs=1e-8)
    # phi = 2 theta at heel strike (Garcia's section), i.e. th_sw = -th_st.
    assert c.state[1] == pytest.approx(-c.state[0], abs=1e-15)


def test_simplest_walker_multipliers(simplest_cycle):
    """Garcia et al. (1998) quote the eigenvalues -0.190 +/- 0.558i at gamma = 0.009.
    The third multiplier is zero in exact arithmetic (the heel strike forgets the
    swing rate); the exact (variational) Jacobian gives it at rounding level."""
    mult = simplest_cycle.multipliers
    pair = mult[np.abs(mult.imag) > 0.1]
    assert len(pair) == 2
    assert pair[0].real == pytest.approx(-0.190, abs=1.5e-3)
    assert abs(pair[0].imag) == pytest.approx(0.558, abs=1.5e-3)
    assert abs(mult[-1]) < 1e-12
    assert simplest_cycle.stable


def test_simplest_walker_default_guess_finds_long_period_gait(simplest_cycle):
    """The stable gait is the long-period one (tau ~ 3.8 in units of sqrt(l/g)); the
    unstable short-period gait has a step time near pi (Garcia et al. 1998, Fig. 4)."""
    assert simplest_cycle.step_time > 3.7
    short = hg.find_limit_cycle(hg.SimplestWalker(gamma=0.009),
                                hg.SimplestWalker.from_garcia([0.12, 0.24, -0.12, -0.12 * (1 - math.cos(0.24))]))
    # Garcia et al. (1998, abstract): "two period-one gait cycles, one of which is stable".
    assert short.success, short.message
    assert short.step_time < 3.5 and not short.stable and np.max(np.abs(short.multipliers)) > 1
    assert abs(short.state[0] - simplest_cycle.state[0]) > 1e-3


def test_simplest_walker_steady_speed_consistency(simplest_cycle):
    c = simplest_cycle
    assert c.speed == pytest.approx(c.step_length / c.step_time)
    # The cycle closes to the Newton tolerance, so the pre-impact angle differs from
    # the post-impact one by at most about tol.newton.
    assert c.step_length == pytest.approx(2 * math.sin(c.state[0]), abs=5 * hg.Tolerances().newton)


def test_rimless_wheel_closed_form():
    for alpha, gamma in [(math.pi / 8, 0.08), (0.3, 0.1), (0.4, 0.15)]:
        w = hg.RimlessWheel(alpha=alpha, gamma=gamma)
        c = hg.find_limit_cycle(w, [alpha, 1.2 * w.fixed_point_rate()])
        assert c.success, c.message
        assert c.state[1] == pytest.approx(w.fixed_point_rate(), rel=1e-9)
        # The map w+ -> w+' is sqrt-like; its derivative at the fixed point is cos^2(2 alpha).
        assert c.multipliers[0].real == pytest.approx(math.cos(2 * alpha) ** 2, abs=1e-6)
        assert c.step_length == pytest.approx(2 * w.l * math.sin(alpha))
    # Too little energy to pass over the top: no rolling fixed point exists.
    assert math.isnan(hg.RimlessWheel(alpha=math.pi / 6, gamma=0.15).fixed_point_rate())


def test_rimless_wheel_with_hub_inertia_closed_form():
    """With hub inertia I the impact ratio is r = (I + m l^2 cos 2 alpha) / (I + m l^2)
    (angular momentum about the new foot) and the multiplier r^2; the closed form
    fixed point is the numerical one (it was the point-mass formula before)."""
    for kw in (dict(I=0.3, alpha=0.3, gamma=0.1, l=0.7, m=2.0), dict(I=1.0, gamma=0.15)):
        w = hg.RimlessWheel(**kw)
        c = hg.find_limit_cycle(w)
        assert c.success, c.message
        assert c.state[1] == pytest.approx(w.fixed_point_rate(), rel=1e-9)
        J = w.I + w.m * w.l ** 2
        r = (w.I + w.m * w.l ** 2 * math.cos(2 * w.alpha)) / J
        assert c.multipliers[0].real == pytest.approx(r ** 2, abs=1e-6)
        assert abs(w.fixed_point_rate() - w.with_params(I=0.0).fixed_point_rate()) > 0.01


def test_compass_gait_goswami_stable_gait(compass_cycle):
    """Goswami, Thuilot & Espiau (1996): mH = 10 kg, m = 5 kg, a = b = 0.5 m walks
    stably at 3 degrees with a symmetric period-one gait.  We pin our numbers
    (docs/validation.md) and check stability and symmetry."""
    c = compass_cycle
    assert c.success and c.stable
    assert c.state[0] == pytest.approx(0.27103, abs=1e-4)
    assert c.step_time == pytest.approx(0.73435, abs=1e-4)
    assert np.max(np.abs(c.multipliers)) < 0.6


def test_compass_scaling_law(compass, compass_cycle):
    """Table 3 (Goswami et al. 1996): lengths times k leave angles, scale rates by
    1/sqrt(k), step length by k, step time and speed by sqrt(k)."""
    k = 2.25
    big = compass.scaled(k)
    guess = compass_cycle.state * np.array([1, 1, 1 / math.sqrt(k), 1 / math.sqrt(k)])
    c = hg.find_limit_cycle(big, guess)
    assert c.success
    np.testing.assert_allclose(c.state[:2], compass_cycle.state[:2], atol=1e-8)
    np.testing.assert_allclose(c.state[2:], compass_cycle.state[2:] / math.sqrt(k), atol=1e-8)
    assert c.step_length == pytest.approx(k * compass_cycle.step_length, rel=1e-8)
    assert c.step_time == pytest.approx(math.sqrt(k) * compass_cycle.step_time, rel=1e-8)
    assert c.speed == pytest.approx(math.sqrt(k) * compass_cycle.speed, rel=1e-8)


def test_mass_scaling_leaves_gait_unchanged(compass_cycle):
    """Only mass ratios matter (Goswami et al. 1996): doubling every mass changes nothing."""
    c = hg.find_limit_cycle(hg.CompassGait(mH=20.0, m=10.0), compass_cycle.state)
    np.testing.assert_allclose(c.state, compass_cycle.state, atol=1e-8)


def test_guess_that_falls_returns_failure(simplest):
    c = hg.find_limit_cycle(simplest, [0.2, -0.2, -0.01, 0.0])
    assert not c.success
    assert "guess" in c.message and "fell" in c.message
    assert np.all(np.isnan(c.multipliers))
    assert "success=False" in repr(c)


def test_slope_without_gait_fails_cleanly():
    """Uphill the simplest walker cannot walk: the search fails with a reason."""
    c = hg.find_limit_cycle(hg.SimplestWalker(gamma=-0.005))
    assert not c.success
    assert c.message


def test_no_stable_gait_on_steep_slope():
    """Beyond gamma ~ 0.019 no stable period-one gait exists (Garcia et al. 1998); a
    period-one orbit that Newton may still find there is reported unstable."""
    c = hg.find_limit_cycle(hg.SimplestWalker(gamma=0.03))
    assert not (c.success and c.stable)


@pytest.mark.parametrize("cls, kwargs, name", [
    (hg.CompassGait, dict(mH=-1.0), "mH"),
    (hg.CompassGait, dict(m=0.0), "m"),
    (hg.CompassGait, dict(a=-0.5), "a"),
    (hg.CompassGait, dict(b=float("nan")), "b"),
    (hg.CompassGait, dict(g=0.0), "g"),
    (hg.CompassGait, dict(gamma=2.0), "gamma"),
    (hg.SimplestWalker, dict(gamma=-1.6), "gamma"),
    (hg.SimplestWalker, dict(gamma=float("inf")), "gamma"),
    (hg.RimlessWheel, dict(alpha=0.0), "alpha"),
    (hg.RimlessWheel, dict(alpha=1.7), "alpha"),
    (hg.RimlessWheel, dict(l=-1.0), "l"),
    (hg.RimlessWheel, dict(m=0.0), "m"),
    (hg.RimlessWheel, dict(I=-0.1), "I"),
    (hg.RimlessWheel, dict(gamma=1.6), "gamma"),
])
def test_bad_parameters_raise(cls, kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        cls(**kwargs)


def test_dimensionless_constructor(compass):
    c = hg.CompassGait.from_dimensionless(2.0, 1.0, l=1.0, m=5.0)
    assert c == compass
    assert c.mu == 2.0 and c.beta == 1.0
    with pytest.raises(ValueError, match="mu"):
        hg.CompassGait.from_dimensionless(-2.0, 1.0)


def test_with_params_is_immutable_copy(compass):
    other = compass.with_params(gamma=0.04)
    assert other.gamma == 0.04 and compass.gamma != 0.04
    with pytest.raises(ValueError, match="unknown parameter"):
        compass.with_params(slope=0.1)


def test_period_two_search_on_period_one_gait(simplest_cycle, simplest):
    c2 = hg.find_limit_cycle(simplest, simplest_cycle.state, period=2)
    assert c2.success and c2.period == 2
    np.testing.assert_allclose(c2.state, simplest_cycle.state, atol=1e-8)
    # Multipliers of the doubled map are the squares of the period-one ones.
    np.testing.assert_allclose(np.sort_complex(c2.multipliers[:2]),
                               np.sort_complex(simplest_cycle.multipliers[:2] ** 2), atol=1e-5)


def test_section_map_results_are_named_and_unpack(compass, compass_cycle):
    from hybridgait.analysis import (SectionMapJacobian, SectionMapResult, section_map,
                                     section_map_jacobian)

    sec = compass.hybrid.section
    z = sec.reduce(compass_cycle.state)
    r = section_map(compass, z)
    assert isinstance(r, SectionMapResult) and r.success and r.message == ""
    z_next, steps = r  # the tuple form still unpacks
    np.testing.assert_allclose(z_next, z, atol=1e-9)  # the fixed point
    assert len(steps) == 1 and steps[0].success
    j = section_map_jacobian(compass, z)
    assert isinstance(j, SectionMapJacobian) and j.success
    z2, J, steps2 = j
    np.testing.assert_allclose(z2, r.z, atol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(J))),
                               np.sort(np.abs(compass_cycle.multipliers)), rtol=1e-6, atol=1e-9)
    # A failed map: no image, the failing step's status and reason in the message.
    bad = sec.reduce(np.array([0.4, -0.4, -3.0, 0.0]))
    f, fj = section_map(compass, bad), section_map_jacobian(compass, bad)
    assert not f.success and f.z is None and f.message.startswith("fell")
    assert not fj.success and fj.jacobian is None and fj.message.startswith("fell")


@pytest.mark.parametrize("period", [0, -2, True, 1.0])
def test_a_period_that_is_not_a_step_count_is_refused(simplest, simplest_cycle, period):
    """``period=0`` used to return the start point with the identity Jacobian, as if it
    were a converged map; ``True`` passed as one step."""
    from hybridgait.analysis import section_jacobian, section_map, section_map_jacobian

    z = simplest.hybrid.section.reduce(simplest_cycle.state)
    for call in (lambda: hg.find_limit_cycle(simplest, simplest_cycle.state, period=period),
                 lambda: section_map(simplest, z, period=period),
                 lambda: section_jacobian(simplest, z, period=period),
                 lambda: section_map_jacobian(simplest, z, period=period)):
        with pytest.raises(ValueError, match="period must be an integer >= 1"):
            call()
