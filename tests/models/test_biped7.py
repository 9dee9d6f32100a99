"""The 7-link biped with feet: generated equations, impact (section 2.2), ground reaction."""
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import hybridgait as hg
from hybridgait.models._generated import biped7 as gen
from hybridgait.models.biped7 import ACTUATION, RELABEL, relabel
from hybridgait.symbolic.builders import biped7 as builder

RNG = np.random.default_rng(7)
ROBOT = hg.Biped7()


def random_state(rng=RNG, scale=0.4):
    q = rng.uniform(-scale, scale, 6)
    q[3] += 0.3  # a bent swing knee, away from q4 = q5
    return np.concatenate([q, rng.uniform(-1.0, 1.0, 6)])


def walking_state():
    """A pre-impact state of the nominal walk (swing ankle on the ground, moving down)."""
    q = ROBOT.double_support_pose(0.15, 0.7)
    dq = np.array([0.02, -0.02, 0.0, -0.19, 0.36, 0.0])
    J = ROBOT.point_jacobian("swing_ankle", q)
    return np.concatenate([q, dq]), J @ dq


@pytest.fixture(scope="module")
def fresh():
    s = builder.system(simplify=False)
    args = s.q + s.dq + s.parameters
    M = sp.lambdify(args, s.mass_matrix, "numpy")
    bias = sp.lambdify(args, s.coriolis + s.gravity_vector, "numpy")
    E = sp.lambdify(args, [s.kinetic_energy, s.potential_energy], "numpy")
    J5 = sp.lambdify(args, s.point_jacobian("swing_ankle"), "numpy")
    return M, bias, E, J5


@pytest.mark.parametrize("seed", range(3))
def test_generated_equals_fresh_derivation(fresh, seed):
    M, bias, E, J5 = fresh
    rng = np.random.default_rng(seed)
    robot = ROBOT.with_params(m3=rng.uniform(10, 30), torso_com=rng.uniform(0.2, 0.8), l2=0.3)
    x = random_state(rng)
    args = list(x) + list(robot.p)
    scale = np.max(np.abs(M(*args)))
    np.testing.assert_allclose(robot.mass_matrix(x[:6]), M(*args), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(robot.bias(x[:6], x[6:]), np.ravel(bias(*args)), rtol=1e-11, atol=1e-10)
    np.testing.assert_allclose(gen.energy(list(x), robot.p), E(*args), rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(robot.point_jacobian("swing_ankle", x[:6]), J5(*args), atol=1e-14)


def test_mass_matrix_structure():
    for _ in range(5):
        B = ROBOT.mass_matrix(random_state()[:6])
        np.testing.assert_allclose(B, B.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(B) > 0)
        # Feet have their centre of mass at the ankle: the swing foot's rotation is
        # decoupled, which is what makes the cross term of Lemma 1 vanish.
        np.testing.assert_allclose(B[:5, 5], 0.0, atol=1e-14)
        assert B[5, 5] == pytest.approx(ROBOT.m6 * (2 * ROBOT.l6) ** 2 / 12)


def test_energy_balance_equals_actuator_work():
    """d(T + V)/dt = dq . A tau: integrate the work alongside the motion."""
    def tau(t):
        return np.array([3.0, -2.0, 1.5, 2.5, -1.0, 0.2]) * np.sin(3.0 * t + np.arange(6))

    def f(t, z):
        x = z[:12]
        u = ACTUATION @ tau(t)
        return np.concatenate([x[6:], ROBOT.accelerations(x, u), [x[6:] @ u]])

    x0 = np.concatenate([ROBOT.double_support_pose(0.15, 0.7), np.zeros(6)])
    rtol = 1e-11
    sol = solve_ivp(f, (0.0, 0.4), np.concatenate([x0, [0.0]]), method="DOP853", rtol=rtol, atol=1e-12)
    gained = ROBOT.energy(sol.y[:12, -1]) - ROBOT.energy(x0)
    work = sol.y[12, -1]
    assert abs(work) > 1.0
    scale = ROBOT.total_mass * ROBOT.g * 1.0  # J, the size of the potential energy
    assert abs(gained - work) < 100 * rtol * scale


def test_actuation_map_inverse():
    tau = RNG.normal(size=6)
    np.testing.assert_allclose(ROBOT.joint_torques(ROBOT.generalized_forces(tau)), tau, atol=1e-14)
    assert np.linalg.det(ACTUATION) == pytest.approx(1.0)


def test_relabel_is_an_involution():
    np.testing.assert_array_equal(RELABEL @ RELABEL, np.eye(5))
    x = random_state()
    x[5] = x[11] = 0.0
    np.testing.assert_allclose(relabel(relabel(x)), x)


def test_pi_lemma_and_impulse_consistency():
    for _ in range(5):
        x = random_state()
        q, dq = x[:6], x[6:]
        Pi = ROBOT.impact_matrix(q)
        assert np.linalg.cond(Pi) < 1e8
        B = ROBOT.mass_matrix(q)
        J5 = ROBOT.point_jacobian("swing_ankle", q)
        e6 = np.eye(6)[5]
        # The cross term of the proof of Lemma 1.
        assert abs(J5 @ np.linalg.solve(B, e6)).max() < 1e-12
        dqp, new, old = ROBOT.impact_pinned(x)
        np.testing.assert_allclose(J5 @ dqp, 0.0, atol=1e-12)
        assert abs(dqp[5]) < 1e-12
        np.testing.assert_allclose(B @ (dqp - dq), J5.T @ new[:2] + e6 * new[2], atol=1e-11)
        # Plastic: kinetic energy (absolute velocities, both feet at rest) only decreases.
        assert dqp @ B @ dqp <= dq @ B @ dq + 1e-12


def test_pinned_impact_equals_fully_constrained_floating_impact():
    """Eq. (8) on the pinned model = the 9-dof model with both feet held; the
    old foot's impulse from it is the one Biped7 reports."""
    x = random_state()
    dqp, new, old = ROBOT.impact_pinned(x)
    Me, J5 = ROBOT._floating(x[:6])
    C = np.zeros((6, 9))
    C[:2], C[2, 6] = J5, 1.0
    C[3, 7] = C[4, 8] = C[5, 0] = 1.0
    dqe = np.concatenate([[0.0], x[6:], [0.0, 0.0]])
    sol = hg.hybrid.impacts.plastic_impact(Me, C, dqe)
    np.testing.assert_allclose(sol[0][1:7], dqp, atol=1e-11)
    np.testing.assert_allclose(sol[1][:3], new, atol=1e-10)
    np.testing.assert_allclose(sol[1][3:], old, atol=1e-10)


def test_free_impact_constraints_and_lift_off():
    x, v5 = walking_state()
    assert v5[1] < 0
    dqe, new = ROBOT.impact_free(x)
    Me, J5 = ROBOT._floating(x[:6])
    np.testing.assert_allclose(J5 @ dqe, 0.0, atol=1e-12)
    assert abs(dqe[6]) < 1e-12
    lift = ROBOT.old_foot_velocity(dqe)
    assert np.all(lift > 0)  # the trailing foot leaves the ground
    _, _, old = ROBOT.impact_pinned(x)
    assert old[1] < 0  # so holding it down would need the ground to pull
    r = ROBOT.heel_strike(x)
    assert r.ok, r.reason
    post = r.state
    pts = ROBOT.points(post)
    assert pts["swing_ankle"][1] == pytest.approx(0.0, abs=1e-12)
    assert pts["swing_ankle"][0] == pytest.approx(-ROBOT.step_length(x), abs=1e-12)
    np.testing.assert_allclose(ROBOT.point_jacobian("swing_ankle", post[:6]) @ post[6:], 0.0, atol=1e-12)


def test_floating_impact_reset():
    robot = ROBOT.with_params(impact="floating")
    x, _ = walking_state()
    r = robot.heel_strike(x)
    assert r.ok, r.reason
    dqe, _ = robot.impact_free(x)
    assert r.state[11] == pytest.approx(dqe[0])
    v = robot.point_jacobian("swing_ankle", r.state[:6]) @ r.state[6:]
    np.testing.assert_allclose(v, dqe[7:9], atol=1e-12)  # the old ankle's velocity


def test_singular_pinned_impact_is_an_invalid_reset_not_a_crash():
    """Both legs straight and in line: the swing ankle cannot move vertically, the
    pinned impact's matrix (eq. 8) is singular.  The reset reports it (NaN state)."""
    x = np.zeros(12)
    x[6:] = 0.1
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(ROBOT.impact_matrix(x[:6]), np.ones(9))
    r = ROBOT.heel_strike(x)
    assert not r.ok and "singular" in r.reason
    assert np.all(np.isnan(r.state)) and np.all(np.isnan(r.impulse))


def test_static_ground_reaction_and_cop_is_com_projection():
    """At rest with torques balancing gravity, R = (0, M g) and the CoP is under the
    centre of mass (the moment balance of eq. 13 about the ankle)."""
    q = ROBOT.double_support_pose(0.15, 0.7)
    x = np.concatenate([q, np.zeros(6)])
    u = ROBOT.bias(q, np.zeros(6))
    tau = ROBOT.joint_torques(u)
    ddq = ROBOT.accelerations(x, u)
    np.testing.assert_allclose(ddq, 0.0, atol=1e-10)
    R = ROBOT.ground_reaction(x, ddq)
    np.testing.assert_allclose(R, [0.0, ROBOT.total_mass * ROBOT.g], atol=1e-9)
    pts = ROBOT.points(x)
    com_x = sum(m * pts[n][0] for m, n in [(ROBOT.m1, "support_shank_com"), (ROBOT.m2, "support_thigh_com"),
                                              (ROBOT.m3, "torso_com"), (ROBOT.m4, "swing_thigh_com"),
                                              (ROBOT.m5, "swing_shank_com"), (ROBOT.m6, "swing_ankle")])
    assert ROBOT.centre_of_pressure(tau[0], R) == pytest.approx(com_x / ROBOT.total_mass, abs=1e-12)


def test_section_round_trip():
    x, _ = walking_state()
    post = ROBOT.heel_strike(x).state
    for robot, state in [(ROBOT, post), (ROBOT.with_params(impact="floating"),
                                         ROBOT.with_params(impact="floating").heel_strike(x).state)]:
        sec = robot.section()
        np.testing.assert_allclose(sec.lift(sec.reduce(state)), state, atol=1e-12)


def test_passive_walker_falls_as_a_status():
    x0 = ROBOT.default_guess()
    traj = hg.simulate(ROBOT, x0, steps=1, tol=hg.Tolerances(rtol=1e-8, atol=1e-10))
    assert traj.status in ("fell", "invalid")
    assert traj.message


@pytest.mark.parametrize("kw", [dict(l1=0.0), dict(m3=-1.0), dict(torso_com=float("nan")),
                                dict(impact="soft"), dict(check_contact=1), dict(friction=0.0)])
def test_bad_parameters_raise(kw):
    with pytest.raises(ValueError):
        hg.Biped7(**kw)


def test_unknown_point_raises():
    with pytest.raises(ValueError, match="unknown point"):
        ROBOT.point_jacobian("nose", np.zeros(6))


def test_walk_gif_has_one_frame_per_sample_time(tmp_path):
    """plotting.biped7.animate_walk (blitted frames, Pillow writer): frame count and timing."""
    Image = pytest.importorskip("PIL.Image")
    from hybridgait.plotting.biped7 import animate_walk

    from types import SimpleNamespace

    t = np.linspace(0.0, 1.0, 101)
    x = np.tile(ROBOT.default_guess(), (t.size, 1))
    x[:, 3] += 0.3 * t  # the swing thigh swings forward
    traj = SimpleNamespace(t=t, x=x, heel_strikes=())
    path = animate_walk(ROBOT, traj, tmp_path / "walk.gif", fps=20)
    with Image.open(path) as im:
        assert im.n_frames == len(np.arange(traj.t[0], traj.t[-1], 1 / 20))
        assert im.info["duration"] == 50
        first = np.asarray(im.convert("L"))
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("L"))
        assert last.min() < 128  # the stick figure is drawn
        assert np.count_nonzero(first != last) > 100  # and it moved


def test_start_states_below_the_ground_are_rejected():
    import hybridgait as hg
    from hybridgait.control import TwistingWalkingController

    robot = hg.Biped7()
    x0 = TwistingWalkingController(robot).start_state()
    robot.validate_state(x0)  # the documented rest pose is valid
    bad = x0.copy()
    bad[5] = -0.5  # swing foot tilted toe-down: its toe is in the ground
    with pytest.raises(ValueError, match="swing toe starts below the ground"):
        hg.simulate(robot, bad, controller=TwistingWalkingController(robot))
    bad = x0.copy()
    bad[0] = 3.5
    with pytest.raises(ValueError, match=r"q1 must be in \(-pi, pi\)"):
        robot.validate_state(bad)
    bad = x0.copy()
    bad[0] = bad[1] = 2.0  # support leg folded below the ankle: hip under the ground
    with pytest.raises(ValueError, match="hip must be above the ground|below the ground"):
        robot.validate_state(bad)


@pytest.mark.parametrize("support, swing", hg.Biped7.LEG_PAIRS)
def test_a_walking_plant_needs_equal_legs(support, swing):
    """The legs swap roles at every touchdown: a plant with unequal legs is refused
    early, naming the pair; as a controller model it is a model error, allowed."""
    from hybridgait.control import TwistingWalkingController

    odd = ROBOT.with_params(**{swing: 1.1 * getattr(ROBOT, swing)})
    with pytest.raises(ValueError, match=f"{swing} must equal {support}"):
        odd.hybrid_system()
    x = TwistingWalkingController(ROBOT).start_state()
    with pytest.raises(ValueError, match=f"{swing} must equal {support}"):
        hg.simulate(odd, x, steps=1)
    # As the controller's model the plant walks (the run integrates: no ValueError).
    ctrl = TwistingWalkingController(ROBOT, controller_model=odd)
    assert hg.step_map(ROBOT, x, controller=ctrl, tol=hg.Tolerances(rtol=1e-6, atol=1e-8)).nfev > 0
