"""Compass gait whose two legs differ in mass and mass location (equal lengths).

The compass gait of Goswami, Thuilot and Espiau (1996) with the legs described by
their role: the stance leg a point mass ``m_st`` at ``a_st`` from its foot, the swing
leg a point mass ``m_sw`` at ``a_sw`` from its foot, both legs of length ``l``; hip
point mass ``mH``.  The walker that uses it (``AsymmetricCompassGait``) passes the
physical legs' parameters in the order of the current stance leg, so one derivation
serves both single-support phases.  Coordinates as the compass gait's: absolute leg
angles from the slope normal, counter-clockwise, foot-to-hip direction.
"""
import sympy as sp

from ..codegen import ModelSpec, derivative_function, impact_function, standard_functions
from ..mechanics import PlanarSystem
from .compass_gait import leg_direction

th_st, th_sw = sp.symbols("th_st th_sw", real=True)
mH, m_st, a_st, m_sw, a_sw, l, g, gamma = sp.symbols("mH m_st a_st m_sw a_sw l g gamma", real=True,
                                                     positive=True)
PARAMS = [mH, m_st, a_st, m_sw, a_sw, l, g, gamma]


def system():
    hip = l * leg_direction(th_st)
    s = PlanarSystem("asymmetric compass gait", [th_st, th_sw], PARAMS, gravity=g, slope=gamma)
    s.add_point_mass("hip", mH, hip)
    s.add_point_mass("stance_leg", m_st, a_st * leg_direction(th_st))
    s.add_point_mass("swing_leg", m_sw, hip - (l - a_sw) * leg_direction(th_sw))
    s.add_point("stance_foot", sp.zeros(2, 1))
    s.add_point("hip", hip)
    s.add_point("swing_foot", hip - l * leg_direction(th_sw))
    return s


def build():
    s = system()
    fns = standard_functions(s)
    impact = impact_function(s, "impact_heel", "swing_foot")
    fns.append(impact)
    fns.append(derivative_function(impact, "impact_heel_dq", s.q))
    return ModelSpec(
        name="asymmetric_compass_gait",
        doc=__doc__ + "\nState x = (th_st, th_sw, dth_st, dth_sw).",
        parameters=PARAMS,
        constants={"STATE": ("th_st", "th_sw", "dth_st", "dth_sw"),
                   "POINTS": tuple(s.points)},
        functions=fns,
        sources=[__file__],
    )
