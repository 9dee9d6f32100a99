"""The walking controller on the 7-link biped: outputs (eq. 16), linearization (eq. 18),
the nominal walk, the paper's tangential-target setting and push recovery."""
import numpy as np
import pytest

import hybridgait as hg
from hybridgait.control import FiniteTimeLaw, PDLaw, TwistingLaw
from hybridgait.control import (PAPER_GAINS, SingularDecouplingError, TwistingWalkingController,
                                WalkingOutputs, linearizing_torques)
from hybridgait.control.scenarios import inertia_error, paper_controller, paper_push, perturbed_model

ROBOT = hg.Biped7()
#: Closed-loop walks: looser than the library default (the law is only Hoelder
#: continuous inside its smoothing layer), well below every tolerance checked here.
TOL = hg.Tolerances(rtol=1e-8, atol=1e-10)  # = conftest.WALK_TOL, which the shared walk uses
RNG = np.random.default_rng(16)


@pytest.fixture(scope="module")
def nominal(nominal_walk):
    return nominal_walk


def _impact_rows(traj):
    return [int(np.flatnonzero(traj.t == imp.t)[0]) for imp in traj.heel_strikes]


def test_parabola_has_roots_at_the_step_length():
    o = WalkingOutputs(step_length=0.2, foot_height=0.04)
    for u in (-0.2, 0.2):
        assert o.parabola(u)[0] == pytest.approx(0.0, abs=1e-15)
    assert o.parabola(0.0)[0] == pytest.approx(0.04)


def test_determinant_matches_appendix_a2():
    for _ in range(5):
        q = RNG.uniform(-0.5, 0.5, 6)
        det = WalkingOutputs.determinant(ROBOT, q)
        ref = 8 * ROBOT.l1 * ROBOT.l4 * ROBOT.l5 * np.cos(q[0]) * np.sin(q[3] - q[4])
        assert abs(det) == pytest.approx(abs(ref), rel=1e-12)


def test_singular_decoupling_raises():
    ctrl = TwistingWalkingController(ROBOT)
    x = np.zeros(12)
    x[3] = x[4] = 0.2  # straight swing knee
    with pytest.raises(SingularDecouplingError, match="singular"):
        ctrl.torques(0.0, x)


def test_exact_linearization_gives_double_integrators():
    """With the plant as controller model, ddy = v exactly (eq. 19)."""
    o = WalkingOutputs()
    for _ in range(3):
        x = np.concatenate([ROBOT.double_support_pose(0.15, 0.7) + RNG.normal(0, 0.05, 6),
                            RNG.normal(0, 0.5, 6)])
        v = RNG.normal(size=6)
        tau, _, _ = linearizing_torques(ROBOT, o, x, v)
        ddq = ROBOT.accelerations(x, ROBOT.generalized_forces(tau))
        _, _, Jh, bias = o.evaluate(ROBOT, x[:6], x[6:])
        np.testing.assert_allclose(Jh @ ddq + bias, v, atol=1e-9)


def test_scalar_closed_loop_matches_the_general_formulas():
    """The float path of the right-hand side (generated controller kinematics, 3 x 3
    solve, law per component) against the numpy formulas of eq. (16)-(18)."""
    ctrl = TwistingWalkingController(ROBOT)
    err = TwistingWalkingController(ROBOT, controller_model=perturbed_model(ROBOT, 0.01))
    assert ctrl.scalar_closed_loop().exact and not err.scalar_closed_loop().exact
    assert TwistingWalkingController(ROBOT, law=PDLaw()).scalar_closed_loop() is None
    for _ in range(20):
        x = np.concatenate([RNG.uniform(-0.5, 0.5, 6), RNG.normal(size=6)])
        y, dy, Jh, bias = ctrl.outputs._evaluate_points(ROBOT, x[:6], x[6:])
        for a, b in zip((y, dy, Jh, bias), ctrl.outputs.evaluate(ROBOT, x[:6], x[6:])):
            assert np.allclose(a, b, rtol=1e-13, atol=1e-13)
        # The parabola's slope adds a multiple of row 1 to row 2: the same determinant.
        assert WalkingOutputs.determinant(ROBOT, x[:6]) == pytest.approx(np.linalg.det(Jh), rel=1e-12, abs=1e-14)
        for c in (ctrl, err):
            cm = c.controller_model
            y, dy, Jh, bias = c.outputs._evaluate_points(cm, x[:6], x[6:])
            ddq = np.linalg.solve(Jh, c.law(y, dy) - bias)
            tau = cm.joint_torques(cm.mass_matrix(x[:6]) @ ddq + cm.bias(x[:6], x[6:]))
            loop, xl = c.scalar_closed_loop(), x.tolist()
            assert np.allclose(loop.commanded(xl), ddq, rtol=1e-10, atol=1e-10)
            assert np.allclose(loop.torques(xl, loop.commanded(xl)), tau, rtol=1e-10, atol=1e-9)
            assert np.allclose(c.torques(0.0, x), tau, rtol=1e-10, atol=1e-9)
            assert np.allclose(loop.accelerations(xl, tau), ROBOT.accelerations(x, ROBOT.generalized_forces(tau)),
                               rtol=1e-10, atol=1e-9)
        # The hybrid system's right-hand side: the plant's accelerations are the commanded ones.
        phase = next(iter(ROBOT.hybrid_system(controller=ctrl).phases.values()))
        f = np.asarray(phase.rhs(0.0, x), float)
        ref = ROBOT.accelerations(x, ROBOT.generalized_forces(ctrl.torques(0.0, x)))
        assert np.array_equal(f[:6], x[6:]) and np.allclose(f[6:], ref, rtol=1e-9, atol=1e-8)


def test_start_state_is_a_rest_pose_with_both_feet_flat():
    ctrl = TwistingWalkingController(ROBOT)
    x0 = ctrl.start_state()
    pts = ROBOT.points(x0)
    assert pts["swing_ankle"] == pytest.approx([-0.15, 0.0], abs=1e-12)
    assert pts["hip"][0] == pytest.approx(-0.3 * 0.15)
    assert np.all(x0[6:] == 0) and x0[5] == 0
    assert x0[3] - x0[4] > 0  # the knee bends forward: the branch the walk lives on


def test_nominal_walk(nominal):
    ctrl, traj = nominal
    assert traj.success, traj.message
    assert len(traj.heel_strikes) == 3
    s = traj.signals
    for k, imp in zip(_impact_rows(traj), traj.heel_strikes):
        v = ROBOT.point_jacobian("swing_ankle", imp.state_minus[:6]) @ imp.state_minus[6:]
        assert v[1] < -0.01  # a real, transversal impact (m/s)
        y = s["outputs"][k]
        # y2 (foot on the parabola), y5 (torso) and y6 (foot flat) have converged;
        # y1 = -target_offset at the touchdown; y3, y4 are within 3 % of their start.
        assert np.all(np.abs(y[[1, 4, 5]]) < 1e-5)
        assert y[0] == pytest.approx(-ctrl.outputs.target_offset, abs=1e-5)
        assert abs(y[2]) < 0.03 * 0.15 and abs(y[3]) < 0.03 * 0.19
        assert ROBOT.step_length(imp.state_minus) == pytest.approx(0.15, abs=1e-5)
    assert np.all(np.abs(s["cop"]) < ROBOT.l0)
    assert np.all(s["grf"][:, 1] > 0) and np.all(s["contact_ok"])
    assert s["torques"].shape == (len(traj.t), 6)


def test_paper_target_offset_zero_still_impacts():
    """With the paper's target on the parabola's root, y1 overshoots (the law twists)
    so the ankle still crosses the ground with a downward velocity."""
    ctrl = TwistingWalkingController(ROBOT, target_offset=0.0)
    traj = hg.simulate(ROBOT, ctrl.start_state(), steps=2, controller=ctrl, tol=TOL)
    assert traj.success, traj.message
    for imp in traj.heel_strikes:
        v = ROBOT.point_jacobian("swing_ankle", imp.state_minus[:6]) @ imp.state_minus[6:]
        assert v[1] < -0.01 and v[0] > 0


def test_push_is_rejected_within_three_steps(nominal):
    """A 66 N, 0.1 s push just after a touchdown (where the paper's push at 6.6 s falls
    in our walk): from the third touchdown on the walk is back on the nominal one.
    Pushes later in the step can drive the CoP off the foot (docs/biped7.md).  The
    deviation of the touchdown states shrinks monotonically, by more than 20 times in
    two steps (to 1e-4 in three; the slow section-4 test)."""
    ctrl, ref = nominal
    for direction in (+1, -1):
        push = paper_push(direction, t_start=0.05)
        traj = hg.simulate(ROBOT, ctrl.start_state(), steps=3, controller=ctrl, tol=TOL,
                           disturbances=[push])
        assert traj.success, traj.message
        assert [i.kind for i in traj.impacts].count("force_window") == 2
        d = [np.abs(a.state_plus - b.state_plus).max() for a, b in zip(traj.heel_strikes, ref.heel_strikes)]
        assert d[0] > 1e-3 and d[1] < d[0] and d[2] < d[0] / 20
        assert np.all(np.abs(traj.signals["cop"]) < ROBOT.l0)


def test_inertia_error_of_the_paper_scenario():
    cm = perturbed_model(ROBOT)
    err = inertia_error(ROBOT, cm, ROBOT.default_guess()[:6])
    assert 0.01 < err < 0.015  # "a bit more than 1 %"


def test_push_outside_the_walk_is_reported_not_raised():
    """A strong push makes the CoP leave the foot: status 'invalid' with the reason."""
    ctrl = TwistingWalkingController(ROBOT)
    push = hg.hybrid.forces.ExternalForce("torso_com", (600.0, 0.0), t_start=0.3, duration=0.1)
    traj = hg.simulate(ROBOT, ctrl.start_state(), steps=1, controller=ctrl, tol=TOL, disturbances=[push])
    assert traj.status == "invalid"
    assert "pressure" in traj.message or "reaction" in traj.message


@pytest.mark.parametrize("kw", [dict(step_length=-0.1), dict(hip_ratio=0.0), dict(foot_height=0.0),
                                dict(target_offset=-0.001), dict(alpha=1.5), dict(gains=((1, 2), (1,))),
                                dict(gains=(PAPER_GAINS, PAPER_GAINS), law=lambda y, dy, w: -y)])
def test_bad_controller_arguments_raise(kw):
    with pytest.raises(ValueError):
        TwistingWalkingController(ROBOT, **kw)


def test_controller_needs_a_biped7():
    with pytest.raises(ValueError, match="Biped7"):
        TwistingWalkingController(hg.CompassGait())


def test_bad_disturbance_point_raises():
    ctrl = TwistingWalkingController(ROBOT)
    push = hg.hybrid.forces.ExternalForce("elbow", (1.0, 0.0), t_start=0.1, duration=0.1)
    with pytest.raises(ValueError, match="point"):
        hg.simulate(ROBOT, ctrl.start_state(), controller=ctrl, disturbances=[push])


@pytest.mark.slow
@pytest.mark.parametrize("direction", [+1, -1])
def test_section4_ten_steps_with_push_and_model_error(direction):
    """Section 4: paper gains, 1 % model error, 66 N push at 6.6 s: ten steps, contact
    valid throughout, and the touchdown states back within 1e-4 of the undisturbed
    walk three steps after the push."""
    ctrl = paper_controller(ROBOT)
    ref = hg.simulate(ROBOT, ctrl.start_state(), steps=10, controller=ctrl, tol=TOL)
    traj = hg.simulate(ROBOT, ctrl.start_state(), steps=10, controller=ctrl, tol=TOL,
                       disturbances=[paper_push(direction)])
    assert ref.success and traj.success, traj.message
    assert np.all(traj.signals["contact_ok"])
    k = next(i for i, imp in enumerate(traj.heel_strikes) if imp.t > 6.7)
    d = [np.abs(a.state_plus - b.state_plus).max() for a, b in zip(traj.heel_strikes, ref.heel_strikes)]
    assert d[k] > 1e-3 and max(d[k + 3:]) < 1e-4


def test_super_twisting_records_the_torques_it_applied():
    """A law with internal states: the recorded torques and CoP use the law state of
    each sample.  Reference: the same closed loop (12 + 6 states) integrated
    independently by scipy at the recorded times.  Ignoring the law state (w = 0)
    would be off by ~15 N m; the recorded ones agree to the integration accuracy."""
    from scipy.integrate import solve_ivp

    from hybridgait.control import SuperTwistingLaw

    ctrl = TwistingWalkingController(ROBOT, law=SuperTwistingLaw(2.5, 1.0, 0.5))
    traj = hg.simulate(ROBOT, ctrl.start_state(), steps=1, controller=ctrl, tol=TOL)
    assert traj.success, traj.message
    s = traj.signals
    assert np.all(np.isfinite(s["torques"])) and np.all(np.isfinite(s["cop"]))
    assert np.all(s["contact_ok"]) and np.all(np.abs(s["cop"]) < ROBOT.l0)
    ph = ROBOT.hybrid_system(controller=ctrl).phases["single_support"]
    rows = np.flatnonzero(traj.t <= 0.6)
    ref = solve_ivp(ph.rhs, (0.0, traj.t[rows[-1]]), ph.from_full(ctrl.start_state()), method="DOP853",
                    rtol=1e-11, atol=1e-13, t_eval=traj.t[rows])
    tau_ref = np.array([ctrl.torques(t, z[:12], z[12:]) for t, z in zip(ref.t, ref.y.T)])
    scale = np.abs(tau_ref).max()
    err = np.abs(s["torques"][rows] - tau_ref).max()
    naive = np.abs(np.array([ctrl.torques(t, x) for t, x in zip(traj.t[rows], traj.x[rows])]) - tau_ref).max()
    assert err < 100 * TOL.rtol * scale < 0.01 * naive
    # Just after the touchdown the law state is reset to zero.
    k = int(np.flatnonzero(traj.t == traj.heel_strikes[0].t)[-1])
    np.testing.assert_array_equal(s["torques"][k], ctrl.torques(traj.t[k], traj.x[k], np.zeros(6)))


@pytest.mark.slow
def test_closed_loop_multipliers_agree_with_finite_differences_of_the_map(biped):
    """The closed-loop Poincare map (pinned impact, 7 section coordinates): the
    variational Jacobian (law slope exact inside its layer) against central
    differences of the map itself, step h = 1e-4 at rtol 1e-10 (error ~ h^2 |P'''| +
    rtol / h ~ 1e-6; asserted 100 times that).  With the vector field differenced
    across the layer instead, the small multipliers were off by ~0.02 (docs/biped7.md)."""
    from hybridgait.analysis import section_map

    ctrl = TwistingWalkingController(biped)
    x = ctrl.start_state()
    tol = hg.Tolerances(rtol=1e-9, atol=1e-11, newton=1e-7)
    for _ in range(3):
        x = hg.step_map(biped, x, controller=ctrl, tol=tol).state
    lc = hg.find_limit_cycle(biped, x, controller=ctrl, tol=tol)
    assert lc.success and lc.stable, lc.message
    assert lc.step_length == pytest.approx(0.15, abs=1e-4)
    sec = biped.section()
    z = sec.reduce(lc.state)
    fine = hg.Tolerances(rtol=1e-10, atol=1e-12)
    h = 1e-4
    cols = []
    for j in range(z.size):
        e = np.zeros(z.size)
        e[j] = h
        fp, _ = section_map(biped, z + e, tol=fine, controller=ctrl)
        fm, _ = section_map(biped, z - e, tol=fine, controller=ctrl)
        cols.append((fp - fm) / (2 * h))
    J = np.column_stack(cols)
    assert np.abs(J - lc.jacobian).max() < 1e-4
    ev = np.linalg.eigvals(J)
    ev = ev[np.argsort(-np.abs(ev))]
    np.testing.assert_allclose(ev[:3], lc.multipliers[:3], atol=1e-4)
    assert np.max(np.abs(lc.multipliers)) < 0.2  # strongly stable


@pytest.mark.parametrize("backend", ["scipy", "fast"])
def test_run_started_inside_a_force_window_feels_the_force(backend):
    """A run started at ``t0`` begins in the force window holding ``t0``: a push from
    0.01 s to 0.31 s seen by a run from t0 = 0.05 s is the push from -0.04 s to
    0.26 s seen from t0 = 0 (the closed loop is time-invariant), not no push.  The
    two differ by the integration's tolerance-level difference, amplified by the law's
    stiff smoothing layer (a few 1e-7 on the fast backend): bounded here by 1e-3 of
    the push's effect (shortening the push by 0.04 s changes the end by about 1e-1 of it)."""
    if backend == "fast":
        pytest.importorskip("numba")
    ctrl = TwistingWalkingController(ROBOT)
    x0 = ctrl.start_state()
    force = hg.hybrid.forces.ExternalForce

    def walk(t0, t_start):
        return hg.simulate(ROBOT, x0, steps=1, controller=ctrl, tol=TOL, t0=t0, backend=backend,
                           disturbances=[force("torso_com", (30.0, 0.0), t_start=t_start, duration=0.3)])

    late, shifted = walk(0.05, 0.01), walk(0.0, -0.04)
    free = hg.simulate(ROBOT, x0, steps=1, controller=ctrl, tol=TOL, backend=backend)
    assert late.success and shifted.success, (late.message, shifted.message)
    assert late.phase_names[late.phase[0]] == "single_support#1"
    assert [i.kind for i in late.impacts] == ["force_window", "heel_strike"]
    assert late.t[-1] - 0.05 == pytest.approx(shifted.t[-1], abs=1e-8)
    effect = np.abs(late.x[-1] - free.x[-1]).max()
    assert effect > 1e-2
    assert np.abs(late.x[-1] - shifted.x[-1]).max() < 1e-3 * effect


def test_controller_attributes_are_read_only():
    """The closed loop is derived from the law, outputs and models at construction:
    assigning one would leave it stale (the torques of the old law), so it raises and
    names the with_* copies; those copies do change the torques."""
    from hybridgait.control import FiniteTimeLaw

    ctrl = TwistingWalkingController(ROBOT)
    x = ctrl.start_state()
    for name, value in (("law", FiniteTimeLaw(10.0, 10.0, 0.7, 1e-6)), ("outputs", ctrl.outputs),
                        ("model", ROBOT), ("gain_scale", 2.0)):
        with pytest.raises(AttributeError, match="read-only.*with_"):
            setattr(ctrl, name, value)
    tau = ctrl.torques(0.0, x)
    doubled = ctrl.with_law_params(gain_scale=2.0)
    assert doubled.gain_scale == 2.0 and ctrl.gain_scale == 1.0
    assert not np.allclose(doubled.torques(0.0, x), tau)
    np.testing.assert_array_equal(ctrl.torques(0.0, x), tau)


def test_a_gain_array_changed_after_construction_leaves_the_controller_as_built():
    """The closed loop is derived from the gains once: a law keeps read-only copies of
    the arrays it was given, so changing the caller's array changes neither the law nor
    the torques (it used to change the law's array and not the derived loop)."""
    g = np.array(PAPER_GAINS, float)
    ctrl = TwistingWalkingController(ROBOT, gains=(g, g))
    x = ctrl.start_state()
    tau = ctrl.torques(0.0, x)
    g *= 2.0
    np.testing.assert_array_equal(ctrl.law.k1, PAPER_GAINS)
    np.testing.assert_array_equal(ctrl.torques(0.0, x), tau)
    with pytest.raises(ValueError, match="read-only"):
        ctrl.law.k1[0] = 1.0


@pytest.mark.parametrize("make, match", [
    (lambda: TwistingWalkingController(ROBOT, gains=2.5), "gains must be a pair"),
    (lambda: TwistingWalkingController(ROBOT, gains=PAPER_GAINS), "gains must be a pair"),
    (lambda: TwistingWalkingController(ROBOT, law=FiniteTimeLaw((1.0, 2.0, 3.0), (1.0, 2.0, 3.0))),
     r"FiniteTimeLaw.k1 must be a scalar or 6 values"),
    (lambda: FiniteTimeLaw(k1=()), "k1 must be a positive number"),
    (lambda: FiniteTimeLaw(k1=(1.0, 2.0, 3.0)), "all of one length"),
    (lambda: TwistingLaw(r1=(3.0, 3.0, 3.0), r2=(1.0,) * 6), "all of one length"),
])
def test_malformed_gains_are_refused_with_their_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_a_pair_of_a_per_output_gain_and_a_scalar_is_a_valid_gains_pair():
    mixed = TwistingWalkingController(ROBOT, gains=(np.array(PAPER_GAINS), 2.5))
    assert mixed.law.k1.shape == (6,) and mixed.law.k2.shape == ()
    assert TwistingWalkingController(ROBOT, gains=(2.5, list(PAPER_GAINS))).law.k2.shape == (6,)


def test_the_pd_law_has_no_smoothing_parameter():
    """PDLaw is continuous: ``smoothing`` is fixed at 0 (the compiled backend reads it),
    neither an argument nor a parameter a continuation could follow to no effect."""
    law = PDLaw()
    assert law.smoothing == 0.0
    with pytest.raises(TypeError):
        PDLaw(smoothing=1.0)
    assert TwistingWalkingController(ROBOT, law=law).law_parameters() == ("kp", "kd", "gain_scale")


def test_an_incomplete_controller_is_refused_before_the_run():
    class TorquesOnly:
        n_states = 0

        def torques(self, t, x, w):
            return np.zeros(6)

    with pytest.raises(ValueError, match="lacks decoupling_determinant"):
        hg.simulate(ROBOT, TwistingWalkingController(ROBOT).start_state(), controller=TorquesOnly())


def test_a_push_on_the_support_foot_is_refused():
    """The support foot is flat and at rest: a force on it goes into the ground (its
    Jacobian is zero), and the foot's moment balance would not see it."""
    ctrl = TwistingWalkingController(ROBOT)
    for point in ("support_toe", "support_heel", "support_ankle"):
        push = hg.hybrid.forces.ExternalForce(point, (0.0, -500.0), t_start=0.1, duration=0.1)
        with pytest.raises(ValueError, match="support foot"):
            hg.simulate(ROBOT, ctrl.start_state(), controller=ctrl, disturbances=[push])


def test_a_nan_pre_impact_state_is_not_a_valid_impact():
    x = TwistingWalkingController(ROBOT).start_state().copy()
    x[7] = np.nan
    r = ROBOT.heel_strike(x)
    assert not r.ok and "not finite" in r.reason


@pytest.mark.parametrize("backend", ["scipy", "fast"])
def test_a_start_state_that_breaks_contact_is_invalid_at_once(backend):
    """The contact guards see the conditions being crossed, so a start state already
    outside them (the CoP past the heel under the controller's torques) used to run
    to "completed": it ends at once, with the reason, on both backends and in the
    step map; a start inside a push window is checked with the push."""
    if backend == "fast":
        pytest.importorskip("numba")
    ctrl = TwistingWalkingController(ROBOT)
    x0 = ctrl.start_state().copy()
    x0[6] = 0.8
    traj = hg.simulate(ROBOT, x0, steps=1, controller=ctrl, tol=TOL, backend=backend)
    assert traj.status == "invalid" and "the start state" in traj.message and "CoP" in traj.message
    assert traj.steps == 0 and len(traj.t) == 1 and not traj.signals["contact_ok"][0]
    sm = hg.step_map(ROBOT, x0, controller=ctrl, tol=TOL, backend=backend)
    assert not sm.success and sm.status == "invalid" and "the start state" in sm.message
    push = hg.hybrid.forces.ExternalForce("torso_com", (0.0, 2000.0), t_start=0.0, duration=0.1)  # lifts the robot
    pushed = hg.simulate(ROBOT, ctrl.start_state(), steps=1, controller=ctrl, tol=TOL, backend=backend,
                         disturbances=[push])
    assert pushed.status == "invalid" and "the start state" in pushed.message
    # the nominal start is inside the conditions and walks
    assert hg.step_map(ROBOT, ctrl.start_state(), controller=ctrl, tol=TOL, backend=backend).success
