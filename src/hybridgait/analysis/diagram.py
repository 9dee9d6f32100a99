"""Brute-force bifurcation diagrams: iterate the step map, drop transients, record.

For each parameter value in order, the walker starts from the end state of the
previous value (continuation of the attractor, as in Garcia et al. 1998, Fig. 4, and
Roa et al. 2007, Fig. 7), walks ``transient`` steps that are discarded and then
``record`` steps whose step times, lengths and speeds are kept.  The attractor's
period is the smallest ``k <= max_period`` with ``|x_{j+k} - x_j| < period_tol`` over
the recorded steps (0: none found, chaotic or not yet converged).  A fall is kept as
that value's status and message; the next value restarts from the last good state.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._progress import progress_bar
from ..hybrid.model import DomainError, InvalidStateError
from ..hybrid.simulate import check_positive_number, check_state, simulate
from ..hybrid.tolerances import resolve_tol
from .params import check_param, set_params

__all__ = ["BifurcationDiagram", "bifurcation_diagram", "attractor_period"]


def attractor_period(states, max_period, tol):
    """Smallest ``k`` with ``max |x_{j+k} - x_j| < tol`` over the rows of ``states``; 0 if none."""
    states = np.asarray(states, float)
    for k in range(1, min(max_period, len(states) - 1) + 1):
        if np.max(np.abs(states[k:] - states[:-k])) < tol:
            return k
    return 0


@dataclass(frozen=True)
class BifurcationDiagram:
    """A brute-force bifurcation diagram.

    Attributes
    ----------
    param : str
    values : ndarray (N,)
    step_time, step_length, speed : tuple of ndarray
        For each value, the recorded steps (empty if the walker fell).
    period : ndarray of int (N,)
        Detected period of the attractor (0: none up to ``max_period``; -1: fell).
    status, message : tuple of str
        ``"completed"``, ``"fell"``, ``"invalid"``, ``"no_impact"``, ``"failed"``.
    states : tuple of ndarray
        Recorded start-of-step states, ``(record, n)`` each.
    interrupted : bool
        Stopped by the user (Ctrl-C): ``values`` are the ones finished.
    """

    param: str
    values: np.ndarray
    step_time: tuple
    step_length: tuple
    speed: tuple
    period: np.ndarray
    status: tuple
    message: tuple
    states: tuple = field(repr=False, default=())
    interrupted: bool = False

    @property
    def falls(self):
        """Parameter values at which the walker did not keep walking."""
        return self.values[np.array([s != "completed" for s in self.status], bool)]

    def to_dataframe(self):
        """Long-format table: one row per recorded step (a fall is one row with NaNs)."""
        from .._optional import pandas

        pd = pandas("BifurcationDiagram.to_dataframe")

        rows = []
        for i, v in enumerate(self.values):
            n = len(self.step_time[i])
            base = {self.param: v, "period": int(self.period[i]), "status": self.status[i],
                    "message": self.message[i]}
            if n == 0:
                rows.append({**base, "step": -1, "step_time": np.nan, "step_length": np.nan,
                             "speed": np.nan})
            for j in range(n):
                rows.append({**base, "step": j, "step_time": self.step_time[i][j],
                             "step_length": self.step_length[i][j], "speed": self.speed[i][j]})
        return pd.DataFrame(rows)

    def _repr_html_(self):
        from .._display import html_table

        n = len(self.values)
        rng = f"{self.values.min():.6g} .. {self.values.max():.6g}" if n else "empty"
        period = np.asarray(self.period)
        falls = self.falls
        rows = [(self.param, rng, ""), ("values", str(n), ""),
                ("walking", str(int(np.sum(period >= 0))), "values"),
                ("fell", str(len(falls)), "values")]
        if len(falls):
            rows.append(("first fall", float(falls[0]), self.param))
        for k in sorted({int(p) for p in period if p > 0}):
            rows.append((f"period {k}", str(int(np.sum(period == k))), "values"))
        if np.any(period == 0):
            rows.append(("no period found", str(int(np.sum(period == 0))), "values (chaos or transient)"))
        recorded = [np.asarray(t, float) for t in self.step_time if len(t)]
        if recorded:
            allt = np.concatenate(recorded)
            rows.append(("step_time", f"{allt.min():.6g} .. {allt.max():.6g}", "model time unit"))
            rows.append(("recorded steps", str(int(allt.size)), "steps"))
        return html_table(f"BifurcationDiagram in {self.param}", rows,
                          note="brute force: transients dropped, steps recorded per value")

    def plot(self, measure="step_time", *, ax=None, **kwargs):
        """Scatter of ``measure`` against the parameter (:func:`hybridgait.plotting.plot_diagram`)."""
        from ..plotting.bifurcation import plot_diagram

        return plot_diagram(self, measure, ax=ax, **kwargs)


def bifurcation_diagram(model, param, values, *, x0=None, transient=100, record=32, max_period=16,
                        period_tol=1e-6, tol=None, method="DOP853",
                        progress=False, setter=None, backend="scipy") -> BifurcationDiagram:
    """Brute-force bifurcation diagram of ``model`` over ``values`` of ``param``.

    Parameters
    ----------
    model : walker model
    param : str
        Parameter name (``"gamma"``).
    values : array_like
        Parameter values, visited in the given order.
    x0 : array_like, optional
        Start-of-step state for the first value (``model.default_guess()`` at the
        first value if None).
    transient, record : int
        Steps dropped, then steps recorded, at each value.
    max_period : int
    period_tol : float
        Max-norm distance under which two start-of-step states count as equal.
    tol : Tolerances, optional
    method : str
    progress : bool
        Show a tqdm progress bar (if tqdm is installed).
    setter : callable, optional
        ``setter(model, values) -> model`` for coupled parameters.
    backend : {"scipy", "fast"}
        Passed to :func:`~hybridgait.simulate` (``"fast"``: the compiled backend).

    Returns
    -------
    BifurcationDiagram
    """
    check_param(model, param, setter)
    try:
        values = np.asarray(values, float).ravel()
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError(f"values must be a non-empty sequence of finite values of {param}")
    check_positive_number("period_tol", period_tol, "max-norm distance")
    for name, v in (("transient", transient), ("record", record), ("max_period", max_period)):
        low = 0 if name == "transient" else 1
        if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= low):
            raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
    # Every value is checked before the first is walked: a bad one must not cost the
    # values computed before it.
    for v in np.unique(values):
        try:
            set_params(model, {param: float(v)}, setter)
        except ValueError as exc:
            raise ValueError(f"values holds {float(v)!r}, outside the range of {param}: {exc}") from None
    tol = resolve_tol(tol)
    m0 = set_params(model, {param: values[0]}, setter)
    x = m0.default_guess() if x0 is None else check_state(m0, x0, "x0")
    out = {k: [] for k in ("T", "L", "V", "P", "S", "M", "X")}

    def no_gait(status, message):
        for k, val in zip("TLVX", (np.array([]),) * 3 + (np.zeros((0, x.size)),)):
            out[k].append(val)
        out["P"].append(-1)
        out["S"].append(status)
        out["M"].append(message)

    # The last state is carried to the next value on the Poincaré section, not as a
    # full state: the section can depend on the parameter (the rimless wheel's
    # th = alpha), and the full state is then outside the next model's domain.
    sec = None
    interrupted = False
    try:
        for v in progress_bar(values, desc=f"diagram over {param}", unit="value", enabled=progress):
            x, sec = _diagram_value(model, param, v, setter, x, sec, transient, record, max_period,
                                    period_tol, tol, method, backend, out, no_gait)
    except KeyboardInterrupt:  # stopped by the user: the values finished are the result
        interrupted = True
        n = min(len(out[k]) for k in out)
        for k in out:
            del out[k][n:]
        values = values[:n]
    return BifurcationDiagram(param, values, tuple(out["T"]), tuple(out["L"]), tuple(out["V"]),
                              np.array(out["P"], int), tuple(out["S"]), tuple(out["M"]),
                              tuple(out["X"]), interrupted)


def _diagram_value(model, param, v, setter, x, sec, transient, record, max_period, period_tol, tol,
                   method, backend, out, no_gait):
    """Walk one parameter value of :func:`bifurcation_diagram`, appending its row to
    ``out``; returns the state and the section carried to the next value."""
    m = set_params(model, {param: v}, setter)
    sec_m = m.hybrid.section
    try:
        if sec is not None:
            x = sec_m.lift(sec.reduce(x))
        traj = simulate(m, x, steps=transient + record, tol=tol, method=method, record=False,
                        backend=backend)
    except (InvalidStateError, DomainError) as exc:  # the carried state outside the domain
        no_gait("invalid", str(exc))
        return x, sec
    hs = traj.heel_strikes
    if not traj.success:
        no_gait(traj.status, traj.message)
        return x, sec_m
    times = np.array([0.0] + [h.t for h in hs]) + 0.0
    T = np.diff(times)[transient:]
    L = np.zeros(len(hs))
    for i in traj.footfalls:  # one per step, or several for a stride map
        L[i.step] += m.step_length(i.state_minus)
    L = L[transient:]
    X = np.array([h.state_plus for h in hs])
    starts = np.vstack([x[None, :], X[:-1]])[transient:]
    # The period from the recorded starts and the state after the last step: with one
    # recorded step, a period-1 gait is still recognised.
    period = attractor_period(np.vstack([starts, X[-1:]]), max_period, period_tol)
    row = dict(T=T, L=L, V=L / T, X=starts, P=period, S="completed", M=traj.message)
    for k in ("T", "L", "V", "X", "P", "S", "M"):
        out[k].append(row[k])
    return X[-1], sec_m
