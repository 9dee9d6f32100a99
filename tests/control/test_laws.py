"""Auxiliary laws on the double integrator, and how the walk converges as the
smoothing layer shrinks and the integration tolerance tightens."""
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hybridgait as hg
from hybridgait.control import (FiniteTimeLaw, PDLaw, SuperTwistingLaw, TwistingLaw,
                                TwistingWalkingController, smooth_power, smooth_sign)


def test_smoothing_layer_limits():
    s = np.array([-2.0, -1e-3, 0.5, 3.0])
    for eps in (1e-3, 1e-5, 1e-7):
        err = np.abs(smooth_power(s, 0.6, eps) - np.abs(s) ** 0.6 * np.sign(s)).max()
        assert err < 10 * eps ** 0.6 * 1e-2 + eps
    assert smooth_sign(0.0, 1e-3) == 0.0
    np.testing.assert_array_equal(smooth_sign(s, 0.0), np.sign(s))


def _double_integrator(law, y0, dy0, t_end, rtol=1e-10, perturbation=0.0):
    def f(t, z):
        y, dy, w = z[:1], z[1:2], z[2:]
        dw = law.state_rate(y, dy, w) if law.n_states(1) else np.zeros(0)
        return np.concatenate([dy, law(y, dy, w) + perturbation * np.sin(3 * t), dw])

    z0 = np.concatenate([[y0, dy0], np.zeros(law.n_states(1))])
    return solve_ivp(f, (0.0, t_end), z0, method="DOP853", rtol=rtol, atol=1e-13, dense_output=True)


def test_finite_time_law_reaches_the_layer_then_stays():
    law = FiniteTimeLaw(2.5, 2.5, 0.7, smoothing=1e-8)
    sol = _double_integrator(law, 0.3, 0.0, 10.0)
    assert sol.success
    y = sol.sol(np.linspace(6.0, 10.0, 50))[0]
    assert np.abs(y).max() < 1e-7
    pd = _double_integrator(PDLaw(2.5, 2.5), 0.3, 0.0, 10.0)
    assert abs(pd.y[0, -1]) > 1e-6  # the linear law only decays exponentially


@pytest.mark.parametrize("law", [TwistingLaw(2.0, 1.0, smoothing=1e-3),
                                 SuperTwistingLaw(5.0, 3.0, 2.0, smoothing=1e-3)])
def test_sliding_laws_reject_a_bounded_perturbation(law):
    """Inside a layer of width 1e-3 the smoothed sign is stiff (slope 1e3): the cost of
    the explicit solver grows like 1/eps, which is why the walk uses eq. (20)."""
    sol = _double_integrator(law, 0.2, 0.0, 10.0, rtol=1e-7, perturbation=0.3)
    assert sol.success
    y = sol.sol(np.linspace(8.0, 10.0, 40))[0]
    assert np.abs(y).max() < 5e-3


@pytest.mark.slow
def test_walk_converges_as_the_smoothing_layer_shrinks():
    """The first touchdown state converges to the exact law's as eps -> 0."""
    robot = hg.Biped7()
    tol = hg.Tolerances(rtol=1e-9, atol=1e-11)
    states = {}
    for eps in (1e-3, 1e-4, 0.0):
        ctrl = TwistingWalkingController(robot, smoothing=eps)
        r = hg.step_map(robot, ctrl.start_state(), controller=ctrl, tol=tol)
        assert r.success, r.message
        states[eps] = r.state
    d3 = np.abs(states[1e-3] - states[0.0]).max()
    d4 = np.abs(states[1e-4] - states[0.0]).max()
    assert d4 < 0.5 * d3


def test_walk_converges_as_the_tolerance_tightens(nominal_walk, biped):
    """First touchdown at rtol 1e-6, 1e-8 (the shared walk, atol = rtol / 100) and 1e-10."""
    ctrl, walk = nominal_walk
    x0 = ctrl.start_state()
    out = [hg.step_map(biped, x0, controller=ctrl, tol=hg.Tolerances(rtol=r, atol=r * 1e-2)).state
           for r in (1e-6, 1e-10)]
    out.insert(1, walk.heel_strikes[0].state_plus)
    e6 = np.abs(out[0] - out[2]).max()
    e8 = np.abs(out[1] - out[2]).max()
    # Errors scale with the tolerance (bounded by a modest multiple of it).
    assert e8 < e6 and e8 < 1e3 * 1e-8


@pytest.mark.parametrize("make", [lambda: FiniteTimeLaw(alpha=0.0), lambda: FiniteTimeLaw(k1=-1.0),
                                  lambda: TwistingLaw(1.0, 2.0), lambda: TwistingLaw(2.0, 1.0, smoothing=0.0),
                                  lambda: SuperTwistingLaw(smoothing=-1.0), lambda: PDLaw(kp=0.0)])
def test_bad_law_parameters_raise(make):
    with pytest.raises(ValueError):
        make()


@pytest.mark.parametrize("law", [FiniteTimeLaw(smoothing=1e-6), FiniteTimeLaw(1.0, 3.0, 0.6, smoothing=1e-3),
                                 TwistingLaw(2.0, 1.0, smoothing=1e-4), SuperTwistingLaw(5.0, 3.0, 2.0),
                                 PDLaw(25.0, 10.0)])
def test_law_derivatives_match_differences_finer_than_the_layer(law):
    eps = max(law.smoothing, 1e-6)
    y = np.array([0.3, -2e-3, 0.4 * eps, -3 * eps, 0.0, 1e-2])
    dy = np.array([-0.1, 5 * eps, 0.0, -0.7 * eps, 2 * eps, 0.2])
    w = np.linspace(-0.2, 0.3, 6) if law.n_states(6) else np.zeros(0)
    D = law.derivatives(y, dy, w)
    h = 1e-4 * eps  # far inside the layer: a difference there resolves its slope
    for i, arg in enumerate((y, dy, w)):
        if arg.size == 0:
            continue
        for fun, got in ((law, (D.v_y, D.v_dy, D.v_w)[i]), (law.state_rate, (D.r_y, D.r_dy, D.r_w)[i])):
            args_p, args_m = [y, dy, w], [y, dy, w]
            args_p[i], args_m[i] = arg + h, arg - h
            fp, fm = np.asarray(fun(*args_p)), np.asarray(fun(*args_m))
            if fp.size:
                # Rounding error of the difference: a few ulps of |f| divided by h.
                atol = 10 * np.finfo(float).eps * max(1.0, np.abs(fp).max()) / h
                np.testing.assert_allclose(got, (fp - fm) / (2 * h), rtol=1e-5, atol=atol)


def test_closed_loop_jacobian_is_exact_inside_the_smoothing_layer(nominal_walk, biped):
    """Late in a step y2, y5, y6 sit inside the layer (|y| < eps = 1e-6): a central
    difference of the vector field with the default step (~6e-6) straddles the layer
    and returns a secant slope; the phase Jacobian (law linearized exactly) matches a
    difference 1000 times finer than the layer."""
    from hybridgait.analysis.jacobian import fd_jacobian

    ctrl, traj = nominal_walk
    k = int(0.9 * np.flatnonzero(traj.t < traj.heel_strikes[0].t)[-1])
    x = traj.x[k]
    assert np.all(np.abs(traj.signals["outputs"][k][[1, 4, 5]]) < 1e-6)
    ph = biped.hybrid_system(controller=ctrl).phases["single_support"]
    J = ph.jacobian(0.0, x)
    fine = fd_jacobian(lambda z: np.asarray(ph.rhs(0.0, z)), x, step=1e-9)
    coarse = fd_jacobian(lambda z: np.asarray(ph.rhs(0.0, z)), x)
    scale = np.abs(fine).max()
    assert np.abs(J - fine).max() < 1e-5 * scale
    assert np.abs(coarse - fine).max() > 0.1 * scale


def test_laws_compare_and_hash_by_value():
    """Laws hold array gains: equality and hashing are by value (the generated dataclass
    comparison raised 'truth value of an array is ambiguous')."""
    a, b = FiniteTimeLaw(), FiniteTimeLaw()
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != FiniteTimeLaw(k1=[1.0, 2, 3, 4, 5, 6]) and a != PDLaw(1.0, 2.0)
    assert FiniteTimeLaw(k1=2.0) != FiniteTimeLaw(k1=[2.0] * 6)  # a scalar gain is not six
    for law in (TwistingLaw(2.0, 1.0), SuperTwistingLaw(), PDLaw(1.0, 2.0)):
        assert law == dataclasses.replace(law) and hash(law) == hash(dataclasses.replace(law))
