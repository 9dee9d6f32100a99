"""The hybrid-system description every walker is built from.

A walker is a :class:`HybridSystem`: continuous :class:`Phase` objects, each with
its own state layout and vector field; :class:`Guard` objects that end a phase;
:class:`Transition` objects (a guard of one phase, a reset map, the next phase);
and a :class:`Section` (the Poincaré section at the impact that ends a step).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

__all__ = ["Guard", "Phase", "Transition", "ResetResult", "Section", "HybridSystem", "DomainError",
           "InvalidStateError"]


class DomainError(ValueError):
    """Raised by a vector field (or a guard) evaluated where it is undefined.

    For example a feedback-linearizing controller at a state where its decoupling
    matrix is singular.  A solver's trial stage can land there even when a guard
    would stop the phase just before it, so the driver does not let the exception
    escape: the phase ends with status ``"invalid"`` and the exception's message as
    the reason.  It is a ``ValueError``, so code that catches that keeps working.
    """


class InvalidStateError(ValueError):
    """A state outside the model's domain: not finite, or rejected by the model's
    ``validate_state`` (the hip below the slope, a foot starting below the ground).

    Raised by :func:`~hybridgait.hybrid.simulate.check_state` (so by ``simulate`` and
    ``step_map`` on a bad start state).  The iterating analyses (Newton, continuation,
    sweeps, basins) record it, and :class:`DomainError`, as a failed map with status
    ``"invalid"``; every other ``ValueError`` (a bad option, a typo, a bug) propagates.
    It is a ``ValueError``, so code that catches that keeps working.
    """


@dataclass(frozen=True)
class Guard:
    """A scalar event function that ends a phase.

    Parameters
    ----------
    name : str
        Identifier (``"heel_strike"``, ``"knee_strike"``, ``"fall_backward"``).
    fun : callable ``fun(t, x) -> float``
        The guard surface is ``fun = 0``.
    direction : {+1, -1, 0}
        Only crossings in this direction count (+1: from negative to positive).
    kind : {"transition", "fall", "invalid"}
        A transition guard triggers a reset; a fall or invalid guard ends the
        simulation with that status and ``reason`` as message.
    armed : callable ``armed(t, x) -> bool`` or None
        Evaluated at a located crossing; a crossing where it is False is ignored
        (for example the swing foot crossing the ground behind the stance foot).
        With ``None`` the default rule applies: the guard is armed once its value
        has been at least ``Tolerances.arming`` on the pre-crossing side since the
        phase began, so the exact zero right after an impact never triggers.
    reason : str
        Human-readable meaning, used in status messages.
    """

    name: str
    fun: Callable[[float, np.ndarray], float]
    direction: int = 0
    kind: str = "transition"
    armed: Optional[Callable[[float, np.ndarray], bool]] = None
    reason: str = ""

    def __post_init__(self):
        if self.direction not in (-1, 0, 1):
            raise ValueError(f"Guard.direction must be -1, 0 or +1, got {self.direction!r}")
        if self.kind not in ("transition", "fall", "invalid"):
            raise ValueError(f"Guard.kind must be 'transition', 'fall' or 'invalid', got {self.kind!r}")


@dataclass(frozen=True)
class ResetResult:
    """Outcome of a reset map: post-impact state (in the target phase's layout),
    the impulse (model-defined vector, e.g. contact impulse in N s or normalized),
    and a validity verdict (``ok``, ``reason``) such as "trailing foot does not lift"."""

    state: np.ndarray
    impulse: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ok: bool = True
    reason: str = ""


@dataclass(frozen=True)
class Phase:
    """A continuous phase.

    Parameters
    ----------
    name : str
    state_names : tuple of str
        The phase's own state layout.
    rhs : callable ``rhs(t, x) -> sequence``
        Vector field in the phase layout.
    guards : tuple of Guard
    embed : callable or None
        Maps a phase state to the model's full state layout (identity if None);
        trajectories are stored in the full layout.
    restrict : callable or None
        Inverse of ``embed`` on the phase's manifold.
    jacobian : callable ``jacobian(t, x) -> (dim, dim) array`` or None
        ``df/dx`` of ``rhs`` in the phase layout (for example the generated
        ``rhs_jacobian`` reshaped), used by the variational equations of
        :func:`hybridgait.analysis.step_jacobian`; a central difference of ``rhs``
        is used when None.
    """

    name: str
    state_names: tuple
    rhs: Callable
    guards: tuple = ()
    embed: Optional[Callable] = None
    restrict: Optional[Callable] = None
    jacobian: Optional[Callable] = None

    @property
    def dim(self) -> int:
        return len(self.state_names)

    def to_full(self, x):
        return np.asarray(x, float) if self.embed is None else np.asarray(self.embed(x), float)

    def from_full(self, x):
        return np.asarray(x, float) if self.restrict is None else np.asarray(self.restrict(x), float)


@dataclass(frozen=True)
class Transition:
    """When ``guard`` fires in phase ``source``, apply ``reset`` and enter ``target``.

    ``reset(t, x) -> ResetResult`` takes the pre-impact state in the source layout
    and returns the post-impact state in the target layout.  ``ends_step`` marks
    the transition that closes a step (heel strike): the Poincaré section.
    ``footfall`` marks a transition that puts a foot down, moving the stance foot
    by ``model.step_length`` (default: the same as ``ends_step``); it differs only
    for a walker whose step map spans several footfalls, such as a stride of the
    asymmetric compass gait, whose first heel strike is a footfall that does not
    end the step.

    ``reset_jacobian(t, x) -> (target dim, source dim) array``, optional, is the
    derivative of ``reset(t, x).state`` with respect to the pre-impact state (the
    impact-map Jacobian of the saltation matrix).  When None, the analysis takes a
    central difference of the reset alone (see ``docs/analysis.md``).
    """

    source: str
    guard: str
    target: str
    reset: Callable
    ends_step: bool = False
    reset_jacobian: Optional[Callable] = None
    footfall: Optional[bool] = None

    def __post_init__(self):
        if self.footfall is None:
            object.__setattr__(self, "footfall", bool(self.ends_step))


@dataclass(frozen=True)
class Section:
    """The Poincaré section: states just after the step-ending impact.

    ``reduce(x) -> z`` maps a full post-impact state to independent coordinates
    (the section constraint removes one coordinate, and with it the trivial
    multiplier); ``lift(z) -> x`` is its inverse on the section.
    """

    names: tuple
    reduce: Callable
    lift: Callable

    @property
    def dim(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class HybridSystem:
    """Phases, transitions and the Poincaré section of a walker."""

    state_names: tuple
    phases: dict
    transitions: tuple
    initial_phase: str
    section: Section
    #: Optional ``signals(t, x, phase_index) -> dict`` evaluated on a recorded trajectory
    #: (arrays of shape (N,), (N, n), (N,)) to attach e.g. ground reaction, CoP and torques.
    signals: Optional[Callable] = None
    #: Optional ``phase_at(t0) -> str``: the phase a run started at time ``t0`` (with no
    #: phase given) begins in, for systems whose phases are time windows (external
    #: forces); ``initial_phase`` is ``phase_at(0)``.  ``None``: always ``initial_phase``.
    phase_at: Optional[Callable] = None
    #: Optional ``start_check(t0, x_phase, phase) -> (ok, reason)``: conditions a start
    #: state must meet that depend on more than the state (the 7-link biped's support
    #: foot contact under its controller's torques).  The guards see only crossings, so
    #: ``simulate`` and ``step_map`` from a state that already violates them end at once
    #: with status ``"invalid"`` and ``reason``, on both backends; resets check their
    #: own states.  Not applied by the batch maps (``fast.step_map_batch``) and the
    #: variational Jacobians, which start from gaits (post-impact states, checked by
    #: their reset).
    start_check: Optional[Callable] = None

    def start_phase(self, t0: float = 0.0) -> str:
        """The phase a run started at time ``t0`` begins in (:attr:`phase_at`)."""
        return self.initial_phase if self.phase_at is None else self.phase_at(float(t0))

    def transition_for(self, phase: str, guard: str) -> Transition:
        for tr in self.transitions:
            if tr.source == phase and tr.guard == guard:
                return tr
        raise KeyError(f"no transition from phase {phase!r} on guard {guard!r}")
