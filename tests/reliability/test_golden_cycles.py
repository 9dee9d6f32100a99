"""Every published and reproduced limit cycle, against its golden file in tests/data/golden/,
on both backends.

Golden files are written by :class:`hybridgait.testing.GoldenCycles` (model class and
parameters, the cycle, and a ``provenance`` block: the test that wrote it, versions,
tolerances, the regeneration command); their sources are listed in tests/data/README.md.
Tolerances come from :func:`hybridgait.testing.cycle_tolerances` (derived from the
computation's Tolerances and the cycle's own Jacobian), never typed here.

The compass gait and simplest-walker cycles are also checked on the reference backend by
tests/test_regression.py; here they are (re)checked on the compiled backend.  Regenerate
after a deliberate change with::

    pytest tests/reliability/test_golden_cycles.py --hybridgait-regen
"""
import math
import os
from pathlib import Path

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.testing import GoldenCycles, _selection, assert_cycle_close

DATA = Path(__file__).resolve().parents[1] / "data" / "golden"

KNEED_PAPER = dict(mc=10.0, m2=3.5, m3=1.5, a2=0.15, b2=0.35, a3=0.35, b3=0.25, g=9.81, gamma=0.05)
HSU_CHEN = dict(mc=0.5, m2=0.5, m3=0.05, a2=0.175, b2=0.325, a3=0.375, b3=0.125, g=9.81, gamma=0.0504)


def _biped7_controller(model):
    from hybridgait.control import TwistingWalkingController

    return TwistingWalkingController(model)


def _biped7_nominal():
    """The closed-loop gait of the section-4 walk (exact model, the paper's gains, offset
    5 mm), Newton from the walk in from the rest pose (about 3.5 min on this path)."""
    robot = hg.Biped7()
    return hg.find_limit_cycle(robot, controller=_biped7_controller(robot))


def _simplest_period_two():
    model = hg.SimplestWalker(gamma=0.0165)
    return hg.find_limit_cycle(model, hg.find_limit_cycle(model).state, period=2)


#: name of the golden file -> how the cycle is computed (scipy backend, default tolerances).
CYCLES = {
    "simplest_walker_gamma_0.009": lambda: hg.find_limit_cycle(hg.SimplestWalker(gamma=0.009)),
    "simplest_walker_gamma_0.0165_period2": _simplest_period_two,
    "compass_gait_goswami_3deg": lambda: hg.find_limit_cycle(hg.CompassGait()),
    "rimless_wheel_closed_form": lambda: hg.find_limit_cycle(hg.RimlessWheel()),
    "kneed_walker_paper_segmented": lambda: hg.find_limit_cycle(
        hg.KneedWalker.from_physical(**KNEED_PAPER, stance_leg="segmented")),
    "kneed_walker_paper_lumped": lambda: hg.find_limit_cycle(
        hg.KneedWalker.from_physical(**KNEED_PAPER, stance_leg="lumped")),
    "kneed_walker_hsu_chen": lambda: hg.find_limit_cycle(
        hg.KneedWalker.from_physical(**HSU_CHEN, stance_leg="segmented")),
    "asymmetric_compass_gait_m2_5.2": lambda: hg.find_limit_cycle(hg.AsymmetricCompassGait(m2=5.2)),
    "biped7_twisting_nominal": _biped7_nominal,
}
#: Closed loops: name -> the controller the cycle is computed with (not stored in the file).
CONTROLLERS = {"biped7_twisting_nominal": _biped7_controller}
#: Too slow on the reference backend for the default suite (the slow suite runs them).
SLOW_REFERENCE = {"biped7_twisting_nominal"}
#: Checked on the reference backend by tests/test_regression.py already.
ELSEWHERE = {"simplest_walker_gamma_0.009", "simplest_walker_gamma_0.0165_period2",
             "compass_gait_goswami_3deg"}


@pytest.fixture
def golden(request):
    on_ci = os.environ.get("CI", "").lower() not in ("", "0", "false", "no")
    return GoldenCycles(DATA, request.node.name, request.node.nodeid,
                        request.config.getoption("--hybridgait-regen"), on_ci, select=_selection(request))


@pytest.mark.parametrize("name", [pytest.param(n, marks=[pytest.mark.slow] if n in SLOW_REFERENCE else [])
                                  for n in sorted(set(CYCLES) - ELSEWHERE)])
def test_reference_backend_reproduces_the_golden_cycle(golden, name):
    cycle = CYCLES[name]()
    assert cycle.success and cycle.stable, cycle.message
    golden(cycle, name)


def test_rimless_golden_cycle_is_the_closed_form():
    """The golden file of the rimless wheel is not just our output: it is the closed form
    (McGeer 1990; Coleman 1998) to a few Newton tolerances, multiplier cos^2(2 alpha)."""
    ref = hg.load(DATA / "rimless_wheel_closed_form.json")
    w = ref.model
    assert ref.state[1] == pytest.approx(w.fixed_point_rate(), abs=10 * hg.Tolerances().newton)
    assert ref.multipliers[0] == pytest.approx(math.cos(2 * w.alpha) ** 2, abs=1e-9)
    assert ref.step_length == pytest.approx(2 * w.l * math.sin(w.alpha), rel=1e-15)


def test_every_golden_file_has_provenance_and_a_test():
    import json

    files = {p.stem: json.loads(p.read_text()) for p in DATA.glob("*.json")}
    assert set(files) == set(CYCLES), "a golden file without a test here, or the reverse"
    for name, doc in files.items():
        prov = doc.get("provenance") or {}
        assert {"written_by", "tolerances", "regenerate"} <= set(prov), name
        assert "--hybridgait-regen" in prov["regenerate"]


def _fast_or_skip(model):
    pytest.importorskip("numba")
    from hybridgait import fast

    from hybridgait.fast._registry import spec_key

    key = spec_key(model)
    if key not in fast.SUPPORTED:
        pytest.skip(f"backend='fast' has no kernels for {key} yet")


@pytest.mark.parametrize("name", sorted(CYCLES))
def test_fast_backend_reproduces_the_golden_cycle(name):
    ref = hg.load(DATA / f"{name}.json")
    model = ref.model
    _fast_or_skip(model)
    ctrl = CONTROLLERS[name](model) if name in CONTROLLERS else None
    cycle = hg.find_limit_cycle(model, ref.state, period=ref.period, backend="fast", controller=ctrl)
    assert_cycle_close(cycle, ref)
    if name in SLOW_REFERENCE:  # the reference solve is the slow test above
        return
    # Same accepted steps as the reference backend: agreement far inside the tolerance.
    scipy_cycle = hg.find_limit_cycle(model, ref.state, period=ref.period)
    np.testing.assert_allclose(cycle.state, scipy_cycle.state, rtol=0, atol=10 * hg.Tolerances().newton)
