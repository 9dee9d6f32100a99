"""The simulation driver: statuses, impacts, validation."""
import numpy as np
import pytest

import hybridgait as hg


def test_completed_trajectory_has_impacts(compass, compass_cycle):
    traj = hg.simulate(compass, compass_cycle.state, steps=3)
    assert traj.status == "completed" and traj.success and traj.steps == 3
    assert len(traj.heel_strikes) == 3
    imp = traj.heel_strikes[0]
    assert imp.kind == "heel_strike" and imp.t > 0
    assert imp.state_minus.shape == (4,) and imp.state_plus.shape == (4,)
    # The pre- and post-impact samples are both present at the impact time.
    k = np.flatnonzero(traj.t == imp.t)
    assert len(k) == 2
    np.testing.assert_allclose(traj.x[k[1]], imp.state_plus)
    assert "completed" in repr(traj)
    np.testing.assert_array_equal(traj["th_st"], traj.x[:, 0])


def test_fall_is_a_status_not_an_exception(compass):
    traj = hg.simulate(compass, [0.3, -0.3, -0.1, 0.0], steps=5)
    assert traj.status == "fell"
    assert "backward" in traj.message


def test_forward_fall_reports_condition(compass):
    traj = hg.simulate(compass, [0.2, -0.2, -4.0, 6.0], steps=5)
    assert traj.status in ("fell", "invalid")
    assert traj.message


def test_no_impact_within_time_limit(compass, compass_cycle):
    traj = hg.simulate(compass, compass_cycle.state, steps=1, max_step_time=0.05)
    assert traj.status == "no_impact"
    assert "no impact" in traj.message


def test_step_map_reports_failure_as_status(compass):
    r = hg.step_map(compass, [0.3, -0.3, -0.1, 0.0])
    assert not r.success and r.status == "fell"
    assert np.all(np.isnan(r.state))


@pytest.mark.parametrize("x0, match", [
    ([0.1, -0.1, 0.0], "shape"),
    ([0.1, np.nan, 0.0, 0.0], "finite"),
])
def test_bad_state(compass, x0, match):
    with pytest.raises(ValueError, match=match):
        hg.simulate(compass, x0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(steps=0), "steps"),
    (dict(method="Euler"), "method"),
    (dict(phase="flight"), "phase"),
    (dict(backend="gpu"), "backend"),
    (dict(max_step_time=-1.0), "max_step_time"),
])
def test_bad_options(compass, compass_cycle, kwargs, match):
    with pytest.raises(ValueError, match=match):
        hg.simulate(compass, compass_cycle.state, **kwargs)


def test_passive_model_rejects_controller(compass, compass_cycle):
    with pytest.raises(ValueError, match="passive"):
        hg.simulate(compass, compass_cycle.state, controller=object())


@pytest.mark.parametrize("kwargs", [dict(rtol=0.0), dict(atol=2.0), dict(newton=-1e-9),
                                    dict(rtol=1e-16), dict(max_newton=0)])
def test_bad_tolerances(kwargs):
    with pytest.raises(ValueError, match="Tolerances"):
        hg.Tolerances(**kwargs)


def test_fd_step_follows_rtol():
    assert hg.Tolerances(rtol=1e-10).fd_step == pytest.approx(1e-5)


def test_tighter_tolerance_converges(compass, compass_cycle):
    """Post-impact states converge as rtol tightens (error bounded by the tolerance)."""
    ref = hg.step_map(compass, compass_cycle.state, tol=hg.Tolerances(rtol=1e-13, atol=1e-14)).state
    errs = []
    for rtol in (1e-7, 1e-9, 1e-11):
        s = hg.step_map(compass, compass_cycle.state, tol=hg.Tolerances(rtol=rtol, atol=rtol * 0.1)).state
        errs.append(np.max(np.abs(s - ref)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-9


def test_rk45_and_dop853_agree(compass, compass_cycle):
    a = hg.step_map(compass, compass_cycle.state, method="DOP853")
    b = hg.step_map(compass, compass_cycle.state, method="RK45")
    np.testing.assert_allclose(a.state, b.state, atol=1e-8)
    assert a.step_time == pytest.approx(b.step_time, abs=1e-9)


@pytest.mark.parametrize("x0, match", [
    ([1.7, -1.7, -1.0, 0.0], "th_st"),
    ([-0.3, 0.2, -1.0, 0.0], "below the ground"),
])
def test_state_below_ground_rejected(compass, x0, match):
    with pytest.raises(ValueError, match=match):
        hg.simulate(compass, x0)


def test_rimless_state_outside_spoke_range_rejected():
    w = hg.RimlessWheel()
    with pytest.raises(ValueError, match="alpha"):
        hg.simulate(w, [w.alpha + 0.1, -1.0])


def test_find_limit_cycle_rejects_bad_guess(compass):
    with pytest.raises(ValueError, match="guess"):
        hg.find_limit_cycle(compass, [0.2, -0.2, np.inf, 0.0])
    with pytest.raises(ValueError, match="period"):
        hg.find_limit_cycle(compass, period=0)


def test_integrator_failure_is_reported():
    """x' = x^2 from x = 1 blows up at t = 1: the solver's failure becomes a status."""
    from hybridgait.hybrid.integrate import integrate_phase

    res = integrate_phase(lambda t, x: x * x, 0.0, np.array([1.0]), (), 2.0, hg.Tolerances())
    assert res.status == "failed"
    assert "integrator failed" in res.message


@pytest.mark.parametrize("backend", ["scipy", "fast"])
def test_start_phase_is_recorded_without_samples(backend):
    """With ``record=False`` the first sample is labelled with the phase the run
    started in (not the model's initial phase), as with ``record=True``."""
    if backend == "fast":
        pytest.importorskip("numba")
    w = hg.KneedWalker()
    cycle = hg.find_limit_cycle(w)
    full = hg.simulate(w, cycle.state, steps=1)
    locked = full.phase_names.index("locked")
    k = int(np.flatnonzero(full.phase == locked)[3])  # a state inside the locked phase
    for record in (True, False):
        tr = hg.simulate(w, full.x[k], steps=1, phase="locked", record=record, t0=full.t[k],
                         backend=backend)
        assert tr.success, tr.message
        assert tr.phase_names[tr.phase[0]] == "locked"
        assert tr.t[0] == full.t[k]


def test_states_outside_the_domain_raise_invalid_state_error(compass, compass_cycle):
    """A start state the model rejects (or a non-finite one) raises InvalidStateError, a
    ValueError; a wrong shape is a plain ValueError (a programming error)."""
    from hybridgait.hybrid import InvalidStateError

    for bad in ([2.0, -2.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 0.0]):
        with pytest.raises(InvalidStateError):
            hg.simulate(compass, bad)
        with pytest.raises(InvalidStateError):
            hg.step_map(compass, bad)
    with pytest.raises(ValueError) as info:
        hg.simulate(compass, [0.1, -0.1, 0.0])
    assert not isinstance(info.value, InvalidStateError)


def test_iterating_analyses_fail_on_the_domain_but_raise_on_bad_options(compass, compass_cycle):
    """section_map turns an iterate outside the domain into a failed map (status
    "invalid") but lets a bad option raise: a typo must not become a failed result."""
    from hybridgait.analysis import section_map
    from hybridgait.analysis.basin import basin_of_attraction

    z = compass.hybrid.section.reduce(compass_cycle.state)
    out, steps = section_map(compass, np.array([2.0, 0.0, 0.0]))
    assert out is None and steps[-1].status == "invalid" and "th_st" in steps[-1].message
    with pytest.raises(ValueError, match="method"):
        section_map(compass, z, method="Euler")
    with pytest.raises(ValueError, match="tol"):
        section_map(compass, z, tol="tight")
    with pytest.raises(ValueError, match="method"):
        hg.find_limit_cycle(compass, compass_cycle.state, method="Euler")
    # A basin grid reaching past the stance angle's range labels those points.
    basin = basin_of_attraction(compass, compass_cycle, span=(1.4, 0.1), n=(5, 3), steps=10,
                                max_workers=1)
    counts = basin.counts()
    assert counts["invalid"] == 3 and counts.get("gait", 0) >= 1
    assert sum(counts.values()) == 15


@pytest.mark.parametrize("backend", ["scipy", "fast"])
def test_rimless_wheel_rolling_back_falls_onto_its_rear_spoke(backend):
    """Rolling backward, the rear spoke meets the slope at th = alpha: a fall with that
    reason, with the start's energy (before, the wheel rolled on through the ground to
    th = 49 rad).  A wheel that reverses in time rolls on forward."""
    if backend == "fast":
        pytest.importorskip("numba")
    rw = hg.RimlessWheel()
    tr = hg.simulate(rw, [0.0, 1.0], backend=backend)
    assert tr.status == "fell" and "rear spoke" in tr.message
    assert tr.x[-1][0] == pytest.approx(rw.alpha, abs=1e-9)
    assert rw.energy(tr.x[-1]) == pytest.approx(rw.energy([0.0, 1.0]), rel=1e-8)
    assert hg.simulate(rw, [0.0, 0.2], backend=backend).success
    with pytest.raises(ValueError, match="rear spoke"):
        hg.simulate(rw, [rw.alpha, 1.0], backend=backend)
