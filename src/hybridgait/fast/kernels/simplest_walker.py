"""Simplest walker kernel description (mirrors ``models/simplest_walker.py``).

A fragment of a composed kernel module (see ``hybridgait.fast._compose``): it
defines the names the engine calls, ``rhs``, ``jac``, ``guards``, ``armed``,
``reset``, ``embed`` and the phase table ``PTAB``.
"""
import math  # noqa: F401

import numpy as np

from hybridgait.models._generated import simplest_walker as _gen
from .common import _inline, _jit, copy_tuple, identity_embed, plastic_impact  # fragment  # noqa: F401
from .legs import PTAB_L, legs_armed, legs_guard, legs_guards, legs_start_ok  # fragment

# -- simplest walker ------------------------------------------------------------------
sw_rhs_t = _inline(_gen.rhs)
sw_jac_t = _inline(_gen.rhs_jacobian)
sw_impact_t = _jit(_gen.momentum_impact)


@_inline
def sw_rhs(ph, t, x, p, out):
    copy_tuple(sw_rhs_t(t, x, p), out)


@_inline
def sw_jac(ph, t, x, p, out):
    copy_tuple(sw_jac_t(t, x, p), out)


@_jit
def sw_reset(ph, i, t, x, p, x_plus, impulse):
    """SimplestWalker.heel_strike: the eps -> 0 momentum map; impulse = hip velocity jump."""
    A = np.empty(4)
    copy_tuple(sw_impact_t(x, p), A)
    d_st = A[0] * x[2] + A[1] * x[3]
    d_sw = A[2] * x[2] + A[3] * x[3]
    x_plus[0] = x[1]
    x_plus[1] = x[0]
    x_plus[2] = d_st
    x_plus[3] = d_sw
    impulse[0] = d_st * -math.cos(x[1]) - x[2] * -math.cos(x[0])
    impulse[1] = d_st * -math.sin(x[1]) - x[2] * -math.sin(x[0])
    return 0 if impulse[1] > 0 else 1


@_inline
def sw_step_length(x_minus, p):
    # SimplestWalker.step_length.
    return math.sin(x_minus[1]) - math.sin(x_minus[0])


@_inline
def sw_guards(ph, t, x, p, out):
    # Legs of unit length; the landing level is p[1] (fast._api.kernel_params).
    legs_guards(x, 1.0, p[1], out)


@_inline
def sw_guard(ph, i, t, x, p):
    return legs_guard(i, x, 1.0, p[1])


rhs, jac, guards, armed, reset, embed = sw_rhs, sw_jac, sw_guards, legs_armed, sw_reset, identity_embed
guard = sw_guard
start_ok, step_length_of, HAS_START_CHECK = legs_start_ok, sw_step_length, True
PTAB = PTAB_L
