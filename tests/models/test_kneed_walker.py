"""The passive kneed walker: invariants first (energy, impacts, relabelling, guards,
scale laws), then the pinned gaits of Roa et al. (2007) and Hsu Chen (2007)."""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.hybrid import DEFAULT_TOLERANCES as TOL
from hybridgait.hybrid.impacts import plastic_impact
from hybridgait.hybrid.integrate import integrate_phase
from hybridgait.models.kneed_walker import gait_branch, relabel

PAPER = dict(mc=10.0, m2=3.5, m3=1.5, a2=0.15, b2=0.35, a3=0.35, b3=0.25, g=9.81, gamma=0.05)
HSU_CHEN = dict(mc=0.5, m2=0.5, m3=0.05, a2=0.175, b2=0.325, a3=0.375, b3=0.125, g=9.81,
                gamma=0.0504)

# A cycle converged to a residual r < tol.newton has a state error below about
# r / (1 - rho) with rho ~ 0.72 the spectral radius: 10 tol.newton bounds it.  The
# multipliers come from the variational Jacobian (error ~ 1e-9, docs/analysis.md)
# evaluated at that state; the state error moves them by about |dJ/dz| 10 tol.newton,
# so 1e3 tol.newton is a safe bound.
STATE_TOL = 10 * TOL.newton
MULT_TOL = 1e3 * TOL.newton
# Energy along one phase: the integrator's local error is rtol per step, tens of steps.
ENERGY_TOL = 100 * TOL.rtol


@pytest.fixture(scope="module")
def walkers():
    return {
        "segmented": hg.KneedWalker.from_physical(**PAPER, stance_leg="segmented"),
        "lumped": hg.KneedWalker.from_physical(**PAPER, stance_leg="lumped"),
        "hsu_chen": hg.KneedWalker.from_physical(**HSU_CHEN, stance_leg="segmented"),
    }


@pytest.fixture(scope="module")
def cycles(walkers):
    return {k: hg.find_limit_cycle(w) for k, w in walkers.items()}


@pytest.fixture(scope="module")
def steps(walkers, cycles):
    return {k: hg.simulate(w, cycles[k].state, steps=1, max_step=0.02) for k, w in walkers.items()}


# -- construction ---------------------------------------------------------------------------
def test_from_physical_is_eq5_and_the_default():
    w = hg.KneedWalker.from_physical(**PAPER)
    assert w.m1 == pytest.approx(5.0, rel=1e-15)
    assert w.a1 == pytest.approx(0.63, rel=1e-14)  # l1 = 1.1, b1 = 0.47
    assert w.beta * w.a1 == pytest.approx(0.47, rel=1e-14)
    assert (w.mu, w.mu1, w.mu2) == pytest.approx((2.0, 0.7, 0.3), rel=1e-15)
    assert w.a3 * w.a1 == pytest.approx(0.35, rel=1e-13)
    d = hg.KneedWalker()
    for name in ("mu", "mu1", "mu2", "beta", "beta1", "beta2", "beta3", "gamma", "a1", "m1"):
        assert getattr(d, name) == pytest.approx(getattr(w, name), rel=1e-14), name


@pytest.mark.parametrize("changes, name", [
    (dict(mu1=0.6), "mu1 \\+ mu2"),
    (dict(beta=0.8), "beta must equal"),
    (dict(mu2=-0.3, mu1=1.3), "mu2"),
    (dict(mu=-1.0), "mu must"),
    (dict(beta3=0.0), "beta3"),
    (dict(gamma=2.0), "gamma"),
    (dict(stance_leg="rigid"), "stance_leg"),
    (dict(heel_strike="paper"), "heel_strike='paper'"),
    (dict(a1=0.0), "a1"),
    (dict(g=float("nan")), "g must be finite"),
])
def test_bad_parameters_raise_naming_them(changes, name):
    with pytest.raises(ValueError, match=name):
        hg.KneedWalker().with_params(**changes)


def test_shank_mass_must_lie_on_the_shank():
    with pytest.raises(ValueError, match="a3/a1"):
        # beta3 so large that the shank mass would be below the foot; beta kept by eq. (5).
        mu1, mu2, b1, b2, b3 = 0.7, 0.3, 0.24, 0.56, 3.0
        hg.KneedWalker(mu=2.0, mu1=mu1, mu2=mu2, beta=mu1 * b2 + mu2 * (b1 + b2 + b3), beta1=b1,
                       beta2=b2, beta3=b3)


@pytest.mark.parametrize("kw, name", [(dict(m2=-1.0), "m2"), (dict(b3=0.0), "b3"),
                                      (dict(a2=-0.1), "a2"), (dict(mc=float("inf")), "mc")])
def test_from_physical_rejects_bad_input(kw, name):
    with pytest.raises(ValueError, match=name):
        hg.KneedWalker.from_physical(**{**PAPER, **kw})


# -- invariants -------------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["segmented", "lumped", "hsu_chen"])
def test_energy_is_conserved_in_each_passive_phase(walkers, steps, key):
    w, traj = walkers[key], steps[key]
    assert traj.success
    for k in (0, 1):  # unlocked, locked
        E = np.array([w.energy(x) for x in traj.x[traj.phase == k]])
        assert E.size > 20
        assert np.ptp(E) / np.max(np.abs(E)) < ENERGY_TOL


@pytest.mark.parametrize("key", ["segmented", "lumped", "hsu_chen"])
def test_impacts_dissipate_and_the_cycle_balances_gravity(walkers, steps, key):
    """Over a periodic step the impacts dissipate what gravity supplies, M g L sin(gamma)."""
    w, traj = walkers[key], steps[key]
    knee, heel = traj.impacts
    assert (knee.kind, heel.kind) == ("knee_strike", "heel_strike")
    total_mass = w.mu + 2.0  # hip + two legs of mass m1 = 1
    L = w.step_length(heel.state_minus)
    dE_knee = w.energy(knee.state_plus) - w.energy(knee.state_minus)
    # The potential is referred to the stance foot, which moves L down the slope.
    dE_heel = w.energy(heel.state_plus) - w.energy(heel.state_minus) - total_mass * L * math.sin(w.gamma)
    assert dE_knee < 0 and dE_heel < 0
    assert dE_knee + dE_heel + total_mass * L * math.sin(w.gamma) == pytest.approx(0.0, abs=STATE_TOL * 10)


def test_lumped_swap_changes_energy_segmented_does_not(walkers, steps):
    """The lumped heel strike is a plastic impact of a compass gait whose legs are point masses:
    the swing leg's own inertia about its centre of mass, I_c, is missing before and after, so
    the model's kinetic energy changes by I_c (w+^2 - w-^2)/2 on top of the impact loss."""
    from hybridgait.models._generated import kneed_walker as gen

    w, heel = walkers["lumped"], steps["lumped"].impacts[1]
    xm, xp = heel.state_minus, heel.state_plus
    T_model = [w.energy(x) - gen.lumped_unlocked_energy(list(x), w.p)[1] for x in (xm, xp)]
    T_compass = [gen.lumped_heel_energy([x[0], x[1], x[3], x[4]], w.p)[0] for x in (xm, xp)]
    Ic = w.mu1 * w.beta2 ** 2 + w.mu2 * (w.l2 + w.beta3) ** 2 - w.beta ** 2
    swap = (T_model[1] - T_model[0]) - (T_compass[1] - T_compass[0])
    assert swap == pytest.approx(0.5 * Ic * (xp[4] ** 2 - xm[4] ** 2), rel=1e-10)
    assert swap < 0  # measured: the lumped swap destroys energy on the paper's gait
    # Segmented: the same rigid legs before and after the swap; the floating-base kinetic
    # energy just after the impact (old labels, the old stance foot free) equals the pinned
    # unlocked model's after relabelling.
    ws, hs = walkers["segmented"], steps["segmented"].impacts[1]
    zm = hs.state_minus[[0, 1, 3, 4]]
    out = gen.segmented_locked_impact_heel(list(zm[:2]), ws.p)
    Me, J = np.array(out[:16]).reshape(4, 4), np.array(out[16:]).reshape(2, 4)
    dq, _ = plastic_impact(Me, J, np.array([zm[2], zm[3], 0.0, 0.0]))
    T_un = gen.segmented_unlocked_energy(list(hs.state_plus), ws.p)[0]
    assert 0.5 * dq @ Me @ dq == pytest.approx(T_un, rel=1e-13)


def test_relabel_is_an_involution_on_locked_states():
    rng = np.random.default_rng(3)
    for _ in range(10):
        a, b, da, db = rng.normal(size=4)
        x = np.array([a, b, b, da, db, db])
        assert np.array_equal(relabel(relabel(x)), x)


def test_knee_strike_locks_the_knee_with_a_momentum_jump(steps):
    knee = steps["segmented"].impacts[0]
    xm, xp = knee.state_minus, knee.state_plus
    assert xm[5] - xm[4] > 0  # the knee closes
    assert xp[4] == xp[5] and xp[1] == xp[2]  # locked after
    assert xp[3] != xm[3]  # the stance rate jumps too: not just zeroing a rate
    assert knee.impulse[1] > 0 and knee.impulse[2] < 0  # foot pushes, stop pushes the shank back


def test_guards_do_not_fire_at_their_exact_zero_after_impacts(walkers, cycles):
    """Right after heel strike knee strike (th3 - th2) and the swing-foot height are exactly
    zero; the next event must be the knee strike after the knee has flexed."""
    w, c = walkers["segmented"], cycles["segmented"]
    ph = w.hybrid.phases["unlocked"]
    res = integrate_phase(ph.rhs, 0.0, c.state, ph.guards, 40.0, TOL, record=False)
    assert res.guard.name == "knee_strike" and res.t_end > 0.3 * c.step_time
    z = w.knee_strike(res.x_end).state
    lo = w.hybrid.phases["locked"]
    res2 = integrate_phase(lo.rhs, res.t_end, z, lo.guards, 40.0, TOL, record=False)
    assert res2.guard.name == "heel_strike" and res2.t_end - res.t_end > 0.2 * c.step_time


@pytest.mark.parametrize("key", ["segmented", "lumped", "hsu_chen"])
def test_gait_validity_holds_on_the_cycle(steps, key):
    s, traj = steps[key].signals, steps[key]
    locked = traj.phase == 1
    assert np.all(s["knee_torque"][locked] < 0)  # the stop pushes throughout
    assert np.all(s["normal_force"] > 0)
    heel = traj.impacts[1]
    assert heel.impulse[1] > 0
    # No scuffing: above ground between lift-off and heel strike.
    h = s["swing_foot_height"][(traj.t > traj.t[0] + 0.05) & (traj.t < heel.t - 0.05)]
    assert np.all(h > 0)


def test_section_lift_reduce(walkers):
    sec = walkers["segmented"].hybrid.section
    z = np.array([0.3, -0.2, -0.1])
    x = sec.lift(z)
    assert np.array_equal(sec.reduce(x), z)
    assert x[1] == x[2] == -x[0] and x[4] == x[5]


# Starts on the section (th1, dth1, dth2) that end in each failure of the paper's walker.
FAILURES = [
    ([0.3641, -0.5629, -0.0437], "invalid", "swing foot hits the ground in front of the stance foot before knee strike"),
    ([0.4014, -0.2776, -0.0282], "fell", "fell backward"),
    ([0.2389, -0.1775, -0.1161], "invalid", "knee unlocks"),
    ([0.5584, -0.5248, -0.0156], "invalid", "trailing foot does not leave the ground"),
    ([0.2178, 0.0248, -0.1441], "invalid", "stance foot would leave the ground at knee strike"),
    ([0.1997, 0.0243, 0.0714], "invalid", "knee does not stay locked after knee strike"),
    ([0.093, -0.087, -0.2195], "invalid", "knee locks with the swing foot already below the ground in front"),
]


@pytest.mark.parametrize("z, status, reason", FAILURES)
def test_failures_are_statuses(walkers, z, status, reason):
    w = walkers["segmented"]
    traj = hg.simulate(w, w.hybrid.section.lift(np.array(z)), steps=1, record=False)
    assert traj.status == status
    assert traj.message.startswith(reason)
    r = hg.step_map(w, w.hybrid.section.lift(np.array(z)))
    assert not r.success and r.status == status


def test_paper_heel_strike_equals_the_derived_one(walkers):
    w = walkers["lumped"]
    wp = w.with_params(heel_strike="paper")
    rng = np.random.default_rng(5)
    for _ in range(5):
        a = rng.uniform(0.1, 0.4)
        z = np.array([-a, a, rng.uniform(-0.5, -0.1), rng.uniform(-0.6, 0.2)])
        np.testing.assert_allclose(wp.heel_strike_map(z).state, w.heel_strike_map(z).state,
                                   rtol=1e-13, atol=1e-14)


def test_scaled_walker_obeys_table_3(walkers, cycles):
    w, c = walkers["segmented"], cycles["segmented"]
    k = 2.5
    ws = w.scaled(k)
    assert ws.p == w.p and ws.a1 == pytest.approx(k * w.a1)
    # Building from every physical length times k gives the same walker.
    big = hg.KneedWalker.from_physical(**{**PAPER, **{n: k * PAPER[n] for n in
                                                        ("a2", "b2", "a3", "b3")}})
    np.testing.assert_allclose(big.p, w.p, rtol=1e-13)
    assert big.a1 == pytest.approx(k * w.a1, rel=1e-13)
    cs = hg.find_limit_cycle(ws)
    p0, p1 = w.physical(c), ws.physical(cs)
    np.testing.assert_allclose(p1.state[:3], p0.state[:3], atol=STATE_TOL)
    np.testing.assert_allclose(p1.state[3:], p0.state[3:] / math.sqrt(k), atol=STATE_TOL * 10)
    assert p1.step_length == pytest.approx(k * p0.step_length, rel=STATE_TOL)
    assert p1.step_time == pytest.approx(math.sqrt(k) * p0.step_time, rel=STATE_TOL)
    assert p1.speed == pytest.approx(math.sqrt(k) * p0.speed, rel=STATE_TOL)


# -- published examples, pinned -------------------------------------------------------------
# Regression values computed by this library (DOP853, rtol 1e-11, Newton 1e-9); see
# docs/kneed_walker.md for how they compare with the papers.
PINNED = {
    "segmented": ([0.27110638927456937, -0.26705300805431037, -0.11409983764262867],
                  2.870031575680133, 0.9351661488761208,
                  [0.4851182886074794 + 0.5252904201683397j, 0.4851182886074794 - 0.5252904201683397j,
                   0.08009624430167749]),
    "lumped": ([0.26732388120155615, -0.26061271413767684, -0.06764684078302163],
               2.8674390949189563, 0.9224331783025868,
               [0.3685737699236867 + 0.6227449495627988j, 0.3685737699236867 - 0.6227449495627988j,
                0.09515908474753276]),
    "hsu_chen": ([0.23858546025349667, -0.28511697690974, -0.01468464433286055],
                 2.196191157440413, 0.7297157394818681,
                 [0.35257373843740525 + 0.5522114550962709j, 0.35257373843740525 - 0.5522114550962709j,
                  0.1438226740599758]),
}


@pytest.mark.parametrize("key", sorted(PINNED))
def test_pinned_stable_gait_found_without_a_guess(walkers, cycles, key):
    c = cycles[key]
    z, T, L, mult = PINNED[key]
    assert c.success and c.stable, c.message
    assert gait_branch(c) == "long-period"
    np.testing.assert_allclose(c.state[[0, 3, 4]], z, atol=STATE_TOL)
    assert c.step_time == pytest.approx(T, abs=STATE_TOL * 10)
    assert c.step_length == pytest.approx(L, abs=STATE_TOL * 10)
    got = sorted(c.multipliers, key=lambda m: (round(abs(m), 6), m.imag))
    want = sorted(np.array(mult), key=lambda m: (round(abs(m), 6), m.imag))
    np.testing.assert_allclose(got, want, atol=MULT_TOL)


def test_physical_units_of_the_paper_example(walkers, cycles):
    w, c = walkers["segmented"], cycles["segmented"]
    p = w.physical(c)
    assert w.time_scale == pytest.approx(math.sqrt(0.63 / 9.81))
    assert p.step_time == pytest.approx(c.step_time * math.sqrt(0.63 / 9.81))
    assert p.step_length == pytest.approx(c.step_length * 0.63)
    assert p.speed == pytest.approx(p.step_length / p.step_time)


def test_the_other_period_one_gait_is_on_the_short_period_branch(walkers, cycles):
    """Newton from near the unstable gait lands on it; gait_branch tells the two apart."""
    w = walkers["segmented"]
    c = hg.find_limit_cycle(w, w.hybrid.section.lift(np.array([0.2657, -0.2759, -0.1386])))
    assert c.success and not c.stable
    assert gait_branch(c) == "short-period"
    assert c.step_time < cycles["segmented"].step_time
    assert np.max(np.abs(c.multipliers)) > 1.0


def test_physical_trajectory_is_in_si_throughout(walkers, cycles):
    """The SI copy converts time, rates, impacts (impulses in N s, the knee stop's in
    N m s) and signals (N, N m, m), and says so (``time_unit``), so reprs and plots
    label it in seconds; converting twice is refused."""
    w, c = walkers["segmented"], cycles["segmented"]
    traj = hg.simulate(w, c.state, steps=1)
    si = w.physical_trajectory(traj)
    k, force = w.time_scale, w.m1 * w.g
    assert si.unit_of_time == "s" and traj.unit_of_time == "sqrt(a1/g)" and " s," in repr(si)
    np.testing.assert_allclose(si.t, traj.t * k)
    np.testing.assert_allclose(si.x[:, 3:], traj.x[:, 3:] / k)
    knee, heel = si.impacts
    np.testing.assert_allclose(knee.impulse, traj.impacts[0].impulse * force * k * [1, 1, w.a1])
    np.testing.assert_allclose(heel.impulse, traj.impacts[1].impulse * force * k)
    np.testing.assert_allclose(si.signals["normal_force"], traj.signals["normal_force"] * force)
    np.testing.assert_allclose(si.signals["knee_torque"], traj.signals["knee_torque"] * force * w.a1)
    np.testing.assert_allclose(si.signals["swing_foot_height"], traj.signals["swing_foot_height"] * w.a1)
    # The heel-strike impulse is the jump of the walker's momentum: of order m v (N s).
    assert 1.0 < np.linalg.norm(heel.impulse) < 100.0
    with pytest.raises(ValueError, match="already in SI"):
        w.physical_trajectory(si)
