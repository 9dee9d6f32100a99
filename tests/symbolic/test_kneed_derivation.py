"""The kneed walker's generated module against a fresh derivation, the matrices printed in
Roa, Villegas & Garzon-Alvarado (2007, Anexo), and momentum balances through its impacts."""
import numpy as np
import pytest
import sympy as sp

import hybridgait as hg
from hybridgait.models import _kneed_paper as paper
from hybridgait.models._generated import kneed_walker as gen
from hybridgait.symbolic.builders import kneed_walker as kb

RNG = np.random.default_rng(20071)
PAPER = dict(mc=10.0, m2=3.5, m3=1.5, a2=0.15, b2=0.35, a3=0.35, b3=0.25, gamma=0.05)


def _params():
    """The paper's example and a random walker satisfying eq. (5)."""
    yield hg.KneedWalker.from_physical(**PAPER).p
    m2, m3 = RNG.uniform(0.5, 3.0, 2)
    a2, b2, a3, b3 = RNG.uniform(0.1, 0.5, 4)
    yield hg.KneedWalker.from_physical(mc=RNG.uniform(0.5, 10), m2=m2, m3=m3, a2=a2, b2=b2,
                                       a3=a3, b3=b3, gamma=RNG.uniform(-0.1, 0.1)).p


PARAMS = list(_params())


def _fresh(system):
    """Unsimplified fresh derivation (independent of the generator's trigsimp)."""
    system.simplify = False
    args = system.q + system.dq + system.parameters
    return (sp.lambdify(args, system.mass_matrix, "numpy"),
            sp.lambdify(args, system.coriolis + system.gravity_vector, "numpy"),
            sp.lambdify(args, [system.kinetic_energy, system.potential_energy], "numpy"))


@pytest.mark.parametrize("variant", kb.VARIANTS)
@pytest.mark.parametrize("phase", ["unlocked", "locked"])
def test_generated_equals_fresh_derivation(variant, phase):
    system = (kb.unlocked_system if phase == "unlocked" else kb.locked_system)(variant)
    M, bias, E = _fresh(system)
    n = system.n
    pre = f"{variant}_{phase}_"
    for p in PARAMS:
        for _ in range(3):
            x = RNG.uniform(-1, 1, 2 * n)
            args = list(x) + list(p)
            np.testing.assert_allclose(np.array(getattr(gen, pre + "mass_matrix")(x[:n], p)).reshape(n, n),
                                       np.array(M(*args), float), rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(getattr(gen, pre + "bias")(x[:n], x[n:], p),
                                       np.array(bias(*args), float).ravel(), rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(getattr(gen, pre + "energy")(x, p),
                                       np.array(E(*args), float), rtol=1e-12, atol=1e-13)
            # rhs solves M ddq = -(h + G)
            f = np.array(getattr(gen, pre + "rhs")(0.0, x, p))
            np.testing.assert_allclose(np.array(M(*args), float) @ f[n:],
                                       -np.array(bias(*args), float).ravel(), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("variant", kb.VARIANTS)
def test_locked_phase_is_the_unlocked_one_on_the_constraint(variant):
    """Energy agrees on th3 = th2, and the knee torque closes the unlocked equations."""
    w = hg.KneedWalker(stance_leg=variant)
    for _ in range(5):
        z = RNG.uniform(-0.6, 0.6, 4)
        x = np.array([z[0], z[1], z[1], z[2], z[3], z[3]])
        assert gen.__dict__[f"{variant}_locked_energy"](list(z), w.p) == pytest.approx(
            gen.__dict__[f"{variant}_unlocked_energy"](list(x), w.p), rel=1e-13)
        acc = np.array(gen.__dict__[f"{variant}_locked_rhs"](0, list(z), w.p)[2:])
        M = np.array(gen.__dict__[f"{variant}_unlocked_mass_matrix"](list(x[:3]), w.p)).reshape(3, 3)
        b = np.array(gen.__dict__[f"{variant}_unlocked_bias"](list(x[:3]), list(x[3:]), w.p))
        tau = w.knee_torque(z)
        # M ddq + h + G = J' tau with J = (0, -1, 1)
        np.testing.assert_allclose(M @ np.array([acc[0], acc[1], acc[1]]) + b,
                                   [0.0, -tau, tau], atol=1e-12)


# -- the paper's printed matrices --------------------------------------------------------------
def _lib(th):
    """Paper angles are the negatives of the library's."""
    return [-t for t in th]


@pytest.mark.parametrize("p", PARAMS)
def test_printed_D_agrees_except_the_two_typos(p):
    for _ in range(5):
        th = RNG.uniform(-0.8, 0.8, 3)
        D = np.array(gen.lumped_unlocked_mass_matrix(_lib(th), p)).reshape(3, 3)
        np.testing.assert_allclose(paper.paper_D(th, p), D, rtol=1e-13, atol=1e-14)
        printed = paper.paper_D(th, p, as_printed=True)
        diff = ~np.isclose(printed, D, rtol=1e-12, atol=1e-14)
        # D12/D21 (the cosine inside the bracket) and D22 (mu2 (1+beta)^2 for mu2 l2^2).
        assert set(zip(*np.nonzero(diff))) == {(0, 1), (1, 0), (1, 1)}


@pytest.mark.parametrize("p", PARAMS)
def test_printed_H_and_G_agree_except_the_H21_sign(p):
    for _ in range(5):
        th, dth = RNG.uniform(-0.8, 0.8, 3), RNG.uniform(-2, 2, 3)
        h_lib = np.array(gen.lumped_unlocked_bias(_lib(th), _lib(dth), p)) - np.array(
            gen.lumped_unlocked_gravity(_lib(th), p))
        # h is odd under the sign flip of angles and rates.
        np.testing.assert_allclose(paper.paper_H(th, dth, p) @ dth, -h_lib, rtol=1e-12, atol=1e-13)
        printed = paper.paper_H(th, dth, p, as_printed=True) @ dth
        assert not np.isclose(printed[1], -h_lib[1], rtol=1e-6)
        np.testing.assert_allclose(printed[[0, 2]], -h_lib[[0, 2]], rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(paper.paper_G(th, p), -np.array(gen.lumped_unlocked_gravity(_lib(th), p)),
                                   rtol=1e-13, atol=1e-14)


def _Ddot(th, dth, p, eps=1e-6):
    return (paper.paper_D(th + eps * dth, p) - paper.paper_D(th - eps * dth, p)) / (2 * eps)


def test_skew_symmetry_and_power_show_the_H21_typo():
    """dD/dt - 2H is skew-symmetric for the corrected H and not for the printed one, and the
    printed H does work on the walker: dE/dt = dth' (dD/dt/2 - H) dth != 0."""
    p = PARAMS[0]
    th, dth = np.array([0.2, -0.4, -0.7]), np.array([-1.0, 1.5, 3.0])
    S = _Ddot(th, dth, p) - 2 * paper.paper_H(th, dth, p)
    np.testing.assert_allclose(S, -S.T, atol=1e-8)
    Sp = _Ddot(th, dth, p) - 2 * paper.paper_H(th, dth, p, as_printed=True)
    assert np.max(np.abs(Sp + Sp.T)) > 0.1
    assert abs(dth @ (0.5 * _Ddot(th, dth, p) - paper.paper_H(th, dth, p)) @ dth) < 1e-8
    assert abs(dth @ (0.5 * _Ddot(th, dth, p) - paper.paper_H(th, dth, p, as_printed=True)) @ dth) > 0.1


@pytest.mark.parametrize("p", PARAMS)
def test_printed_Q_matrices_equal_the_derived_lumped_heel_strike(p):
    for _ in range(5):
        alpha = RNG.uniform(0.05, 0.5)
        Q = np.array(gen.lumped_heel_Q([-alpha, alpha], p))
        Qp, Qm = paper.paper_Q(alpha, p)
        np.testing.assert_allclose(Q[:4].reshape(2, 2), Qp, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(Q[4:].reshape(2, 2), Qm, rtol=1e-13, atol=1e-14)


# -- momentum through the impacts ----------------------------------------------------------------
def _momentum(system, about, masses=None):
    """Lambdified angular momentum about a named point (rates as arguments, base pinned)."""
    H = system.angular_momentum(about, masses=masses)
    return sp.lambdify(system.q + system.dq + system.parameters, H, "numpy")


@pytest.mark.parametrize("variant", kb.VARIANTS)
def test_knee_strike_conserves_momentum_about_foot_and_hip(variant):
    """The knee impulse is internal to the swing leg; the stance foot's impulse acts at the
    foot, the hip's on the swing leg at the hip: the whole walker about the stance foot and
    the swing leg (thigh + shank) about the hip keep their angular momentum."""
    s = kb.unlocked_system(variant)
    whole = _momentum(s, "stance_foot")
    swing = _momentum(s, "hip", ["swing_thigh", "swing_shank"])
    w = hg.KneedWalker(stance_leg=variant)
    for _ in range(5):
        x = np.concatenate([[RNG.uniform(-0.2, 0.2)], [RNG.uniform(0.1, 0.3)] * 2,
                            RNG.uniform(-1, 1, 2), [RNG.uniform(1, 3)]])
        z = w.knee_strike(x).state
        xp = [z[0], z[1], z[1], z[2], z[3], z[3]]
        for H in (whole, swing):
            assert H(*xp, *w.p) == pytest.approx(H(*x, *w.p), rel=1e-12, abs=1e-13)


@pytest.mark.parametrize("variant", kb.VARIANTS)
def test_heel_strike_conserves_momentum_about_contact_and_hip(variant):
    """Whole walker about the new stance foot, trailing leg about the hip.

    Before the impact (old labels, old stance foot at the origin) the momenta are taken about
    the swing foot and, for the trailing leg, about the hip; after it (new labels, new stance
    foot at the origin) about the stance foot and the hip.  The frames differ by a
    translation, which leaves a moment about the same physical point unchanged.  The
    segmented model conserves its own momenta; the lumped heel strike conserves those of
    the compass gait with both legs lumped (its defining assumption).
    """
    w = hg.KneedWalker(stance_leg=variant)
    if variant == "segmented":
        s = kb.locked_system(variant)
        trail_pre, trail_post = ["stance_thigh", "stance_shank"], ["swing_thigh", "swing_shank"]
    else:
        s = kb.lumped_compass_system()
        trail_pre, trail_post = ["stance_leg"], ["swing_leg"]
    pairs = [(_momentum(s, "swing_foot"), _momentum(s, "stance_foot")),
             (_momentum(s, "hip", trail_pre), _momentum(s, "hip", trail_post))]
    for _ in range(5):
        a = RNG.uniform(0.1, 0.4)
        z = np.array([-a, a, RNG.uniform(-0.5, -0.1), RNG.uniform(-0.6, 0.2)])
        x = w.heel_strike_map(z).state
        zp = [x[0], x[1], x[3], x[4]]
        for pre, post in pairs:
            assert post(*zp, *w.p) == pytest.approx(pre(*z, *w.p), rel=1e-12, abs=1e-13)
