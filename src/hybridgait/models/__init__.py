"""Walker models built on generated equations."""
from .compass_gait import CompassGait  # noqa: F401
from .asymmetric_compass_gait import AsymmetricCompassGait  # noqa: F401
from .rimless_wheel import RimlessWheel  # noqa: F401
from .simplest_walker import SimplestWalker  # noqa: F401
from .kneed_walker import KneedWalker  # noqa: F401
from .biped7 import Biped7  # noqa: F401
