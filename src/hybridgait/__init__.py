"""hybridgait: hybrid dynamics of bipedal walking.

Data flows one way: a model (``KneedWalker(...)``, ``CompassGait(...)``) goes to
:func:`simulate` (a :class:`Trajectory`), to :func:`step_map` and
:func:`find_limit_cycle` (a :class:`LimitCycle`), and on to the analysis and
plotting functions.  Importing the package never imports sympy or matplotlib.
"""
from .analysis import LimitCycle, StepResult, find_limit_cycle, step_map
from .hybrid import Guard, Impact, Tolerances, Trajectory, simulate
from .models import AsymmetricCompassGait, CompassGait, KneedWalker, RimlessWheel, SimplestWalker
from .io import load, save

__version__ = "0.1.0"

__all__ = ["simulate", "step_map", "find_limit_cycle", "Trajectory", "Impact", "LimitCycle",
           "StepResult", "Tolerances", "Guard", "CompassGait", "SimplestWalker", "RimlessWheel",
           "KneedWalker", "AsymmetricCompassGait", "save", "load"]

from .models.biped7 import Biped7  # noqa: E402,F401
__all__ += ["Biped7"]
