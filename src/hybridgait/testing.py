"""Regression testing of limit cycles: an assertion and a pytest plugin with golden files.

Use in your own project's tests::

    import hybridgait as hg

    def test_my_gait(golden_cycle):
        cycle = hg.find_limit_cycle(hg.CompassGait(gamma=0.05))
        golden_cycle(cycle)          # compares with tests/data/golden/test_my_gait.json

The first run stores the cycle (the test is then reported as skipped with the
path, so nothing passes without having been compared); later runs compare with it;
``pytest --hybridgait-regen`` rewrites the stored cycles (after a deliberate change).
On a CI machine (environment variable ``CI`` set) a missing golden file is a failure.
Commit the golden files: each records its provenance (library, numpy and scipy
versions, the test that wrote it, the tolerances, and the command that regenerates
it).

The plugin (module ``pytest_hybridgait``, kept outside the package so that coverage
measurement starts before hybridgait is imported) is registered through the
``pytest11`` entry point ``hybridgait`` of the
installed package (disable it with ``-p no:hybridgait``).  Golden files live in
``data/golden/`` beside the test file, or in the directory named by the ini option
``hybridgait_golden_dir`` (relative to the rootdir).

Tolerances are derived from the computation's :class:`~hybridgait.Tolerances`, not
guessed (see :func:`cycle_tolerances`).
"""
from __future__ import annotations

import os
import platform
import re
from pathlib import Path

import numpy as np

__all__ = ["cycle_tolerances", "assert_cycle_close", "golden_path", "GoldenCycles"]


def cycle_tolerances(reference, tol=None, *, factor=10.0):
    """Comparison tolerances for a cycle computed with the tolerances ``tol``.

    Newton stops when the section residual ``|P(z) - z|`` is below ``tol.newton``,
    and each map carries an integration error of about ``tol.rtol * |z|``.  A
    residual ``r`` moves the fixed point by up to ``|(I - J)^-1| r`` (``J`` the
    section-map Jacobian: a multiplier near +1 amplifies it), so

    * state (max-norm): ``factor * |(I - J)^-1|_inf * (newton + rtol * max(1, |z|))``;
    * step time and length (absolute): the state tolerance times ``max(1, value)``
      plus ``factor * rtol * value``;
    * multipliers (absolute, each matched to the nearest): ``factor * (state
      tolerance + sqrt(rtol))``: ``sqrt(rtol)`` bounds the error of the variational
      Jacobian with margin (measured near ``1e-9`` in ``docs/numerics.md``).

    Parameters
    ----------
    reference : LimitCycle
    tol : Tolerances, optional
        Of the computation (default: the library defaults).
    factor : float
        Safety factor on every bound.

    Returns
    -------
    dict with keys ``state``, ``step_time``, ``step_length``, ``multipliers``.
    """
    from .hybrid.tolerances import resolve_tol

    tol = resolve_tol(tol)
    if not factor > 0:
        raise ValueError(f"factor must be > 0, got {factor!r}")
    J = np.asarray(reference.jacobian, float)
    d = J.shape[0]
    try:
        amp = float(np.linalg.norm(np.linalg.inv(np.eye(d) - J), np.inf)) if d else 1.0
    except np.linalg.LinAlgError:
        amp = np.inf
    zmax = float(np.max(np.abs(reference.state))) if reference.state.size else 1.0
    state = factor * amp * (tol.newton + tol.rtol * max(1.0, zmax))

    def measure(v):
        return state * max(1.0, abs(v)) + factor * tol.rtol * abs(v)

    return {"state": state, "step_time": measure(reference.step_time),
            "step_length": measure(reference.step_length),
            "multipliers": factor * (state + np.sqrt(tol.rtol))}


def _match(ref, act):
    """``act`` reordered so that each reference multiplier meets its nearest one."""
    act = list(np.asarray(act, complex))
    out = []
    for m in np.asarray(ref, complex):
        k = int(np.argmin([abs(m - a) for a in act]))
        out.append(act.pop(k))
    return np.array(out)


def assert_cycle_close(actual, reference, *, tol=None, factor=10.0):
    """Assert that ``actual`` is the gait ``reference``: state, step time and length,
    multipliers, at tolerances from :func:`cycle_tolerances`.

    Raises ``AssertionError`` with every quantity that differs, its error and its
    tolerance.  Both cycles must be converged, of the same period and state layout,
    and (when they carry one) of the same model class and parameters.
    """
    errors = []
    if not reference.success:
        raise AssertionError(f"the reference cycle is not converged: {reference.message}")
    if not actual.success:
        raise AssertionError(f"the cycle is not converged: {actual.message}")
    if actual.period != reference.period:
        raise AssertionError(f"period {actual.period} != reference period {reference.period}")
    if tuple(actual.state_names) != tuple(reference.state_names):
        raise AssertionError(f"state layout {actual.state_names} != reference {reference.state_names}")
    ma, mr = getattr(actual, "model", None), getattr(reference, "model", None)
    if ma is not None and mr is not None:
        if type(ma) is not type(mr):
            raise AssertionError(f"model {type(ma).__name__} != reference model {type(mr).__name__}")
        diff = {k: (v, mr.params[k]) for k, v in ma.params.items() if mr.params.get(k) != v}
        if diff:
            raise AssertionError("model parameters differ from the reference: "
                                 + ", ".join(f"{k} = {a!r} (reference {b!r})" for k, (a, b) in diff.items()))
    tols = cycle_tolerances(reference, tol, factor=factor)
    dx = np.abs(np.asarray(actual.state, float) - np.asarray(reference.state, float))
    for name, e in zip(reference.state_names, dx):
        if not e <= tols["state"]:
            errors.append(f"state {name}: |error| = {e:.3g} > {tols['state']:.3g}")
    for key in ("step_time", "step_length"):
        e = abs(getattr(actual, key) - getattr(reference, key))
        if not e <= tols[key]:
            errors.append(f"{key}: {getattr(actual, key)!r} vs reference {getattr(reference, key)!r}, "
                          f"|error| = {e:.3g} > {tols[key]:.3g}")
    ref_m = np.asarray(reference.multipliers, complex)
    act_m = np.asarray(actual.multipliers, complex)
    if ref_m.shape != act_m.shape:
        errors.append(f"{act_m.size} multipliers vs {ref_m.size} in the reference")
    else:
        matched = _match(ref_m, act_m)
        for i, (r, a) in enumerate(zip(ref_m, matched)):
            if not abs(a - r) <= tols["multipliers"]:
                errors.append(f"multiplier {i}: {a:.10g} vs reference {r:.10g}, "
                              f"|error| = {abs(a - r):.3g} > {tols['multipliers']:.3g}")
    if errors:
        raise AssertionError("the cycle differs from the reference:\n  " + "\n  ".join(errors))


# -- pytest plugin -------------------------------------------------------------------
def _safe(name):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "cycle"


def golden_path(directory, name):
    """The golden file of ``name`` in ``directory``."""
    return Path(directory) / f"{_safe(name)}.json"


class GoldenCycles:
    """The ``golden_cycle`` fixture: ``golden_cycle(cycle, name=None, *, tol=None, factor=10)``.

    ``name`` defaults to the test's name (with a counter after the first call in
    one test).  Returns the reference cycle (loaded, or just stored).  ``select`` are
    the pytest options the test needs to be selected (``"-m slow"`` for a test marked
    ``slow``, which a default run deselects): they go into the file's regeneration
    command.
    """

    def __init__(self, directory, test_name, nodeid, regen, on_ci, select=""):
        self.directory = Path(directory)
        self.test_name = test_name
        self.nodeid = nodeid
        self.regen = regen
        self.on_ci = on_ci
        self.select = select
        self._calls = 0

    @property
    def regenerate(self) -> str:
        """The shell command that rewrites this test's golden files."""
        import shlex

        return " ".join(["pytest", shlex.quote(self.nodeid)] + ([self.select] if self.select else [])
                        + ["--hybridgait-regen"])

    def __call__(self, cycle, name=None, *, tol=None, factor=10.0):
        import pytest

        from . import __version__
        from .hybrid.tolerances import resolve_tol
        from .io import load, save

        if name is None:
            name = self.test_name if self._calls == 0 else f"{self.test_name}_{self._calls}"
        self._calls += 1
        path = golden_path(self.directory, name)
        if not cycle.success:
            raise AssertionError(f"the cycle to check is not converged: {cycle.message}")
        if self.regen or not path.exists():
            if not self.regen and self.on_ci:
                pytest.fail(f"golden file {path} is missing on CI: run "
                            f"{self.regenerate!r} locally and commit it")
            import scipy

            t = resolve_tol(tol)
            path.parent.mkdir(parents=True, exist_ok=True)  # the golden directory, on first use
            save(cycle, path, metadata={"provenance": {
                "written_by": self.nodeid, "hybridgait_version": __version__,
                "numpy_version": np.__version__, "scipy_version": scipy.__version__,
                "python_version": platform.python_version(),
                "tolerances": {k: getattr(t, k) for k in ("rtol", "atol", "newton")},
                "regenerate": self.regenerate}})
            pytest.skip(f"golden cycle {'re' if self.regen else ''}written to {path}; "
                        "re-run to compare")
        reference = load(path)
        assert_cycle_close(cycle, reference, tol=tol, factor=factor)
        return reference


def _golden_cycle(request):
    config = request.config
    ini = config.getini("hybridgait_golden_dir")
    directory = (Path(str(config.rootpath)) / ini) if ini else Path(str(request.path)).parent / "data" / "golden"
    on_ci = os.environ.get("CI", "").lower() not in ("", "0", "false", "no")
    return GoldenCycles(directory, request.node.name, request.node.nodeid,
                        config.getoption("--hybridgait-regen"), on_ci, select=_selection(request))


def _selection(request) -> str:
    """``"-m slow"`` for a test marked ``slow`` (deselected by the default run)."""
    return "-m slow" if request.node.get_closest_marker("slow") is not None else ""
