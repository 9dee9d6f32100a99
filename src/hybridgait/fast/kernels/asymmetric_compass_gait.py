"""Asymmetric compass gait kernel description (mirrors ``models/asymmetric_compass_gait.py``).

A fragment of a composed kernel module (see ``hybridgait.fast._compose``).  Two
phases, leg 1 and leg 2 in stance; the parameter vector is the model's ``p`` (leg 1
in stance) and phase 1 reads it with the legs exchanged (``p_stance(2)``).
"""
import math  # noqa: F401

import numpy as np

from hybridgait.models._generated import asymmetric_compass_gait as _gen
from .common import _inline, _jit, copy_tuple, identity_embed  # fragment  # noqa: F401
from .legs import legs_armed, legs_guard, legs_guards, legs_heel_reset, legs_start_ok  # fragment

# -- asymmetric compass gait ------------------------------------------------------------
acg_rhs_t = _inline(_gen.rhs)
acg_jac_t = _inline(_gen.rhs_jacobian)
acg_impact_t = _jit(_gen.impact_heel)
acg_points_t = _inline(_gen.points)
_ACG_SWING_X = 2 * _gen.POINTS.index("swing_foot")


@_inline
def acg_roles(ph, p):
    # AsymmetricCompassGait.p_stance(ph + 1): (mH, m_st, a_st, m_sw, a_sw, l, g, gamma).
    if ph == 0:
        return (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7])
    return (p[0], p[3], p[4], p[1], p[2], p[5], p[6], p[7])


@_inline
def acg_step_length(x_minus, p):
    # AsymmetricCompassGait.step_length: the swing foot's x at heel strike (lengths only).
    return acg_points_t(x_minus, acg_roles(0, p))[_ACG_SWING_X]


@_inline
def acg_rhs(ph, t, x, p, out):
    copy_tuple(acg_rhs_t(t, x, acg_roles(ph, p)), out)


@_inline
def acg_jac(ph, t, x, p, out):
    copy_tuple(acg_jac_t(t, x, acg_roles(ph, p)), out)


@_jit
def acg_reset(ph, i, t, x, p, x_plus, impulse):
    """AsymmetricCompassGait.heel_strike(x, ph + 1): _legs.plastic_heel_strike with the
    masses in their pre-impact roles, relabelling, validity (codes 1, 2)."""
    flat = np.empty(24)
    copy_tuple(acg_impact_t(x, acg_roles(ph, p)), flat)
    return legs_heel_reset(flat, x, x_plus, impulse)


@_inline
def acg_guards(ph, t, x, p, out):
    # Legs of length l (p[5]); the landing level is p[8] (fast._api.kernel_params).
    legs_guards(x, p[5], p[8], out)


@_inline
def acg_guard(ph, i, t, x, p):
    return legs_guard(i, x, p[5], p[8])


rhs, jac, guards, armed, reset, embed = acg_rhs, acg_jac, acg_guards, legs_armed, acg_reset, identity_embed
guard = acg_guard
start_ok, step_length_of, HAS_START_CHECK = legs_start_ok, acg_step_length, True
# Phase 0 (leg 1 in stance) ends at leg 2's heel strike, a footfall into phase 1 that
# does not end the step; phase 1 ends at leg 1's, into phase 0, ending the stride (the
# model's guard table says so, ``fast._api._guard_table``).
PTAB = np.array([[4, 4], [4, 4]])
