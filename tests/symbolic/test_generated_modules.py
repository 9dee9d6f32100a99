"""The checked-in generated modules match their sources and a fresh derivation."""
import importlib
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from hybridgait.symbolic import generate
from hybridgait.symbolic.builders import asymmetric_compass_gait as acg_builder
from hybridgait.symbolic.builders import compass_gait as cg_builder
from hybridgait.symbolic.builders import rimless_wheel as rw_builder

RNG = np.random.default_rng(20261212)


def _module(name):
    return importlib.import_module(f"hybridgait.models._generated.{name}")


@pytest.mark.parametrize("name", generate.BUILDERS)
def test_source_hash_matches(name):
    """A module whose generator sources changed must be regenerated."""
    assert _module(name).SOURCE_HASH == generate.expected_hash(name), (
        f"stale generated module {name}: run `python -m hybridgait.symbolic.generate {name}`")


#: Models small enough (about 2 s each) to regenerate in the default suite; the others
#: regenerate in the slow suite.
_QUICK = ("rimless_wheel", "simplest_walker")


@pytest.mark.parametrize("name", [pytest.param(n, marks=[] if n in _QUICK else [pytest.mark.slow])
                                  for n in generate.BUILDERS])
def test_regenerates_byte_for_byte(name):
    path = generate.OUTPUT_DIR / f"{name}.py"
    assert path.read_text() == generate.render(name)


def test_import_does_not_import_sympy_or_matplotlib():
    code = ("import sys, hybridgait; "
            "print('sympy' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def _fresh(system, params):
    """Lambdified fresh derivation of M, h + G and the energy."""
    args = system.q + system.dq + system.parameters
    M = sp.lambdify(args, system.mass_matrix, "numpy")
    bias = sp.lambdify(args, system.coriolis + system.gravity_vector, "numpy")
    E = sp.lambdify(args, [system.kinetic_energy, system.potential_energy], "numpy")
    return M, bias, E


@pytest.mark.parametrize("builder, name, params", [
    (cg_builder, "compass_gait", (10.0, 5.0, 0.5, 0.5, 9.81, 0.05)),
    (cg_builder, "compass_gait", (3.0, 1.5, 0.3, 0.7, 9.0, -0.1)),
    (rw_builder, "rimless_wheel", (2.0, 0.3, 1.2, 9.81, 0.08, 0.4)),
    (acg_builder, "asymmetric_compass_gait", (10.0, 5.0, 0.4, 7.0, 0.65, 1.1, 9.81, 0.05)),
])
def test_generated_equals_fresh_derivation(builder, name, params):
    system = builder.system()
    gen = _module(name)
    M, bias, E = _fresh(system, params)
    n = system.n
    for _ in range(5):
        q = RNG.uniform(-1, 1, n)
        dq = RNG.uniform(-2, 2, n)
        a = list(q) + list(dq) + list(params)
        np.testing.assert_allclose(np.array(gen.mass_matrix(q, params)).reshape(n, n), M(*a),
                                   rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(gen.bias(q, dq, params), np.ravel(bias(*a)), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gen.energy(list(q) + list(dq), params), E(*a), rtol=1e-12,
                                   atol=1e-12)
        # rhs solves M ddq = -(h + G) with the unrolled Cholesky factor.
        ddq = np.linalg.solve(M(*a), -np.ravel(bias(*a)))
        np.testing.assert_allclose(gen.rhs(0.0, list(q) + list(dq), params)[n:], ddq, rtol=1e-11,
                                   atol=1e-11)


@pytest.mark.parametrize("name, params, n", [
    ("compass_gait", (10.0, 5.0, 0.5, 0.5, 9.81, 0.05), 2),
    ("simplest_walker", (0.009,), 2),
    ("rimless_wheel", (1.0, 0.2, 1.0, 9.81, 0.08, 0.4), 1),
    ("asymmetric_compass_gait", (10.0, 5.0, 0.4, 7.0, 0.65, 1.1, 9.81, 0.05), 2),
])
def test_rhs_jacobian_matches_finite_differences(name, params, n):
    gen = _module(name)
    x = RNG.uniform(-0.5, 0.5, 2 * n)
    A = np.array(gen.rhs_jacobian(0.0, x, params)).reshape(2 * n, 2 * n)
    h = 1e-6
    N = np.empty_like(A)
    for j in range(2 * n):
        e = np.zeros(2 * n)
        e[j] = h
        N[:, j] = (np.array(gen.rhs(0.0, x + e, params)) - np.array(gen.rhs(0.0, x - e, params))) / (2 * h)
    np.testing.assert_allclose(A, N, atol=1e-8)


def test_mass_matrix_symmetric_positive_definite_and_skew_property():
    """dM/dt - 2C is skew-symmetric (Christoffel form of the Coriolis matrix)."""
    s = cg_builder.system()
    M, C = s.mass_matrix, s.coriolis_matrix
    Mdot = sp.zeros(2, 2)
    for k, qk in enumerate(s.q):
        Mdot += M.diff(qk) * s.dq[k]
    S = (Mdot - 2 * C).applyfunc(sp.simplify)
    assert (S + S.T).applyfunc(sp.simplify) == sp.zeros(2, 2)
    assert M == M.T
    gen = _module("compass_gait")
    for _ in range(20):
        q = RNG.uniform(-np.pi, np.pi, 2)
        Mn = np.array(gen.mass_matrix(q, (10.0, 5.0, 0.5, 0.5, 9.81, 0.05))).reshape(2, 2)
        assert np.all(np.linalg.eigvalsh(Mn) > 0)


def test_simplest_walker_limit_matches_garcia_equations():
    """The eps -> 0 limit reproduces Garcia et al. (1998), eq. (2)-(5), in our angles.

    Garcia: theta'' = sin(theta - gamma),
            phi'' = sin(phi) (theta'^2 - cos(theta - gamma)) + sin(theta - gamma),
    heel strike theta+ = -theta-, theta'+ = cos(2 theta) theta'-,
    phi'+ = cos(2 theta) (1 - cos(2 theta)) theta'-, with phi = th_st - th_sw.
    """
    gen = _module("simplest_walker")
    gamma = 0.013
    for _ in range(10):
        th, phi, dth, dphi = RNG.uniform(-0.5, 0.5, 4)
        x = [th, th - phi, dth, dth - dphi]
        f = gen.rhs(0.0, x, (gamma,))
        ddth = np.sin(th - gamma)
        ddphi = np.sin(phi) * (dth ** 2 - np.cos(th - gamma)) + np.sin(th - gamma)
        np.testing.assert_allclose([f[2], f[2] - f[3]], [ddth, ddphi], rtol=1e-13, atol=1e-14)
    th = -0.2  # pre-impact stance angle, th_sw = -th
    A = gen.momentum_impact([th, -th], (gamma,))
    c = np.cos(2 * th)
    np.testing.assert_allclose(A[0], c, rtol=1e-14)
    np.testing.assert_allclose(A[0] - A[2], c * (1 - c), rtol=1e-13)


def test_momentum_balance_and_floating_base_impacts_agree():
    """Two derivations of the compass-gait heel strike give the same rates."""
    gen = _module("compass_gait")
    from hybridgait.hybrid.impacts import plastic_impact

    p = (10.0, 5.0, 0.5, 0.5, 9.81, 0.05)
    for _ in range(5):
        q = [-0.25 + RNG.uniform(-0.05, 0.05), 0.0]
        q[1] = -q[0]
        dq = RNG.uniform(-2, 1, 2)
        out = gen.impact_heel(q, p)
        dq_plus, _ = plastic_impact(np.array(out[:16]).reshape(4, 4), np.array(out[16:]).reshape(2, 4),
                                    np.array([dq[0], dq[1], 0, 0]))
        A = np.array(gen.momentum_impact(q, p)).reshape(2, 2)
        np.testing.assert_allclose(A @ dq, [dq_plus[1], dq_plus[0]], rtol=1e-11, atol=1e-12)
