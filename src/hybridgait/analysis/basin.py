"""Basins of attraction on a 2-D slice of the Poincaré section.

Two section coordinates ``z[i], z[j]`` are varied on a grid around a cycle ``z*``
(the others held at ``z*``); each start state ``lift(z)`` walks up to ``steps``
steps and is classified:

* ``"gait"``: it reaches ``|z_k - z*| < converge_tol`` (max-norm) - the cycle's basin;
* ``"other_gait"``: its last ``check`` start-of-step states repeat with some period
  ``<= max_period`` away from ``z*`` (another periodic gait);
* ``"fell"``, ``"invalid"``, ``"no_impact"``, ``"failed"``: the walk ended; ``reason``
  holds the guard or check that ended it (``"fell backward ..."``, ``"fell forward"``);
* ``"undecided"``: still walking after ``steps`` steps without settling;
* ``"interrupted"``: not classified, the run was stopped by the user (Ctrl-C returns
  the points done, ``Basin.interrupted``).
"""
from __future__ import annotations

import re
from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from ..hybrid.simulate import simulate
from ..hybrid.model import DomainError, InvalidStateError
from ..hybrid.tolerances import resolve_tol
from .diagram import attractor_period
from .sweep import default_executor, fresh_copy

__all__ = ["Basin", "basin_of_attraction", "BASIN_CLASSES"]

BASIN_CLASSES = ("gait", "other_gait", "fell", "invalid", "no_impact", "failed", "undecided",
                 "interrupted")


@dataclass(frozen=True)
class Basin:
    """A classified 2-D slice of initial conditions.

    Attributes
    ----------
    axes : tuple of str
        Names of the two section coordinates varied.
    x, y : ndarray
        Grid values of the two coordinates, ``(nx,)`` and ``(ny,)``.
    labels : ndarray of str, (ny, nx)
        One of :data:`BASIN_CLASSES` per point.
    reasons : ndarray of str, (ny, nx)
        The message that ended each walk (fall reason, or the detected period).
    steps : ndarray of int, (ny, nx)
        Steps taken until convergence or the end of the walk.
    cycle : LimitCycle
    interrupted : bool
        Stopped by the user: the points not classified are labelled ``"interrupted"``.
    """

    axes: tuple
    x: np.ndarray
    y: np.ndarray
    labels: np.ndarray
    reasons: np.ndarray
    steps: np.ndarray
    cycle: object = field(repr=False, default=None)
    interrupted: bool = False

    def fraction(self, label="gait") -> float:
        return float(np.mean(self.labels == label))

    def counts(self) -> dict:
        return {k: int(np.sum(self.labels == k)) for k in BASIN_CLASSES if np.any(self.labels == k)}

    def _repr_html_(self):
        from .._display import html_table, state_units

        model = getattr(self.cycle, "model", None)
        name = type(model).__name__ if model is not None else "walker"
        units = {}
        if model is not None and hasattr(model, "state_names"):
            units = dict(zip(model.state_names, state_units(model, model.state_names)))
        rows = []
        for ax_name, grid in zip(self.axes, (self.x, self.y)):
            grid = np.asarray(grid)
            rng = f"{grid.min():.6g} .. {grid.max():.6g} ({grid.size} points)" if grid.size else "empty"
            rows.append((str(ax_name), rng, units.get(ax_name, "")))
        total = int(np.asarray(self.labels).size)
        rows.append(("grid points", str(total), ""))
        for k, c in self.counts().items():
            rows.append((k, f"{c} ({100.0 * c / total:.1f} %)" if total else str(c), "points"))
        axes = ", ".join(str(a) for a in self.axes)
        return html_table(f"Basin of {name} on ({axes})", rows,
                          note=f"gait fraction {self.fraction():.3g}" if total else "")

    def plot(self, *, ax=None, **kwargs):
        """Class map of the slice (:func:`hybridgait.plotting.plot_basin`)."""
        from ..plotting.bifurcation import plot_basin

        return plot_basin(self, ax=ax, **kwargs)


def _classify(model, zs, z_star, steps, converge_tol, max_period, check, tol):
    sec = model.hybrid.section
    out = []
    for z in zs:
        try:
            x = sec.lift(np.asarray(z, float))
            traj = simulate(model, x, steps=steps, tol=tol, record=False)
        except (InvalidStateError, DomainError) as exc:  # a start outside the state domain
            out.append(("invalid", str(exc), 0))
            continue
        hs = traj.heel_strikes
        Z = np.array([sec.reduce(h.state_plus) for h in hs]).reshape(-1, z_star.size)
        dist = np.max(np.abs(Z - z_star), axis=1) if len(Z) else np.array([])
        hit = np.nonzero(dist < converge_tol)[0]
        if hit.size:
            out.append(("gait", "converged", int(hit[0]) + 1))
            continue
        if not traj.success:
            reason = re.sub(r" at t = .*", "", traj.message)
            out.append((traj.status, reason, len(hs)))
            continue
        k = attractor_period(Z[-check:], max_period, converge_tol) if len(Z) > check else 0
        if k:
            out.append(("other_gait", f"period {k}", len(hs)))
        else:
            out.append(("undecided", f"not settled after {steps} steps", len(hs)))
    return out


def basin_of_attraction(model, cycle, *, axes=(0, 1), span=(0.1, 0.5), n=(21, 21), steps=60,
                        converge_tol=1e-6, max_period=8, check=16, executor=None, max_workers=None,
                        chunk=32, tol=None) -> Basin:
    """Classify a grid of start states around ``cycle`` on two section coordinates.

    Parameters
    ----------
    model : walker model
    cycle : LimitCycle
        A converged cycle of ``model``.
    axes : (int, int)
        Indices into the section coordinates (``model.hybrid.section.names``).
    span : (float, float)
        Half-widths of the slice along the two axes (absolute, in the coordinates' units).
    n : (int, int)
        Grid points along the two axes (one: the cycle's own coordinate on that axis).
    steps : int
        Maximum steps walked from each start.
    converge_tol : float
        Max-norm distance on the section counted as reaching the gait.
    max_period, check : int
        Another gait is recognised if the last ``check`` states repeat with a period
        up to ``max_period``.
    executor : concurrent.futures.Executor, optional
        Default: a process pool of ``max_workers`` (2); chunks of ``chunk`` points are
        the tasks, so results do not depend on the executor.
    tol : Tolerances, optional

    Returns
    -------
    Basin
    """
    from ..hybrid.simulate import check_model, check_positive_number
    from .terrain import _check_cycle_model

    check_model(model)
    if not getattr(cycle, "success", False):
        raise ValueError("cycle must be a converged LimitCycle")
    _check_cycle_model(model, cycle)
    sec = model.hybrid.section
    try:
        i, j = (int(a) if isinstance(a, (int, np.integer)) and not isinstance(a, bool) else None
                for a in axes)
    except (TypeError, ValueError):
        i = j = None
    if i is None or j is None or not (0 <= i < sec.dim and 0 <= j < sec.dim and i != j):
        raise ValueError(f"axes must be two different indices in [0, {sec.dim}) into the section "
                         f"coordinates {sec.names}, got {axes!r}")
    span = _pair("span", span, lambda v: isinstance(v, (int, float, np.integer, np.floating))
                 and not isinstance(v, bool) and np.isfinite(v) and v >= 0, "finite numbers >= 0")
    n = _pair("n", n, lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1,
              "integers >= 1")
    for name, v in (("steps", steps), ("max_period", max_period), ("check", check), ("chunk", chunk)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    check_positive_number("converge_tol", converge_tol, "max-norm on the section")
    if max_workers is not None and (isinstance(max_workers, bool) or not isinstance(max_workers, (int, np.integer))
                                    or max_workers < 1):
        raise ValueError(f"max_workers must be an integer >= 1 or None, got {max_workers!r}")
    if executor is not None and not (isinstance(executor, Executor) or hasattr(executor, "submit")):
        raise ValueError(f"executor must be a concurrent.futures.Executor, got {type(executor).__name__}")
    tol = resolve_tol(tol)
    z_star = sec.reduce(cycle.state)
    # One point on an axis is the cycle's own coordinate (linspace would put it at -span).
    xs = z_star[i] + (np.linspace(-span[0], span[0], n[0]) if n[0] > 1 else np.zeros(1))
    ys = z_star[j] + (np.linspace(-span[1], span[1], n[1]) if n[1] > 1 else np.zeros(1))
    zs = []
    for yv in ys:
        for xv in xs:
            z = z_star.copy()
            z[i], z[j] = xv, yv
            zs.append(z)
    chunks = [zs[k:k + chunk] for k in range(0, len(zs), chunk)]
    own = executor is None
    ex = default_executor(max_workers) if own else executor
    fm = fresh_copy(model)
    res, interrupted = [], False
    futs = []
    try:
        futs = [ex.submit(_classify, fm, c, z_star, steps, converge_tol, max_period, check, tol)
                for c in chunks]
        for f in futs:
            res.extend(f.result())
    except KeyboardInterrupt:  # stopped by the user: the chunks done are the result
        interrupted = True
        for f in futs:
            f.cancel()
        res.extend([("interrupted", "stopped by the user before this point", 0)] * (len(zs) - len(res)))
    finally:
        if own:
            ex.shutdown(wait=not interrupted, cancel_futures=interrupted)
    shape = (len(ys), len(xs))
    labels = np.array([r[0] for r in res], dtype=object).reshape(shape).astype(str)
    reasons = np.array([r[1] for r in res], dtype=object).reshape(shape).astype(str)
    nsteps = np.array([r[2] for r in res], int).reshape(shape)
    return Basin((sec.names[i], sec.names[j]), xs, ys, labels, reasons, nsteps, cycle, interrupted)


def _pair(name, value, ok, what):
    """``value`` as a pair of items passing ``ok``; ``ValueError`` naming ``name``."""
    try:
        pair = tuple(value)
    except TypeError:
        pair = ()
    if len(pair) != 2 or not all(ok(v) for v in pair):
        raise ValueError(f"{name} must be a pair of {what} (one per axis), got {value!r}")
    return pair
