"""The compiled closed loop of the 7-link biped gives the reference's numbers.

Both backends take the same DOP853 steps up to rounding (their error norms sum in
another order); the compiled closed loop is the reference's float closed loop
operation for operation for the default law (bitwise equal vector fields, tested
below), and differs by rounding for the others.  Inside the smoothing layer of the law the
closed loop is stiff and the step-size sequence reacts to rounding: from start states
differing by 1e-15 the *reference itself* ends a step up to a few 1e-10 apart
(``docs/performance.md``).  The bounds are those of ``test_fast_backend``, ``10 (atol +
rtol |x|)`` for states and ``10 (event + rtol t)`` for times, or, where a step is worse
conditioned than that, 10 times the reference's own spread over start states perturbed
by a few ulps (computed only then); statuses and messages must be identical.
"""
import numpy as np
import pytest

import hybridgait as hg

pytest.importorskip("numba")

from hybridgait import fast  # noqa: E402
from hybridgait.control import PDLaw, SuperTwistingLaw, TwistingLaw, TwistingWalkingController  # noqa: E402
from hybridgait.hybrid.forces import ExternalForce  # noqa: E402

TOL = hg.Tolerances(rtol=1e-8, atol=1e-10)


def _state_err(a, b, tol=TOL):
    return float(np.max(np.abs(a - b) / (tol.atol + tol.rtol * np.abs(b))))


def _time_err(a, b, tol=TOL):
    return abs(a - b) / (tol.event + tol.rtol * abs(b))


def _spread(robot, ctrl, x, ref, tol, key, n=12):
    """Largest normalised difference ``key(ref(x'), ref(x))`` of the reference over
    ``n`` start states ``x' = x (1 + 4 eps xi)``: its reproducibility under rounding.

    The spread is heavy-tailed: in the second step of the model-error walk below, 2 of
    12 perturbed reference runs end 8 units apart and the other 10 below 2.3, so a
    handful of samples underestimates it (3 did, after a rounding-level change of
    the generated solve).  Computed only when the plain bound fails."""
    rng = np.random.default_rng(1)
    out = 1.0
    for _ in range(n):
        xp = x * (1 + 4 * np.finfo(float).eps * rng.standard_normal(x.size))
        out = max(out, key(hg.step_map(robot, xp, controller=ctrl, tol=tol), ref))
    return out


def _within(err, robot, ctrl, x, ref, tol, key):
    return err < 10 or err < 10 * _spread(robot, ctrl, x, ref, tol, key)


def _compare(robot, ctrl, x, steps=1, tol=TOL):
    """Walk ``steps`` steps on both backends from the same start of every step."""
    def state_key(a, b):
        return max(_state_err(a.impacts[-1].state_minus, b.impacts[-1].state_minus, tol),
                   _state_err(a.state, b.state, tol) if b.success else 0.0)

    def time_key(a, b):
        return _time_err(a.impacts[-1].t, b.impacts[-1].t, tol)

    for _ in range(steps):
        ref = hg.step_map(robot, x, controller=ctrl, tol=tol)
        got = hg.step_map(robot, x, controller=ctrl, tol=tol, backend="fast")
        assert (got.status, got.message) == (ref.status, ref.message)
        assert len(got.impacts) == len(ref.impacts)
        assert [a.kind for a in got.impacts] == [b.kind for b in ref.impacts]
        if got.impacts:
            assert _within(time_key(got, ref), robot, ctrl, x, ref, tol, time_key)
            assert _within(state_key(got, ref), robot, ctrl, x, ref, tol, state_key)
        if not ref.success:
            return ref, got
        assert got.step_length == pytest.approx(ref.step_length, abs=1e-6)
        x = ref.state
    return ref, got


@pytest.fixture(scope="module")
def robot():
    return hg.Biped7()


def test_first_step_of_the_nominal_walk(robot):
    ctrl = TwistingWalkingController(robot)
    ref, got = _compare(robot, ctrl, ctrl.start_state())
    assert got.success and got.impacts[-1].kind == "heel_strike"


def test_two_steps_with_a_wider_layer_and_a_controller_model_error(robot):
    """Model error as in the paper's section 4 (the controller's torso and shank 1-2 %
    heavier than the plant's)."""
    wrong = hg.Biped7(m1=10.1, m3=20.4)
    ctrl = TwistingWalkingController(robot, smoothing=1e-4, controller_model=wrong)
    ref, got = _compare(robot, ctrl, ctrl.start_state(), steps=2)
    assert got.success


@pytest.fixture(scope="module")
def nominal_samples(robot):
    """The recorded states of the nominal walk's first step (paper law, layer 1e-4)."""
    ctrl = TwistingWalkingController(robot, smoothing=1e-4)
    return hg.simulate(robot, ctrl.start_state(), controller=ctrl, tol=TOL)


def _first_valid(robot, ctrl, walk, after=0.0):
    """The first recorded state of ``walk`` (from time ``after``) where the support foot's
    contact holds under ``ctrl``'s torques (the start check of its closed loop)."""
    check = robot.hybrid_system(controller=ctrl).start_check
    return next(x for t, x in zip(walk.t, walk.x) if t >= after and check(0.0, x, "single_support")[0])


@pytest.mark.parametrize("law", [PDLaw(kp=100.0, kd=20.0),
                                 TwistingLaw(r1=4.0, r2=2.0, smoothing=1e-3)],
                         ids=["pd", "twisting"])
def test_other_laws_fail_the_same_way(robot, law, nominal_samples):
    """Both laws push the centre of pressure past the toe within 0.3 s of a start where
    the contact holds (a state of the nominal walk; at the rest pose their first torques
    already put it behind the heel, which the start check reports on both backends):
    the same status and message (with the reference's numbers) on both backends."""
    ctrl = TwistingWalkingController(robot, law=law)
    rest, _ = _compare(robot, ctrl, ctrl.start_state())
    assert rest.status == "invalid" and "the start state" in rest.message
    ref, got = _compare(robot, ctrl, _first_valid(robot, ctrl, nominal_samples))
    assert ref.status == "invalid" and "centre of pressure beyond the toe" in ref.message


def test_model_variants_floating_impact_and_no_contact_checks(robot):
    """The free-foot impact, and a walker that only records contact (6 guards)."""
    for variant in (hg.Biped7(impact="floating"), hg.Biped7(check_contact=False, friction=0.8)):
        ctrl = TwistingWalkingController(variant, smoothing=1e-4)
        _compare(variant, ctrl, ctrl.start_state())


def test_friction_cone_guards(robot, nominal_samples):
    """A low friction coefficient: the reaction leaves the cone; the same slip on both.
    Along the nominal step ``|R_x / R_y|`` falls from 0.09 at rest to about 0.001 at
    0.5 s and rises to 0.027 before touchdown: with ``mu = 0.02`` a start at 0.55 s is
    inside the cone and the reaction leaves it mid-step (the rest pose is outside it)."""
    slippery = hg.Biped7(friction=0.02)
    ctrl = TwistingWalkingController(slippery, smoothing=1e-4)
    x = _first_valid(slippery, ctrl, nominal_samples, after=0.55)
    ref, got = _compare(slippery, ctrl, x)
    assert ref.status == "invalid" and "friction cone" in ref.message and "the start state" not in ref.message


def test_invalid_impact_reason_is_the_references(robot):
    """A reset that fails reports the reference's reason, numbers included."""
    ctrl = TwistingWalkingController(robot, smoothing=1e-4)
    x = ctrl.start_state()
    traj = hg.simulate(robot, x, controller=ctrl, tol=TOL, record=False)
    xm = traj.impacts[-1].state_minus.copy()
    xm[5] = 0.05  # land with the foot tilted 0.05 rad: invalid reset (code 3)
    b = fast._api.bind(robot, ctrl)
    code = b.mod.reset(0, 0, 0.0, xm, b.p, np.empty(12), np.empty(6))
    assert code == 3
    ref = robot.hybrid_system(controller=ctrl).transitions[0].reset(0.0, xm)
    assert not ref.ok and "tilted" in ref.reason


def test_singular_decoupling_is_the_references_status():
    """The start state of ``test_singular_decoupling_matrix_mid_walk...``: the compiled
    vector field is NaN where J_h is singular, and the run stops at that stage with the
    reference's status and reason."""
    robot = hg.Biped7(check_contact=False)  # contact off: this start's CoP is off the foot
    ctrl = TwistingWalkingController(robot)
    x = ctrl.start_state()
    x[3], x[4], x[10] = -0.2, -0.22, 3.0
    ref = hg.simulate(robot, x, controller=ctrl, tol=TOL)
    got = hg.simulate(robot, x, controller=ctrl, tol=TOL, backend="fast")
    assert ref.status == got.status == "invalid"
    assert "det J_h" in got.message and got.t[-1] < 0.01
    assert got.message.split("(near")[0][:40] == ref.message.split("(near")[0][:40]
    one = hg.step_map(robot, x, controller=ctrl, tol=TOL, backend="fast")
    assert one.status == "invalid" and "det J_h" in one.message


def test_recorded_simulation_and_signals(robot):
    ctrl = TwistingWalkingController(robot, smoothing=1e-4)
    ref = hg.simulate(robot, ctrl.start_state(), controller=ctrl, tol=TOL)
    got = hg.simulate(robot, ctrl.start_state(), controller=ctrl, tol=TOL, backend="fast")
    assert got.success and ref.success
    # The samples are the accepted steps, which differ by rounding (see the module
    # docstring): compare the impacts, then the signals where the samples coincide.
    assert _state_err(got.impacts[-1].state_plus, ref.impacts[-1].state_plus) < 10
    assert set(got.signals) == set(ref.signals)
    n = int(np.argmax(np.abs(got.t[:len(ref.t)] - ref.t[:len(got.t)]) > 1e-12))
    assert n >= 3
    for key in ("torques", "grf", "cop", "outputs"):
        assert got.signals[key].shape[0] == len(got.t)
        assert np.allclose(got.signals[key][:n], ref.signals[key][:n], rtol=1e-9, atol=1e-9), key
    assert got.signals["contact_ok"].all()


def test_batch_rows_are_single_maps(robot):
    ctrl = TwistingWalkingController(robot, smoothing=1e-4)
    x = ctrl.start_state()
    one = hg.step_map(robot, x, controller=ctrl, tol=TOL, backend="fast")
    X = np.array([x, one.state])
    res = fast.step_map_batch(robot, X, controller=ctrl, tol=TOL, workers=1)
    two = hg.step_map(robot, one.state, controller=ctrl, tol=TOL, backend="fast")
    assert list(res.status) == ["completed", "completed"]
    assert np.array_equal(res.states[0, 0], one.state) and np.array_equal(res.states[1, 0], two.state)
    with pytest.raises(ValueError, match="params"):
        fast.step_map_batch(robot, X, controller=ctrl, params={"m3": 21.0})


@pytest.mark.parametrize("law", [None, SuperTwistingLaw(2.5, 1.0, 0.5)], ids=["finite_time", "super_twisting"])
def test_section_jacobian_matches_reference(robot, law):
    """Compiled variational equations (law linearized at the state, as the reference)
    against the reference's, on a loose tolerance and a wide layer (cheap reference).
    With the super-twisting law the variational equations have 18 states (its 6
    integral states, reset to 0 at every step)."""
    from hybridgait.analysis.jacobian import section_map_jacobian

    tol = hg.Tolerances(rtol=1e-7, atol=1e-9)
    ctrl = (TwistingWalkingController(robot, smoothing=1e-3) if law is None
            else TwistingWalkingController(robot, law=law))
    x = hg.step_map(robot, ctrl.start_state(), controller=ctrl, tol=tol, backend="fast").state
    z = robot.section().reduce(x)
    f_ref, J_ref, _ = section_map_jacobian(robot, z, tol=tol, controller=ctrl)
    f_got, J_got = fast.section_map_jacobian_fast(robot, z, tol=tol, controller=ctrl)
    assert _state_err(f_got, f_ref, tol) < 10
    scale = np.max(np.abs(J_ref))
    assert np.max(np.abs(J_got - J_ref)) < 10 * tol.rtol ** (2 / 3) * scale


def test_unsupported_closed_loops_raise(robot):
    x = TwistingWalkingController(robot).start_state()
    with pytest.raises(ValueError, match="controller"):
        hg.step_map(robot, x, backend="fast")  # the passive biped is not compiled
    class MyLaw(SuperTwistingLaw):  # a subclass may change the formula: not compiled
        pass

    st = TwistingWalkingController(robot, law=MyLaw())
    with pytest.raises(ValueError, match="compiles the laws .*SuperTwistingLaw.*got MyLaw"):
        hg.step_map(robot, x, controller=st, backend="fast")
    ctrl = TwistingWalkingController(robot)
    crowd = [ExternalForce("hip", (5.0, 0.0), 0.1, 0.2) for _ in range(3)]
    with pytest.raises(ValueError, match="at most 2 external forces"):
        hg.simulate(robot, x, controller=ctrl, disturbances=crowd, backend="fast")
    with pytest.raises(ValueError, match="compiled controller"):
        hg.step_map(hg.CompassGait(), hg.CompassGait().default_guess(), controller=ctrl, backend="fast")


def test_stiff_gains_cycle_of_the_reference_scan():
    """Gains 1.5 x the paper's (``check_contact=False``): inside the smoothing layer the
    variational equations are stiff along the swing foot's angle, which the state does
    not excite (it stays exactly 0); the sensitivity is in the error norm, as on the
    reference path, so Newton converges.  Reference values: the scan of
    ``docs/biped7.md`` (``examples/biped7_poincare.py --scipy``, row "k x 1.5")."""
    from hybridgait.control import PAPER_GAINS

    robot = hg.Biped7(check_contact=False)
    tol = hg.Tolerances(rtol=1e-9, atol=1e-11, newton=1e-7)
    nominal = TwistingWalkingController(robot)
    x = nominal.start_state()
    for _ in range(3):
        x = hg.step_map(robot, x, controller=nominal, tol=tol, backend="fast").state
    start = hg.find_limit_cycle(robot, x, controller=nominal, tol=tol, backend="fast")
    g = tuple(1.5 * k for k in PAPER_GAINS)
    lc = hg.find_limit_cycle(robot, start.state, controller=TwistingWalkingController(robot, gains=(g, g)),
                             tol=tol, backend="fast")
    assert lc.success and np.all(np.isfinite(lc.jacobian))
    assert lc.step_time == pytest.approx(1.5870, abs=1e-4)
    assert lc.state[:2] == pytest.approx([-0.10090, 0.19154], abs=1e-5)
    lead = sorted(np.abs(lc.multipliers), reverse=True)[:2]
    assert lead == pytest.approx([0.0328, 0.0323], abs=2e-4)


def test_warm_up_many_in_processes(robot):
    """The parallel warm-up (used before the whole suite) takes models and closed loops;
    a controller that does not pickle (a closure inside) is never sent."""
    ctrl = TwistingWalkingController(robot)
    ctrl.unpicklable = lambda: None
    times = fast.warm_up_many([(robot, ctrl), hg.CompassGait()], workers=2)
    assert len(times) == 2 and all(t >= 0 for t in times)
    assert fast.warm_up_many([hg.CompassGait()], workers=1)[0] >= 0


def _compare_runs(ref, got, tol=TOL):
    assert (got.status, got.message) == (ref.status, ref.message)
    assert [i.kind for i in got.impacts] == [i.kind for i in ref.impacts]
    for a, b in zip(got.impacts, ref.impacts):
        assert _time_err(a.t, b.t, tol) < 10
        assert _state_err(a.state_plus, b.state_plus, tol) < 10
        assert a.impulse.shape == b.impulse.shape


@pytest.mark.parametrize("record", [False, True])
def test_pushes_match_the_reference(robot, record):
    """Two overlapping external forces (a push on the torso, a pull down on the hip)
    inside the first step: one phase per force window, the window edges as impacts
    without impulse, the heel strike in the last window; same numbers as the reference."""
    ctrl = TwistingWalkingController(robot)
    forces = [ExternalForce("torso_com", (15.0, 0.0), 0.5, 0.1), ExternalForce("hip", (0.0, -20.0), 0.55, 0.2)]
    ref = hg.simulate(robot, ctrl.start_state(), controller=ctrl, disturbances=forces, tol=TOL, record=record)
    got = hg.simulate(robot, ctrl.start_state(), controller=ctrl, disturbances=forces, tol=TOL, record=record,
                      backend="fast")
    assert got.success and [i.kind for i in got.impacts] == ["force_window"] * 4 + ["heel_strike"]
    assert got.phase_names == ref.phase_names and len(got.phase_names) == 5
    _compare_runs(ref, got)
    if record:
        assert set(got.signals) == set(ref.signals)
        # During the push the reaction carries it: R = dL/dt + M g - F.
        k = np.searchsorted(got.t, 0.52)
        assert got.phase[k] == 1


def test_a_hard_push_fails_the_same_way(robot):
    ctrl = TwistingWalkingController(robot)
    push = [ExternalForce("torso_com", (40.0, 0.0), 0.5, 0.1)]
    ref = hg.simulate(robot, ctrl.start_state(), controller=ctrl, disturbances=push, tol=TOL, record=False)
    got = hg.simulate(robot, ctrl.start_state(), controller=ctrl, disturbances=push, tol=TOL, record=False,
                      backend="fast")
    assert ref.status == "invalid" and "centre of pressure" in ref.message
    _compare_runs(ref, got)


def test_singular_impact_has_the_reference_code(robot):
    """The compiled reset reports the singular pinned impact (legs straight and in
    line) as ``Biped7.heel_strike`` does: code 6, NaN state and impulse."""
    from hybridgait.fast import _api

    ctrl = TwistingWalkingController(robot)
    b = _api.bind(robot, ctrl)
    x = np.zeros(12)
    x[6:] = 0.1
    x_plus, impulse = np.zeros(12), np.zeros(8)
    code = b.mod.reset(0, 0, 0.0, x, b.p, x_plus, impulse)
    assert b.spec.reasons[code - 1] == "impact matrix is singular"
    assert np.all(np.isnan(x_plus)) and np.all(np.isnan(impulse[:6]))
    assert "singular" in robot.heel_strike(x).reason


# -- the super-twisting law: 6 integral states in the phase state ----------------------

SUPER = SuperTwistingLaw(2.5, 1.0, 0.5)


def test_super_twisting_vector_field_and_jacobian_are_the_references(robot):
    """The compiled 18-state vector field (joint states, then the law states ``w``)
    and its Jacobian against the reference phase's, at states along the walk with
    nonzero ``w`` (a plant/controller model error, so the plant's dynamics are used)."""
    wrong = hg.Biped7(m1=10.1, m3=20.4)
    ctrl = TwistingWalkingController(robot, law=SUPER, controller_model=wrong)
    ph = robot.hybrid_system(controller=ctrl).phases["single_support"]
    b = fast._api.bind(robot, ctrl)
    assert b.nk == ph.dim == 18 and b.nf == 12
    rng = np.random.default_rng(3)
    x0 = ph.from_full(ctrl.start_state())
    for _ in range(5):
        x = x0 + 1e-2 * rng.standard_normal(18)
        ref = np.asarray(ph.rhs(0.0, x))
        got = np.empty(18)
        b.mod.rhs(0, 0.0, x, b.p, got)
        np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-11 * np.abs(ref).max())
        J_ref = ph.jacobian(0.0, x)
        J = np.empty(18 * 18)
        b.mod.jac(0, 0.0, x, b.p, J)
        assert np.max(np.abs(J.reshape(18, 18) - J_ref)) < 1e-6 * np.abs(J_ref).max()


def test_super_twisting_walks_as_the_reference(robot):
    ctrl = TwistingWalkingController(robot, law=SUPER)
    ref, got = _compare(robot, ctrl, ctrl.start_state(), steps=2)
    assert got.success and got.state.shape == (12,)
    assert all(i.state_minus.shape == i.state_plus.shape == (12,) for i in got.impacts)


def test_super_twisting_records_the_torques_it_applied(robot):
    """The fast path's recorded torques use the law state of each sample (as the
    reference's, ``tests/control/test_walking.py``): against the same closed loop
    integrated independently by scipy at the recorded times."""
    from scipy.integrate import solve_ivp

    ctrl = TwistingWalkingController(robot, law=SUPER)
    traj = hg.simulate(robot, ctrl.start_state(), controller=ctrl, tol=TOL, backend="fast")
    assert traj.success and traj.x.shape[1] == 12
    s = traj.signals
    assert np.all(np.isfinite(s["torques"])) and np.all(s["contact_ok"])
    ph = robot.hybrid_system(controller=ctrl).phases["single_support"]
    rows = np.flatnonzero(traj.t <= 0.6)
    ref = solve_ivp(ph.rhs, (0.0, traj.t[rows[-1]]), ph.from_full(ctrl.start_state()), method="DOP853",
                    rtol=1e-11, atol=1e-13, t_eval=traj.t[rows])
    tau_ref = np.array([ctrl.torques(t, z[:12], z[12:]) for t, z in zip(ref.t, ref.y.T)])
    err = np.abs(s["torques"][rows] - tau_ref).max()
    naive = np.abs(np.array([ctrl.torques(t, x) for t, x in zip(traj.t[rows], traj.x[rows])]) - tau_ref).max()
    assert err < 100 * TOL.rtol * np.abs(tau_ref).max() < 0.01 * naive


def test_super_twisting_batch_rows_are_single_maps(robot):
    ctrl = TwistingWalkingController(robot, law=SUPER)
    x = ctrl.start_state()
    one = hg.step_map(robot, x, controller=ctrl, tol=TOL, backend="fast")
    res = fast.step_map_batch(robot, np.array([x, x]), controller=ctrl, tol=TOL, workers=1)
    assert res.states.shape == (2, 1, 12) and list(res.status) == ["completed"] * 2
    assert np.array_equal(res.states[0, 0], one.state)
    assert res.step_times[0, 0] == one.step_time


@pytest.mark.parametrize("model_error", [False, True], ids=["exact", "model_error"])
def test_default_law_vector_field_is_the_references_bitwise(robot, model_error):
    """The kernel evaluates ``WalkingOutputs.evaluate_floats``, the reduced solve and the
    generated inverse dynamics in the reference's order: the same floats, at states
    away from and inside the law's smoothing layer; the decoupling guard too."""
    cm = hg.Biped7(m1=10.1, m3=20.4) if model_error else None
    ctrl = TwistingWalkingController(robot, controller_model=cm)
    hs = robot.hybrid_system(controller=ctrl)
    ph = hs.phases["single_support"]
    b = fast._api.bind(robot, ctrl)
    rng = np.random.default_rng(5)
    x0 = hg.step_map(robot, ctrl.start_state(), controller=ctrl, tol=TOL).impacts[-1].state_minus
    guard = [g for g in ph.guards if g.name == "decoupling"][0]
    for scale in (1e-2, 1e-7, 0.0):
        x = x0 + scale * rng.standard_normal(12)
        got = np.empty(12)
        b.mod.rhs(0, 0.0, x, b.p, got)
        assert np.array_equal(got, np.asarray(ph.rhs(0.0, x)))
        assert b.mod.guard(0, 5, 0.0, x, b.p) == guard.fun(0.0, x)
