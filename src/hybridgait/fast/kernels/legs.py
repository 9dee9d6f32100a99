"""Guards of the two-legged point-foot walkers, mirroring ``models/_legs.py``.

A fragment of a composed kernel module (see ``hybridgait.fast._compose``).
"""
import math

import numpy as np

from .common import _inline, _jit, plastic_impact  # fragment

# -- two-legged point-foot walkers (models/_legs.py) --------------------------------
_HALF_PI = math.pi / 2


@_inline
def legs_heel(x, L, g):
    # _legs.footfall_guard: on the slope (g = 0) the factored heel strike th_st + th_sw;
    # on a level g above it (Walker.hybrid_on_ground, the kernel parameter vector's
    # last entry) the swing foot's height above the level, L (cos th_st - cos th_sw) - g,
    # for legs of length L.
    if g == 0.0:
        return x[0] + x[1]
    return L * (math.cos(x[0]) - math.cos(x[1])) - g


@_inline
def legs_guards(x, L, g, out):
    # The heel strike (legs_heel), then _legs.fall_guards, in that order; each model's
    # kernel calls it with its leg length and level.
    out[0] = legs_heel(x, L, g)
    out[1] = x[2]
    out[2] = x[0] + _HALF_PI
    out[3] = x[0] - _HALF_PI


@_inline
def legs_guard(i, x, L, g):
    if i == 0:
        return legs_heel(x, L, g)
    if i == 1:
        return x[2]
    if i == 2:
        return x[0] + _HALF_PI
    return x[0] - _HALF_PI


@_jit
def legs_armed(ph, i, t, x, p):
    # Heel strike only with the swing foot in front (scuff-safe, see _legs): th_sw > th_st,
    # which for angles in (-pi/2, pi/2) is the landing guard's rule, the foot's
    # x = L (sin th_sw - sin th_st) > 0, on any level.
    return x[1] - x[0] > 0.0


@_inline
def legs_start_ok(x, p):
    # models/_legs.validate_state, operation for operation.
    if not abs(x[0]) < _HALF_PI:
        return False
    height = math.cos(x[0]) - math.cos(x[1])
    ahead = math.sin(x[1]) - math.sin(x[0])
    return not (ahead > 0.1 and height < -1e-9)


@_inline
def legs_heel_reset(flat, x, x_plus, impulse):
    """models/_legs.plastic_heel_strike from the impact matrices ``flat`` (the generated
    ``impact_heel``: floating-base mass matrix and swing-foot Jacobian): the KKT solve,
    relabelling, validity (code 1: the impulse pulls, 2: the trailing foot stays down)."""
    dqm = np.array([x[2], x[3], 0.0, 0.0])
    sol = np.empty(6)
    plastic_impact(flat, 4, 2, dqm, sol)
    x_plus[0] = x[1]
    x_plus[1] = x[0]
    x_plus[2] = sol[1]
    x_plus[3] = sol[0]
    impulse[0] = sol[4]
    impulse[1] = sol[5]
    if sol[5] <= 0:
        return 1
    if sol[3] < 0:
        return 2
    return 0


# Per phase: its dimension and number of guards (the guard table is the model's own,
# ``fast._api._guard_table``).
PTAB_L = np.array([[4, 4]])

