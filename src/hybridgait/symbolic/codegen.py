"""Emit scalar Python modules from symbolic model descriptions.

The generated code is plain scalar Python (``math`` functions, tuples, indexing),
after common-subexpression elimination.  No matrix is inverted symbolically: where
a function needs ``M^{-1} b`` the generator emits an unrolled square-root-free
Cholesky (``L D L'``) solve of the numeric entries, which is both fast in CPython
and compilable by numba unchanged.  A model may ask for the sines and cosines of
angle sums to be expanded (:func:`expand_angle_sums`, ``ModelSpec.expand_angle_sums``).

Every generated function takes its inputs as sequences (``q``, ``dq``, ``x``, ``f``)
and the parameter tuple ``p`` in the order of ``PARAMETERS``, and returns a flat
tuple (matrices row-major).
"""
from __future__ import annotations

import hashlib
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["Function", "ModelSpec", "render_module", "source_hash", "standard_functions",
           "impact_function", "derivative_function", "expand_angle_sums"]

_MATH_NAMES = ("sin", "cos", "tan", "sqrt", "atan2", "exp", "log", "pi")


class _Printer(PythonCodePrinter):
    """Prints ``sin(x)`` instead of ``math.sin(x)``; the module imports the names."""

    def __init__(self):
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.as_base_exp()
        # Small integer powers as products: faster than ** in CPython and exact.
        if exp.is_Integer and 2 <= exp <= 4:
            # Parenthesized: the product may be printed as a denominator, ``x/(b*b)``.
            b = self.parenthesize(base, 100)
            return "(" + "*".join([b] * int(exp)) + ")"
        if exp.is_Integer and -4 <= exp <= -1:
            b = self.parenthesize(base, 100)
            return "1.0/(" + "*".join([b] * int(-exp)) + ")"
        if exp == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        return super()._print_Pow(expr, rational=rational)

    def _print_Rational(self, expr):
        return f"{float(expr.p)}/{float(expr.q)}"


@dataclass
class Function:
    """One generated function.

    Parameters
    ----------
    name : str
        Function name in the generated module.
    args : list of (str, list of sympy.Symbol or None)
        Positional arguments; each is a sequence whose items bind the symbols
        (``None`` for an argument kept only for the signature, such as ``t``).
    outputs : list of sympy.Expr
        Flat outputs returned as a tuple.
    solve : tuple (M, b) or None
        When given, the solution ``y`` of ``M y = b`` (``M`` symmetric positive
        definite, a sympy Matrix; ``b`` a list) is appended to the outputs, computed
        by an unrolled square-root-free Cholesky factorization (``L D L'``) of
        the numeric entries.
    doc : str
        Docstring of the generated function (shapes, units, equation).
    """

    name: str
    args: list
    outputs: list
    doc: str
    solve: tuple | None = None
    #: For special functions (the dynamics Jacobian): the system it is derived from.
    jacobian_of: object = None


@dataclass
class ModelSpec:
    """Everything one generated module contains."""

    name: str
    doc: str
    parameters: list
    constants: dict = field(default_factory=dict)  # name -> python literal
    functions: list = field(default_factory=list)
    sources: list = field(default_factory=list)  # files whose content the hash covers
    #: Expand sin/cos of angle sums in every function (:func:`expand_angle_sums`): pays
    #: off when several angles appear in pairwise differences (the kneed walker).
    expand_angle_sums: bool = False


def _factor_lines(n, mname):
    """Unrolled square-root-free Cholesky factorization ``M = L D L'`` of the symmetric
    positive definite ``{mname}_{i}_{j}`` (lower part): ``L`` unit lower triangular
    (``_L{i}_{j}``), ``D`` diagonal, kept as reciprocals ``_inv{j} = 1 / D_j``.

    No square roots: every pivot costs one division, and ``_E{i}_{j} = L_ij D_j`` is
    kept so that no product is formed twice.  For a positive definite matrix it is as
    stable as the classical factor ``L D^(1/2)``.
    """
    L = lambda i, j: f"_L{i}_{j}"  # noqa: E731
    E = lambda i, j: f"_E{i}_{j}"  # noqa: E731
    lines = []
    for j in range(n):
        s = " - ".join([f"{mname}_{j}_{j}"] + [f"{L(j, k)}*{E(j, k)}" for k in range(j)])
        lines.append(f"_inv{j} = 1.0/({s})")
        for i in range(j + 1, n):
            s = " - ".join([f"{mname}_{i}_{j}"] + [f"{L(i, k)}*{E(j, k)}" for k in range(j)])
            lines.append(f"{E(i, j)} = {s}")
            lines.append(f"{L(i, j)} = {E(i, j)}*_inv{j}")
    return lines


def _substitution_lines(n, b, y, tag=""):
    """Forward and back substitution with the factor of :func:`_factor_lines`:
    ``L z = b``, then ``L' y = D^-1 z``.

    ``b`` and ``y`` are lists of n variable names (right-hand side, solution).
    """
    L = lambda i, j: f"_L{i}_{j}"  # noqa: E731
    z = [f"_z{tag}{i}" for i in range(n)]
    lines = []
    for i in range(n):
        s = " - ".join([b[i]] + [f"{L(i, k)}*{z[k]}" for k in range(i)])
        lines.append(f"{z[i]} = {s}")
    for i in reversed(range(n)):
        s = " - ".join([f"{z[i]}*_inv{i}"] + [f"{L(k, i)}*{y[k]}" for k in range(i + 1, n)])
        lines.append(f"{y[i]} = {s}")
    return lines


def _spd_solve_lines(n, mname, bname, yname):
    """Unrolled solve of ``M y = b`` (``M`` symmetric positive definite, given as
    ``{mname}_{i}_{j}``) by the factor of :func:`_factor_lines`."""
    return _factor_lines(n, mname) + _substitution_lines(
        n, [f"{bname}_{i}" for i in range(n)], [f"{yname}_{i}" for i in range(n)])


def _is_angle_sum(e):
    """``sin``/``cos`` of a sum or difference of symbols (``th1 - th2``, ``gamma - th1``)."""
    if not isinstance(e, (sp.sin, sp.cos)) or not e.args[0].is_Add:
        return False
    return all(t.is_Symbol and c in (1, -1) for t, c in e.args[0].as_coefficients_dict().items())


def expand_angle_sums(expr):
    """Rewrite ``sin``/``cos`` of sums of angles by the angle-addition formulas, in the
    ``sin`` and ``cos`` of the angles themselves.

    With ``k`` angles in pairwise differences a function needs ``k`` sine-cosine
    pairs instead of one call per difference; compiled, each pair is a single
    ``sincos``.  The rounding differs from the direct form by a few units in the
    last place of the O(1) terms.
    """
    return sp.sympify(expr).replace(_is_angle_sum, sp.expand_trig)


def _depends_on(replacements, seeds):
    """Names of CSE replacement symbols that depend (transitively) on ``seeds``."""
    dep = set(seeds)
    for sym, e in replacements:
        if e.free_symbols & dep:
            dep.add(sym)
    return dep


def _emit_function(fn: Function, printer: _Printer, expand=False) -> str:
    sig = ", ".join(a for a, _ in fn.args)
    body = []
    for arg, syms in fn.args:
        if not syms:
            continue
        for i, s in enumerate(syms):
            body.append(f"{printer._print(s)} = {arg}[{i}]")
    exprs = [sp.sympify(e) for e in fn.outputs]
    n_solve = 0
    if fn.solve is not None:
        M, b = fn.solve
        n_solve = M.shape[0]
        exprs += [sp.sympify(M[i, j]) for i in range(n_solve) for j in range(i + 1)]
        exprs += [sp.sympify(e) for e in b]
    if expand:
        exprs = [expand_angle_sums(e) for e in exprs]
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_c"), optimizations="basic")
    for sym, e in replacements:
        body.append(f"{printer._print(sym)} = {printer.doprint(e)}")
    outs = [printer.doprint(e) for e in reduced[: len(fn.outputs)]]
    if fn.solve is not None:
        rest = reduced[len(fn.outputs):]
        k = 0
        for i in range(n_solve):
            for j in range(i + 1):
                body.append(f"_M_{i}_{j} = {printer.doprint(rest[k])}")
                k += 1
        for i in range(n_solve):
            body.append(f"_b_{i} = {printer.doprint(rest[k])}")
            k += 1
        body += _spd_solve_lines(n_solve, "_M", "_b", "_y")
        outs += [f"_y_{i}" for i in range(n_solve)]
    body.append("return (" + ", ".join(outs) + ("," if len(outs) == 1 else "") + ")")
    doc = textwrap.indent('"""' + fn.doc.strip() + '\n"""', "    ")
    return f"def {fn.name}({sig}):\n{doc}\n" + textwrap.indent("\n".join(body), "    ") + "\n"


def _emit_rhs_jacobian(name, system, printer: _Printer, doc: str, expand=False) -> str:
    """Emit ``name(t, x, p)``: the Jacobian ``A = df/dx`` of the passive dynamics.

    With ``F(q, dq, a) = M(q) a + h(q, dq) + G(q)`` and ``F = 0`` along solutions,
    ``d ddq/dq = -M^{-1} dF/dq`` and ``d ddq/d dq = -M^{-1} dF/d dq`` evaluated at
    ``a = ddq``.  The accelerations and all ``2n`` columns are solved with one
    numeric ``L D L'`` factor; nothing is inverted symbolically.
    """
    q, dq, p = system.q, system.dq, system.parameters
    n = system.n
    M, h, G = system.mass_matrix, system.coriolis, system.gravity_vector
    a = [sp.Symbol(f"_acc_{i}") for i in range(n)]
    bias = [h[i] + G[i] for i in range(n)]
    F = [sum(M[i, j] * a[j] for j in range(n)) + bias[i] for i in range(n)]
    dF = [[sp.diff(F[i], v) for v in q + dq] for i in range(n)]  # n x 2n
    body = []
    for arg, syms in (("x", q + dq), ("p", p)):
        for i, sym in enumerate(syms):
            body.append(f"{printer._print(sym)} = {arg}[{i}]")
    stage1 = [sp.sympify(M[i, j]) for i in range(n) for j in range(i + 1)] + [sp.sympify(-b) for b in bias]
    stage2 = [sp.sympify(dF[i][k]) for k in range(2 * n) for i in range(n)]
    if expand:
        stage1 = [expand_angle_sums(e) for e in stage1]
        stage2 = [expand_angle_sums(e) for e in stage2]
    repl, reduced = sp.cse(stage1 + stage2, symbols=sp.numbered_symbols("_c"), optimizations="basic")
    late = _depends_on(repl, a)
    for sym, e in repl:
        if sym not in late:
            body.append(f"{printer._print(sym)} = {printer.doprint(e)}")
    k = 0
    for i in range(n):
        for j in range(i + 1):
            body.append(f"_M_{i}_{j} = {printer.doprint(reduced[k])}")
            k += 1
    for i in range(n):
        body.append(f"_b_{i} = {printer.doprint(reduced[k])}")
        k += 1
    body += _spd_solve_lines(n, "_M", "_b", "_acc")
    for sym, e in repl:
        if sym in late:
            body.append(f"{printer._print(sym)} = {printer.doprint(e)}")
    cols = []
    for c in range(2 * n):
        rhs_names = []
        for i in range(n):
            body.append(f"_r{c}_{i} = -({printer.doprint(reduced[k])})")
            rhs_names.append(f"_r{c}_{i}")
            k += 1
        out = [f"_d{c}_{i}" for i in range(n)]
        body += _substitution_lines(n, rhs_names, out, tag=f"{c}_")
        cols.append(out)
    rows = []
    for i in range(n):  # d(dq_i)/dx = unit row
        rows.append(["1.0" if c == n + i else "0.0" for c in range(2 * n)])
    for i in range(n):
        rows.append([cols[c][i] for c in range(2 * n)])
    body.append("return (" + ", ".join(v for r in rows for v in r) + ")")
    docstr = textwrap.indent('"""' + doc.strip() + '\n"""', "    ")
    return f"def {name}(t, x, p):\n{docstr}\n" + textwrap.indent("\n".join(body), "    ") + "\n"


def source_hash(paths) -> str:
    """SHA-256 over the generator sources that determine a generated module."""
    h = hashlib.sha256()
    for p in sorted(str(p) for p in paths):
        h.update(Path(p).name.encode())
        h.update(Path(p).read_bytes())
    return h.hexdigest()


def render_module(spec: ModelSpec) -> str:
    """Render the complete text of a generated module."""
    printer = _Printer()
    header = (
        f"# DO NOT EDIT: generated by `python -m hybridgait.symbolic.generate` (model {spec.name!r}).\n"
        f"# Source hash: {source_hash(spec.sources)}\n"
        f"# sympy {sp.__version__}\n"
    )
    parts = [header, f'"""{spec.doc.strip()}\n"""\n',
             "from math import " + ", ".join(_MATH_NAMES) + "  # noqa: F401\n",
             f"SOURCE_HASH = {source_hash(spec.sources)!r}",
             "PARAMETERS = (" + "".join(f"{str(s)!r}, " for s in spec.parameters) + ")"]
    for k, v in spec.constants.items():
        parts.append(f"{k} = {v!r}")
    parts.append("")
    for fn in spec.functions:
        if fn.jacobian_of is not None:
            parts.append("\n" + _emit_rhs_jacobian(fn.name, fn.jacobian_of, printer, fn.doc,
                                                    spec.expand_angle_sums))
        else:
            parts.append("\n" + _emit_function(fn, printer, spec.expand_angle_sums))
    return "\n".join(parts).rstrip() + "\n"


# -- standard function sets ---------------------------------------------------------

def standard_functions(system, prefix="", forced=True):
    """The functions every phase of a model needs, named ``{prefix}{name}``.

    ``rhs(t, x, p)`` (passive first-order dynamics), ``forward_dynamics(x, f, p)``
    (``ddq = M^{-1} (f - h - G)`` for generalized forces ``f``), ``mass_matrix``,
    ``bias`` (``h + G``), ``energy`` and the positions of the named points.
    """
    q, dq, p = system.q, system.dq, system.parameters
    n = system.n
    M, h, G = system.mass_matrix, system.coriolis, system.gravity_vector
    x_syms = q + dq
    bias = [h[i] + G[i] for i in range(n)]
    state_doc = ", ".join(map(str, q + dq))
    fns = [
        Function(f"{prefix}rhs", [("t", None), ("x", x_syms), ("p", p)], list(dq),
                 f"Passive dynamics ``dx/dt`` of {system.name}; x = ({state_doc}).\n\n"
                 "Solves M(q) ddq = -(h(q, dq) + G(q)) by an unrolled L D L' factorization.",
                 solve=(M, [-b for b in bias])),
        Function(f"{prefix}mass_matrix", [("q", q), ("p", p)],
                 [M[i, j] for i in range(n) for j in range(n)],
                 f"Mass matrix M(q) of {system.name}, {n} x {n}, row-major."),
        Function(f"{prefix}bias", [("q", q), ("dq", dq), ("p", p)], bias,
                 f"h(q, dq) + G(q) of {system.name}: Coriolis, centrifugal and gravity terms."),
        Function(f"{prefix}gravity", [("q", q), ("p", p)], list(G),
                 f"G(q) = dV/dq of {system.name}."),
        Function(f"{prefix}energy", [("x", x_syms), ("p", p)],
                 [system.kinetic_energy, system.potential_energy],
                 f"(kinetic, potential) energy of {system.name}; V = 0 on the slope through the stance foot."),
        Function(f"{prefix}points", [("q", q), ("p", p)],
                 [c for name in system.points for c in system.points[name]],
                 f"Positions (x0, y0, x1, y1, ...) of the points {tuple(system.points)}."),
    ]
    fns.append(Function(
        f"{prefix}rhs_jacobian", [("t", None), ("x", x_syms), ("p", p)], [],
        f"Jacobian df/dx of {prefix}rhs, {2 * n} x {2 * n} row-major (variational equations).",
        jacobian_of=system))
    if forced:
        f_syms = [sp.Symbol(f"f{i}", real=True) for i in range(n)]
        fns.append(Function(
            f"{prefix}forward_dynamics", [("x", x_syms), ("f", f_syms), ("p", p)], [],
            f"ddq = M^{{-1}} (f - h - G) of {system.name} for generalized forces f.",
            solve=(M, [f_syms[i] - bias[i] for i in range(n)])))
    return fns


def impact_function(system, name, contact, extra_constraints=(), doc=""):
    """The matrices of a plastic impact at ``contact`` on the floating-base system.

    Returns a function ``name(q, p) -> (Me, J)`` with ``Me`` the extended mass
    matrix ``(n+2) x (n+2)`` over ``(q, xb, yb)`` and ``J`` the constraint Jacobian
    ``(2 + k) x (n + 2)``: the contact point's Jacobian stacked with the gradients of
    the ``k`` extra holonomic constraints (for example a locked knee,
    ``theta3 - theta2``).  The impact itself, ``Me (dq+ - dq-) = J' Lambda`` with
    ``J dq+ = 0``, is solved numerically (:func:`hybridgait.hybrid.impacts.plastic_impact`).
    """
    q, p = system.q, system.parameters
    Me = system.extended_mass_matrix
    J = system.extended_point_jacobian(contact)
    qe = sp.Matrix(q + system.base)
    for c in extra_constraints:
        J = J.col_join(sp.Matrix([[sp.diff(c, v) for v in qe]]))
    ne = system.n + 2
    outs = [Me[i, j] for i in range(ne) for j in range(ne)] + list(J)
    return Function(name, [("q", q), ("p", p)], outs,
                    doc or f"(Me, J) of the impact at {contact!r}, flattened: Me is "
                           f"{ne} x {ne}, then J is {J.shape[0]} x {ne}.")


def derivative_function(base, name, wrt, doc=""):
    """The derivatives of every output of ``base`` with respect to the symbols ``wrt``.

    ``name(args of base) -> flat tuple`` with ``d out_i / d wrt_k`` at index
    ``i * len(wrt) + k`` (outputs row-major, one block of ``len(wrt)`` per output).
    Used for the impact-map Jacobians of the saltation matrix: with ``base`` an
    :func:`impact_function`, the derivatives of the ``Me`` and ``J`` entries give
    ``d dq+/dq-`` by differentiating the impact's KKT system numerically
    (:func:`hybridgait.hybrid.impacts.plastic_impact_jacobian`); nothing is inverted
    symbolically.
    """
    if base.solve is not None or base.jacobian_of is not None:
        raise ValueError(f"derivative_function needs a function with explicit outputs, got {base.name!r}")
    wrt = list(wrt)
    outs = [sp.diff(sp.sympify(e), v) for e in base.outputs for v in wrt]
    return Function(name, list(base.args), outs,
                    doc or f"Derivatives of the {len(base.outputs)} outputs of {base.name} with respect to "
                           f"({', '.join(map(str, wrt))}): entry i * {len(wrt)} + k is d out_i / d "
                           f"{wrt[0]}..{wrt[-1]}[k].")
