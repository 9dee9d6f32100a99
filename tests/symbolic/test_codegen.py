"""The generator's building blocks: the unrolled L D L' solve and the angle-sum expansion,
and the kneed walker's generated code (expanded) against its unexpanded derivation."""
import numpy as np
import pytest
import sympy as sp

from hybridgait.models._generated import kneed_walker as kw_gen
from hybridgait.symbolic import codegen
from hybridgait.symbolic.builders import kneed_walker as kw_builder

RNG = np.random.default_rng(20261214)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6, 9])
def test_unrolled_ldlt_solves_spd_systems(n):
    lines = codegen._spd_solve_lines(n, "M", "b", "y")
    assert not any("sqrt" in line for line in lines)
    code = compile("\n".join(lines), "<ldlt>", "exec")
    for _ in range(5):
        A = RNG.standard_normal((n, n))
        M = A @ A.T + n * np.eye(n) * RNG.uniform(0.01, 1.0)
        b = RNG.standard_normal(n)
        env = {f"M_{i}_{j}": M[i, j] for i in range(n) for j in range(i + 1)}
        env.update({f"b_{i}": b[i] for i in range(n)})
        exec(code, env)
        y = np.array([env[f"y_{i}"] for i in range(n)])
        np.testing.assert_allclose(M @ y, b, rtol=0, atol=1e-12 * np.linalg.cond(M))


def test_expand_angle_sums_rewrites_only_sums_of_angles():
    a, b, c, g = sp.symbols("a b c gamma", real=True)
    e = codegen.expand_angle_sums
    assert e(sp.sin(a - b)) == sp.sin(a) * sp.cos(b) - sp.sin(b) * sp.cos(a)
    assert e(sp.cos(g - a)) == sp.cos(g) * sp.cos(a) + sp.sin(g) * sp.sin(a)
    for kept in (sp.sin(a), sp.cos(2 * a), sp.sin(a / 2 + b), sp.sin(a + sp.Rational(1, 3))):
        assert e(kept) == kept
    expr = sp.cos(a - b) * sp.sin(a + b - c) + sp.sin(g - c) ** 2
    out = e(expr)
    assert not any(f.args[0].is_Add for f in out.atoms(sp.sin, sp.cos))
    f0, f1 = sp.lambdify((a, b, c, g), expr), sp.lambdify((a, b, c, g), out)
    for v in RNG.uniform(-3, 3, (20, 4)):
        assert f1(*v) == pytest.approx(f0(*v), abs=1e-14)


@pytest.mark.parametrize("stance", ["lumped", "segmented"])
@pytest.mark.parametrize("phase", ["unlocked", "locked"])
def test_kneed_rhs_and_jacobian_equal_the_unexpanded_derivation(stance, phase):
    """The generated kneed walker is emitted with angle sums expanded and an L D L'
    solve; the unexpanded M, h + G of the builder, solved by LAPACK, give the same
    accelerations, and its Jacobian the same finite differences."""
    s = getattr(kw_builder, f"{phase}_system")(stance)
    P = kw_builder.PARAMS
    Mf = sp.lambdify((s.q, P), s.mass_matrix, "numpy")
    hGf = sp.lambdify((s.q, s.dq, P), s.coriolis + s.gravity_vector, "numpy")
    rhs = getattr(kw_gen, f"{stance}_{phase}_rhs")
    jac = getattr(kw_gen, f"{stance}_{phase}_rhs_jacobian")
    p = (1.0, 0.5, 0.1, 1.2, 0.3, 0.45, 0.37, 0.04)  # mu, mu1, mu2, beta, beta1..3, gamma
    n = s.n
    for _ in range(5):
        x = RNG.uniform(-0.8, 0.8, 2 * n)
        want = np.linalg.solve(Mf(x[:n], p), -np.ravel(hGf(x[:n], x[n:], p)))
        np.testing.assert_allclose(rhs(0.0, list(x), p)[n:], want, rtol=1e-12, atol=1e-12)
        A = np.array(jac(0.0, list(x), p)).reshape(2 * n, 2 * n)
        h = 1e-6
        N = np.column_stack([(np.array(rhs(0.0, list(x + h * e), p)) - np.array(rhs(0.0, list(x - h * e), p)))
                             / (2 * h) for e in np.eye(2 * n)])
        np.testing.assert_allclose(A, N, atol=1e-7)
