"""Results of a hybrid simulation."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

__all__ = ["Impact", "Trajectory", "STATUSES"]

#: Every status a simulation can end with.
STATUSES = ("completed", "fell", "no_impact", "invalid", "failed")


@dataclass(frozen=True)
class Impact:
    """One reset event.

    Attributes
    ----------
    t : float
        Time of the impact (model time units).
    kind : str
        The guard that fired (``"heel_strike"``, ``"knee_strike"``).
    source, target : str
        Phases before and after.
    state_minus, state_plus : ndarray
        Full-layout state just before and just after (after relabelling).
    impulse : ndarray
        The impulse vector the model reports (see the model's documentation).
    step : int
        Index of the step the impact belongs to (0-based).
    ends_step : bool
        True for the impact that closes a step.
    footfall : bool
        True for an impact that puts a foot down and moves the stance foot (by
        ``model.step_length(state_minus)``); by default the same as ``ends_step``
        (see :class:`~hybridgait.hybrid.Transition`).
    """

    t: float
    kind: str
    source: str
    target: str
    state_minus: np.ndarray
    state_plus: np.ndarray
    impulse: np.ndarray
    step: int
    ends_step: bool
    footfall: Optional[bool] = None

    def __post_init__(self):
        if self.footfall is None:
            object.__setattr__(self, "footfall", bool(self.ends_step))


@dataclass(frozen=True)
class Trajectory:
    """A hybrid trajectory: samples in the model's full state layout.

    ``t`` (N,), ``x`` (N, n), ``phase`` (N,) index into ``phase_names``; at each
    impact both the pre- and post-impact samples are present with the same time.
    ``status`` is one of :data:`STATUSES` and ``message`` says why it stopped.
    ``signals`` holds model- or controller-specific samples aligned with ``t``
    (e.g. ``cop``, ``grf``, ``torques`` for models with feet).  ``model`` is the
    walker that produced it (for units, plots, animations and saving).  ``time_unit``
    is the unit of ``t`` (and of the rates) when it is not the model's: ``"s"`` on a
    normalized walker's trajectory converted to SI
    (:meth:`~hybridgait.models.KneedWalker.physical_trajectory`); None: the model's
    (:attr:`unit_of_time`).
    """

    t: np.ndarray
    x: np.ndarray
    phase: np.ndarray
    phase_names: tuple
    state_names: tuple
    impacts: tuple
    status: str
    message: str
    steps: int
    nfev: int = 0
    signals: dict = field(default_factory=dict)
    model: object = field(default=None, repr=False, compare=False)
    time_unit: Optional[str] = None

    @property
    def unit_of_time(self) -> str:
        """The unit of ``t``: ``time_unit``, else the model's (``"s"`` if it has none)."""
        return self.time_unit or getattr(self.model, "time_unit", "s")

    @property
    def success(self) -> bool:
        return self.status == "completed"

    @property
    def heel_strikes(self) -> tuple:
        """The step-ending impacts."""
        return tuple(i for i in self.impacts if i.ends_step)

    @property
    def footfalls(self) -> tuple:
        """The impacts that put a foot down (``Impact.footfall``): the heel strikes,
        and for a walker whose step spans several footfalls the ones inside a step."""
        return tuple(i for i in self.impacts if i.footfall)

    def __getitem__(self, name):
        """Column of a state variable by name, e.g. ``traj["th_st"]``."""
        return self.x[:, self.state_names.index(name)]

    def __repr__(self):
        unit = f" {self.unit_of_time}" if self.time_unit or hasattr(self.model, "time_unit") else ""
        return (f"Trajectory(status={self.status!r}, steps={self.steps}, samples={len(self.t)}, "
                f"t=[{self.t[0]:.4g}, {self.t[-1]:.4g}]{unit}, impacts={len(self.impacts)}, "
                f"state={self.state_names}, message={self.message!r})")

    def _repr_html_(self):
        from .._display import html_table

        t_unit = self.unit_of_time
        kinds = {}
        for imp in self.impacts:
            kinds[imp.kind] = kinds.get(imp.kind, 0) + 1
        rows = [("status", self.status, ""), ("steps", str(self.steps), ""),
                ("samples", str(len(self.t)), ""), ("t start", self.t[0], t_unit),
                ("t end", self.t[-1], t_unit)]
        rows += [(f"impacts: {k}", str(v), "") for k, v in kinds.items()]
        rows += [("state", ", ".join(self.state_names), ""), ("phases", ", ".join(self.phase_names), "")]
        if self.signals:
            rows.append(("signals", ", ".join(self.signals), ""))
        name = type(self.model).__name__ if self.model is not None else "Trajectory"
        return html_table(f"Trajectory of {name}", rows, note=self.message)

    def plot(self, names=None, **kwargs):
        """Time series with impacts marked; see :func:`hybridgait.plotting.plot_trajectory`."""
        from ..plotting import plot_trajectory

        return plot_trajectory(self, names, **kwargs)

    def animate(self, path=None, *, dpi=80, **kwargs):
        """Animation of the walk (needs ``model``); see :func:`hybridgait.plotting.animate`
        for the keyword arguments.

        With ``path`` (``.gif`` or ``.mp4``) it is written there at ``dpi`` and its
        figure closed, and the path is returned; without, the matplotlib animation is
        returned (in Jupyter, ``hybridgait.plotting.inline(anim)`` shows it as a
        player).
        """
        from ..plotting.animation import animate, save_animation

        if self.model is None:
            raise ValueError("this trajectory has no model: use hybridgait.plotting.animate(model, traj)")
        fps = kwargs.pop("fps", 30)
        anim = animate(self.model, self, fps=fps, **kwargs)
        if path is None:
            return anim
        return save_animation(anim, path, fps=fps, dpi=dpi, close=True)
