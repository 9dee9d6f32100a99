"""Compiled helpers shared by the kernel descriptions (a fragment, see ``_compose``)."""
import math  # noqa: F401

import numpy as np
from numba import njit
from numba.extending import overload

#: Compiled kernel functions.  The runtime (``_nrt``, allocation and reference counts)
#: is requested explicitly: the engine's hot loops run without it (see ``_dop853``), and
#: a function first compiled from one of them would otherwise inherit that and could
#: not allocate.
_jit = njit(cache=True, _nrt=True)


#: Small functions on the hot path (right-hand sides, guards, the interpolant) are
#: inlined into their callers: a compiled call costs about as much as a compass-gait
#: right-hand side itself.
_inline = njit(cache=True, inline="always")


def copy_tuple(values, out):
    """Copy a (possibly heterogeneous: ints and floats) generated tuple into ``out``."""
    for i, v in enumerate(values):
        out[i] = v


@overload(copy_tuple, inline="always")
def _copy_tuple_unrolled(values, out):
    # One statement per element: heterogeneous tuples only allow constant indices, and
    # straight-line code inlines (literal_unroll would not).
    n = len(values)
    src = "def impl(values, out):\n" + "".join(f"    out[{i}] = values[{i}]\n" for i in range(n))
    scope = {}
    exec(src, scope)
    return scope["impl"]


@_jit
def solve_in_place(A, b, n):
    """Solve ``A x = b`` (``n x n``) by Gaussian elimination with partial pivoting
    (LAPACK's ``getrf`` order) and return ``det A``.

    Used for the impacts' KKT systems ``[[Me, -J'], [J, 0]]`` (symmetric indefinite,
    so Cholesky does not apply; pivoting keeps it stable) and the 7-link biped's
    decoupling matrix.  ``b`` is overwritten with the solution; with an exactly zero
    pivot it returns 0 with ``b`` unsolved.
    """
    det = 1.0
    for k in range(n):
        piv = k
        big = abs(A[k, k])
        for r in range(k + 1, n):
            if abs(A[r, k]) > big:
                big = abs(A[r, k])
                piv = r
        if piv != k:
            det = -det
            for c in range(n):
                A[k, c], A[piv, c] = A[piv, c], A[k, c]
            b[k], b[piv] = b[piv], b[k]
        det *= A[k, k]
        if A[k, k] == 0.0:
            return 0.0
        for r in range(k + 1, n):
            fac = A[r, k] / A[k, k]
            if fac != 0.0:
                for c in range(k, n):
                    A[r, c] -= fac * A[k, c]
                b[r] -= fac * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for c in range(k + 1, n):
            acc -= A[k, c] * b[c]
        b[k] = acc / A[k, k]
    return det


@_jit
def plastic_impact(flat, ne, k, dq_minus, sol):
    """Compiled :func:`hybridgait.hybrid.impacts.plastic_impact` from the generated
    flat ``(Me, J)`` output: ``sol[:ne] = dq+``, ``sol[ne:ne+k] = Lambda``.  Returns
    the determinant of the KKT matrix (0 where it is singular: ``sol`` is then not
    a solution)."""
    n = ne + k
    Kk = np.zeros((n, n))
    for r in range(ne):
        for c in range(ne):
            Kk[r, c] = flat[r * ne + c]
    for r in range(k):
        for c in range(ne):
            v = flat[ne * ne + r * ne + c]
            Kk[ne + r, c] = v
            Kk[c, ne + r] = -v
    for r in range(ne):
        acc = 0.0
        for c in range(ne):
            acc += Kk[r, c] * dq_minus[c]
        sol[r] = acc
    for r in range(k):
        sol[ne + r] = 0.0
    return solve_in_place(Kk, sol, n)


@_inline
def identity_embed(ph, x, out):
    for j in range(out.shape[0]):
        out[j] = x[j]


@_inline
def guards_f(ph, t, x, f, p, out):
    """All guard values after an accepted step, given ``f = rhs(t, x)`` (the DOP853
    derivative at the new state, computed anyway).  This default ignores ``f``; a
    kernel whose guards need the accelerations defines its own after this fragment."""
    guards(ph, t, x, p, out)  # noqa: F821 (the model fragment's, composed after this one)


#: Whether the model fragment compiles its ``validate_state`` as ``start_ok`` (a
#: fragment that does sets this after defining it).  Without, the caller checks in Python.
HAS_START_CHECK = False


@_inline
def start_ok(x, p):
    """``True`` when the start state ``x`` passes the model's ``validate_state``.

    This default passes everything and comes with ``HAS_START_CHECK = False``; a model
    fragment that compiles its checks defines both after this fragment.  A compiled
    check mirrors the Python one operation for operation; a ``False`` only makes the
    caller run the Python check, which raises with its message.
    """
    return True


@_inline
def step_length_of(x_minus, p):
    """The model's ``step_length`` at a heel strike's pre-impact state (full layout);
    NaN in this default: the caller computes it in Python."""
    return np.nan
