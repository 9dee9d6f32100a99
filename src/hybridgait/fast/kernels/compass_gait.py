"""Compass gait kernel description (mirrors ``models/compass_gait.py``).

A fragment of a composed kernel module (see ``hybridgait.fast._compose``): it
defines the names the engine calls, ``rhs``, ``jac``, ``guards``, ``armed``,
``reset``, ``embed`` and the phase table ``PTAB``.
"""
import math  # noqa: F401

import numpy as np

from hybridgait.models._generated import compass_gait as _gen
from .common import _inline, _jit, copy_tuple, identity_embed  # fragment  # noqa: F401
from .legs import PTAB_L, legs_armed, legs_guard, legs_guards, legs_heel_reset, legs_start_ok  # fragment

# -- compass gait ---------------------------------------------------------------------
cg_rhs_t = _inline(_gen.rhs)
cg_jac_t = _inline(_gen.rhs_jacobian)
cg_impact_t = _jit(_gen.impact_heel)
cg_points_t = _inline(_gen.points)
_CG_SWING_X = 2 * _gen.POINTS.index("swing_foot")


@_inline
def cg_step_length(x_minus, p):
    # CompassGait.step_length: the swing foot's x at heel strike.
    return cg_points_t(x_minus, p)[_CG_SWING_X]


@_inline
def cg_rhs(ph, t, x, p, out):
    copy_tuple(cg_rhs_t(t, x, p), out)


@_inline
def cg_jac(ph, t, x, p, out):
    copy_tuple(cg_jac_t(t, x, p), out)


@_jit
def cg_reset(ph, i, t, x, p, x_plus, impulse):
    """CompassGait.heel_strike: plastic impact, relabelling, validity (codes 1, 2)."""
    flat = np.empty(24)
    copy_tuple(cg_impact_t(x, p), flat)
    return legs_heel_reset(flat, x, x_plus, impulse)


@_inline
def cg_guards(ph, t, x, p, out):
    # Legs of length a + b (p[2] + p[3]); the landing level is p[6] (fast._api.kernel_params).
    legs_guards(x, p[2] + p[3], p[6], out)


@_inline
def cg_guard(ph, i, t, x, p):
    return legs_guard(i, x, p[2] + p[3], p[6])


rhs, jac, guards, armed, reset, embed = cg_rhs, cg_jac, cg_guards, legs_armed, cg_reset, identity_embed
guard = cg_guard
start_ok, step_length_of, HAS_START_CHECK = legs_start_ok, cg_step_length, True
PTAB = PTAB_L
