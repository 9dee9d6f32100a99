"""``sweep`` on the 7-link biped's closed loop (``controller=``): gait parameters of the
controller and parameters of the plant, on threads and processes."""
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import closed_loop_guess, sweep
from hybridgait.control import PAPER_GAINS, TwistingWalkingController

pytest.importorskip("numba")

# newton 1e-7: the stiff loop's residual floor at rtol 1e-9 is about 1e-9 (docs/biped7.md,
# the setting of examples/biped7_poincare.py).
TOL = hg.Tolerances(rtol=1e-9, atol=1e-10, newton=1e-7)
ROBOT = hg.Biped7()
CTRL = TwistingWalkingController(ROBOT)
STATE = list(ROBOT.state_names)


def _residual(model, controller, x):
    r = hg.step_map(model, x, controller=controller, tol=TOL, backend="fast")
    assert r.success, r.message
    return float(np.max(np.abs(r.state - x)))


@pytest.fixture(scope="module")
def table():
    with ThreadPoolExecutor(2) as ex:
        return sweep(ROBOT, {"m3": [20.0, 21.0], "step_length": [0.15, 0.155]}, controller=CTRL, tol=TOL,
                     backend="fast", executor=ex, progress=False)


def test_every_point_is_a_cycle_of_its_own_closed_loop(table):
    """Each row's state is a fixed point of a plant and controller built from scratch
    for that row (the exact-model controller follows the plant)."""
    assert len(table) == 4 and table["exists"].all() and table["stable"].all()
    for _, row in table.iterrows():
        plant = hg.Biped7(m3=row["m3"])
        ctrl = TwistingWalkingController(plant, step_length=row["step_length"])
        x = row[STATE].to_numpy(float)
        assert _residual(plant, ctrl, x) < 1e-8
        # The outputs have converged by touchdown: it lands at the commanded length;
        # the walked length is the suffixed column, the swept one keeps the grid value.
        assert row["step_length_cycle"] == pytest.approx(row["step_length"], abs=1e-6)
    assert sorted(set(table["step_length"])) == [0.15, 0.155]


def test_processes_give_the_same_table(table):
    """The controller is sent to worker processes; lines do not depend on the executor."""
    with ProcessPoolExecutor(2) as ex:
        again = sweep(ROBOT, {"m3": [20.0, 21.0], "step_length": [0.15, 0.155]}, controller=CTRL, tol=TOL,
                      backend="fast", executor=ex, progress=False)
    cols = ["m3", "step_length", "step_time"] + STATE
    np.testing.assert_array_equal(again[cols].to_numpy(float), table[cols].to_numpy(float))


def test_without_continuation_each_point_starts_from_the_rest_pose():
    df = sweep(ROBOT, {"hip_ratio": [0.68, 0.7]}, controller=CTRL, tol=TOL, backend="fast",
               continuation=False, executor=ThreadPoolExecutor(1), progress=False)
    assert df["exists"].all()
    x = closed_loop_guess(ROBOT, CTRL, tol=TOL, backend="fast")
    lc = hg.find_limit_cycle(ROBOT, x, controller=CTRL, tol=TOL, backend="fast")
    row = df[df["hip_ratio"] == 0.7].iloc[0]
    np.testing.assert_allclose(row[STATE].to_numpy(float), lc.state, atol=1e-9)


def test_closed_loop_sweep_parameters_are_checked():
    with pytest.raises(ValueError, match="gait parameters .* or a parameter of the plant"):
        sweep(ROBOT, {"gains": [1.0]}, controller=CTRL, progress=False)
    with pytest.raises(ValueError, match="setter"):
        sweep(ROBOT, {"step_length": [0.15]}, controller=CTRL, setter=lambda m, v: m, progress=False)


def test_a_sweep_in_the_commanded_step_length_resumes(tmp_path):
    """The swept column keeps the grid values (the walked length has its own column),
    so a results file is read back as the same lines."""
    path = tmp_path / "sweep.jsonl"
    kw = dict(controller=CTRL, tol=TOL, backend="fast", executor=ThreadPoolExecutor(1), progress=False,
              results_file=path)
    first = sweep(ROBOT, {"step_length": [0.15, 0.152]}, **kw)
    assert first["exists"].all() and path.read_text().count("\n") == 3  # the study header, two lines
    again = sweep(ROBOT, {"step_length": [0.15, 0.152]}, **kw)
    assert again.equals(first) and path.read_text().count("\n") == 3


def test_a_sweep_in_the_laws_exponent_and_one_outputs_gain():
    """``alpha`` of eq. (20), a scalar parameter of the law, and ``k1[5]``, one
    component of a per-output gain (both through ``with_law_params``)."""
    df = sweep(ROBOT, {"alpha": [0.7, 0.72], "k1[5]": [25.0, 30.0]}, controller=CTRL, tol=TOL,
               backend="fast", executor=ThreadPoolExecutor(1), progress=False)
    assert df["exists"].all() and list(df["alpha"]) == [0.7, 0.7, 0.72, 0.72]
    assert list(df["k1[5]"]) == [25.0, 30.0, 25.0, 30.0]
    for _, row in df.iterrows():
        k1 = PAPER_GAINS[:5] + (row["k1[5]"],)
        ctrl = TwistingWalkingController(ROBOT, alpha=row["alpha"], gains=(k1, PAPER_GAINS))
        assert _residual(ROBOT, ctrl, row[STATE].to_numpy(float)) < 1e-8
