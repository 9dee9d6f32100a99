"""The compiled backend gives the reference backend's numbers.

Both integrate with DOP853 (the compiled one is a port of scipy's) and locate
events with Brent's method on the same dense output, so they differ only by
rounding.  The bounds below are nevertheless derived from the tolerances, as a
scipy test would: differences normalised by ``atol + rtol |x|`` (states), by
``event + rtol t`` (times) and by the finite-difference error ``rtol**(2/3)`` of
the reference Jacobian (multipliers), each allowed a factor of 10.
"""
import math

import numpy as np
import pytest

import hybridgait as hg

pytest.importorskip("numba")

from hybridgait import fast  # noqa: E402

TOL = hg.Tolerances(rtol=1e-10, atol=1e-10)
MODELS = {
    "compass": hg.CompassGait(),
    "simplest": hg.SimplestWalker(gamma=0.009),
    "rimless": hg.RimlessWheel(),
    "kneed": hg.models.KneedWalker(),
    # Unequal legs: a stride map with a footfall inside the step.
    "asymmetric": hg.AsymmetricCompassGait(m2=5.2, a2=0.45),
}


def _state_err(a, b, tol=TOL):
    return float(np.max(np.abs(a - b) / (tol.atol + tol.rtol * np.abs(b))))


def _time_err(a, b, tol=TOL):
    return abs(a - b) / (tol.event + tol.rtol * abs(b))


@pytest.fixture(scope="module", params=sorted(MODELS))
def model_and_cycle(request):
    model = MODELS[request.param]
    return model, hg.find_limit_cycle(model, tol=TOL)


def _starts(model, cycle):
    """The cycle and a few perturbed start states on the section."""
    sec = model.hybrid.section
    z = sec.reduce(cycle.state)
    rng = np.random.default_rng(6)
    return [cycle.state] + [sec.lift(z * (1 + 0.02 * rng.standard_normal(z.size))) for _ in range(3)]


def test_step_map_matches_reference(model_and_cycle):
    model, cycle = model_and_cycle
    for x in _starts(model, cycle):
        ref = hg.step_map(model, x, tol=TOL)
        got = hg.step_map(model, x, tol=TOL, backend="fast")
        assert got.status == ref.status and got.message == ref.message
        if not ref.success:
            continue
        assert _state_err(got.state, ref.state) < 10
        assert _time_err(got.step_time, ref.step_time) < 10
        assert got.step_length == pytest.approx(ref.step_length, rel=10 * TOL.rtol, abs=10 * TOL.atol)
        assert len(got.impacts) == len(ref.impacts)
        for gi, ri in zip(got.impacts, ref.impacts):
            assert (gi.kind, gi.source, gi.target, gi.step, gi.ends_step, gi.footfall) == (
                ri.kind, ri.source, ri.target, ri.step, ri.ends_step, ri.footfall)
            assert _state_err(gi.state_minus, ri.state_minus) < 10
            assert _state_err(gi.state_plus, ri.state_plus) < 10
            np.testing.assert_allclose(gi.impulse, ri.impulse, rtol=10 * TOL.rtol,
                                       atol=10 * TOL.atol * max(1.0, np.max(np.abs(ri.impulse))))
        # Same algorithm, same tolerances: the same number of right-hand-side calls.
        # Except where a phase starts with a guard within rounding of zero: after the
        # stride's mid-step heel strike, th_st + th_sw is the located event's residue
        # (+-1e-16, its sign set by the last bit of the pre-impact state, which the
        # backends round differently); where it is positive the first step shows a
        # crossing, which the arming rule rejects after one dense output (3 calls).
        mid = sum(not i.ends_step for i in ref.impacts if i.footfall)
        extra = {0, 3} if mid else {0}
        assert abs(got.nfev - ref.nfev) in extra and (got.nfev == ref.nfev or any(
            (i.state_plus[0] + i.state_plus[1] > 0) != (j.state_plus[0] + j.state_plus[1] > 0)
            for i, j in zip(got.impacts, ref.impacts) if not i.ends_step))


def test_multipliers_match_reference(model_and_cycle):
    model, cycle = model_and_cycle
    got = hg.find_limit_cycle(model, cycle.state, tol=TOL, backend="fast")
    assert got.success
    assert _state_err(got.state, cycle.state) < 10 * TOL.newton / TOL.rtol
    fd_err = TOL.rtol ** (2.0 / 3.0)
    # Sort both spectra the same way (modulus, then argument) before comparing.
    key = lambda m: (round(abs(m), 6), np.angle(m))  # noqa: E731
    a = sorted(got.multipliers, key=key)
    b = sorted(cycle.multipliers, key=key)
    np.testing.assert_allclose(np.array(a), np.array(b), atol=10 * fd_err)


def test_variational_jacobian_is_the_map_derivative(model_and_cycle):
    """The compiled Jacobian (variational equations + saltation) against a central
    difference of the compiled map, error ~ rtol**(2/3)."""
    model, cycle = model_and_cycle
    from hybridgait.analysis import section_jacobian

    z = model.hybrid.section.reduce(cycle.state)
    J = fast.section_jacobian_fast(model, z, tol=TOL)
    J_fd = section_jacobian(model, z, tol=TOL)
    np.testing.assert_allclose(J, J_fd, atol=10 * TOL.rtol ** (2.0 / 3.0) * max(1.0, np.max(np.abs(J))))


def test_recorded_simulation_matches_reference(model_and_cycle):
    model, cycle = model_and_cycle
    ref = hg.simulate(model, cycle.state, steps=3, tol=TOL)
    got = hg.simulate(model, cycle.state, steps=3, tol=TOL, backend="fast")
    assert got.status == ref.status == "completed" and got.steps == 3
    # Like the reference's, the trajectory knows its model (units, plots, saving).
    assert got.model == model and got.unit_of_time == ref.unit_of_time
    assert hg.simulate(model, cycle.state, steps=1, tol=TOL, backend="fast", record=False).model == model
    assert got.x.shape == ref.x.shape and np.all(np.diff(got.t) >= 0)
    assert got.phase_names == ref.phase_names and np.array_equal(got.phase, ref.phase)
    for gi, ri in zip(got.impacts, ref.impacts):
        assert _time_err(gi.t, ri.t) < 10 * 3
        assert _state_err(gi.state_plus, ri.state_plus) < 10 * 3
    # The energy is conserved between impacts on the compiled path too.
    first = got.impacts[0]
    seg = (got.t < first.t) | ((got.t == first.t) & (np.arange(got.t.size) < np.argmax(got.t == first.t) + 1))
    E = np.array([model.energy(x) for x in got.x[seg]])
    assert np.ptp(E) < 100 * TOL.rtol * max(1.0, np.max(np.abs(E)))


def test_kneed_walker_lumped_variant_matches_reference():
    model = hg.models.KneedWalker(stance_leg="lumped")
    cycle = hg.find_limit_cycle(model, tol=TOL)
    ref = hg.step_map(model, cycle.state, tol=TOL)
    got = hg.step_map(model, cycle.state, tol=TOL, backend="fast")
    assert got.success and [i.kind for i in got.impacts] == ["knee_strike", "heel_strike"]
    assert _state_err(got.state, ref.state) < 10
    for gi, ri in zip(got.impacts, ref.impacts):
        assert _time_err(gi.t, ri.t) < 10
        np.testing.assert_allclose(gi.impulse, ri.impulse, atol=10 * TOL.rtol)


def test_paper_heel_strike_is_not_compiled():
    model = hg.models.KneedWalker(stance_leg="lumped", heel_strike="paper")
    with pytest.raises(ValueError, match="paper"):
        hg.step_map(model, model.hybrid.section.lift(np.array([0.2, -1.0, -0.3])), backend="fast")


def test_fall_is_reported_like_the_reference():
    model = MODELS["compass"]
    x = np.array([0.2, -0.2, -0.1, 0.0])  # far too slow: falls backward
    ref = hg.step_map(model, x, tol=TOL)
    got = hg.step_map(model, x, tol=TOL, backend="fast")
    assert ref.status == "fell"
    assert (got.status, got.message) == (ref.status, ref.message)


def test_invalid_reset_is_reported_like_the_reference():
    model = MODELS["compass"]
    x = np.array([0.3, -0.3, -1.6, 6.0])  # swing leg thrown forward: fast heel strike
    ref = hg.simulate(model, x, tol=TOL, record=False)
    got = hg.simulate(model, x, tol=TOL, record=False, backend="fast")
    assert (got.status, got.message) == (ref.status, ref.message)


def test_batch_matches_single_maps_with_per_row_parameters():
    model = MODELS["simplest"]
    cyc = hg.find_limit_cycle(model, tol=TOL)
    slopes = np.array([0.008, 0.009, 0.010, 0.011, 0.012])
    X = np.tile(cyc.state, (slopes.size, 1))
    res = fast.step_map_batch(model, X, params={"gamma": slopes}, steps=3, keep=2, tol=TOL, chunk=2)
    assert res.states.shape == (5, 2, 4) and res.step_times.shape == (5, 2)
    for k, g in enumerate(slopes):
        m = model.with_params(gamma=g)
        traj = hg.simulate(m, cyc.state, steps=3, tol=TOL, record=False)
        assert res.status[k] == traj.status
        hs = traj.heel_strikes
        for s, imp in enumerate(hs[1:]):
            assert _state_err(res.states[k, s], imp.state_plus) < 10 * 3
        assert _time_err(res.step_times[k, -1], hs[-1].t - hs[-2].t) < 10 * 3


@pytest.mark.parametrize("name", ["compass", "simplest", "rimless", "kneed", "asymmetric"])
def test_a_slope_column_builds_the_rows_with_params_builds(name):
    # A column of slopes (random terrain) fills the slope's entry of the parameter
    # vector directly instead of one with_params per row: the rows must be exactly
    # with_params', and a slope out of range must still be refused.
    from hybridgait.fast._api import _param_rows, kernel_params

    model = MODELS[name]
    base = kernel_params(model)
    slopes = model.gamma + 0.01 * np.random.default_rng(1).standard_normal(40)
    np.testing.assert_array_equal(_param_rows(model, base, {"gamma": slopes}, 40),
                                  np.array([kernel_params(model.with_params(gamma=g)) for g in slopes]))
    with pytest.raises(ValueError, match="gamma must be in"):
        _param_rows(model, base, {"gamma": np.append(slopes, 1.7)}, 41)
    # A column of landing levels fills the vector's last entry (kernel_params' layout).
    levels = np.linspace(-0.01, 0.01, 40)
    np.testing.assert_array_equal(_param_rows(model, base, {"gamma": slopes, "ground": levels}, 40),
                                  np.array([kernel_params(model.with_params(gamma=g), h)
                                            for g, h in zip(slopes, levels)]))
    with pytest.raises(ValueError, match="ground'\\] must be finite"):
        _param_rows(model, base, {"ground": np.append(levels[:-1], np.nan)}, 40)


def test_streamed_batch_yields_in_order_and_reports_falls():
    model = MODELS["compass"]
    good = model.default_guess()
    bad = np.array([0.2, -0.2, -0.1, 0.0])
    X = np.array([good, bad] * 5)
    starts = []
    for lo, part in fast.iter_step_map_batch(model, X, tol=TOL, chunk=3):
        starts.append(lo)
        assert np.all(part.status[(np.arange(lo, lo + len(part.status)) % 2) == 1] == "fell")
        assert np.all(np.isnan(part.states[part.status == "fell"]))
    assert starts == [0, 3, 6, 9]


def test_invalid_options_raise():
    model = MODELS["compass"]
    x = model.default_guess()
    with pytest.raises(ValueError, match="DOP853"):
        hg.simulate(model, x, method="RK45", backend="fast")
    with pytest.raises(ValueError, match="max_step"):
        hg.simulate(model, x, max_step=0.01, backend="fast")
    with pytest.raises(ValueError, match="backend"):
        hg.simulate(model, x, backend="numba")
    with pytest.raises(ValueError, match="keep"):
        fast.step_map_batch(model, [x], steps=2, keep=3)


def test_kernels_describe_the_models_guards():
    for model in MODELS.values():
        spec = fast._registry.spec_for(model)
        hs = model.hybrid
        assert spec.phases == tuple(hs.phases)
        assert spec.guards == tuple(tuple(g.name for g in hs.phases[p].guards) for p in hs.phases)


def test_composed_module_changes_name_with_its_sources(tmp_path, monkeypatch):
    from hybridgait.fast import _compose

    src, digest = _compose.compose_source(MODELS["compass"])
    assert "# fragment" not in src and math.isfinite(len(src))
    src2, digest2 = _compose.compose_source(MODELS["simplest"])
    assert digest != digest2
    monkeypatch.setenv("HYBRIDGAIT_CACHE_DIR", str(tmp_path))
    assert _compose.cache_dir() == tmp_path


def test_a_cold_compile_is_announced_on_stderr(tmp_path):
    # Loading a kernel module compiles nothing (numba compiles on first call), so a
    # fresh cache directory shows the notice without paying for a compilation.
    import subprocess
    import sys

    code = ("import hybridgait as hg; from hybridgait.fast import _compose; "
            "_compose.load(hg.RimlessWheel())")
    env = dict(__import__("os").environ, HYBRIDGAIT_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert "compiling the fast kernels of RimlessWheel" in out.stderr and out.stdout == ""


def test_fd_jacobian_on_the_fast_backend_is_central_differences():
    """``section_jacobian(..., backend="fast")`` differences compiled maps (as its name
    and ``jacobian="fd"`` say), not the compiled variational Jacobian: the two agree to
    the difference error, not to rounding."""
    from hybridgait.analysis import section_jacobian

    model = hg.CompassGait()
    cycle = hg.find_limit_cycle(model, tol=TOL)
    z = model.hybrid.section.reduce(cycle.state)
    J_var = fast.section_jacobian_fast(model, z, tol=TOL)
    J_fd = section_jacobian(model, z, tol=TOL, backend="fast")
    err = np.max(np.abs(J_fd - J_var))
    assert 1e-13 < err < 10 * TOL.rtol ** (2.0 / 3.0) * max(1.0, np.max(np.abs(J_var)))
    fd_cycle = hg.find_limit_cycle(model, cycle.state, tol=TOL, backend="fast", jacobian="fd")
    np.testing.assert_allclose(np.sort_complex(fd_cycle.multipliers), np.sort_complex(cycle.multipliers),
                               atol=10 * TOL.rtol ** (2.0 / 3.0))
