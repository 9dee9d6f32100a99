"""Hybrid-system machinery: phases, guards, resets, the simulation driver, results."""
from .model import (DomainError, Guard, HybridSystem, InvalidStateError, Phase, ResetResult,  # noqa: F401
                    Section, Transition)
from .simulate import simulate  # noqa: F401
from .tolerances import DEFAULT_TOLERANCES, Tolerances  # noqa: F401
from .trajectory import STATUSES, Impact, Trajectory  # noqa: F401
