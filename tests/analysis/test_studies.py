"""Brute-force diagrams, sweeps over executors (resumable), basins, scaling laws."""
import json
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import attractor_period, basin_of_attraction, bifurcation_diagram, sweep

pd = pytest.importorskip("pandas")


def test_diagram_periods_and_falls(simplest):
    # The basin of the simplest walker is small: walk the slope up gradually.
    values = np.r_[np.linspace(0.009, 0.0165, 8), 0.0195]
    d = bifurcation_diagram(simplest, "gamma", values, transient=80, record=8)
    # Garcia et al. 1998: period 1 below 0.0151, period 2 after it, no gait beyond ~0.019.
    assert d.period[0] == 1 and d.period[7] == 2
    assert d.status[8] in ("fell", "invalid") and d.falls.tolist() == [0.0195]
    assert d.step_time[8].size == 0 and d.message[8]
    df = d.to_dataframe()
    assert len(df) == 8 * 8 + 1 and df["status"].iloc[-1] != "completed"


def test_diagram_over_a_parameter_the_section_depends_on():
    """The rimless wheel's section is th = alpha: the last state of one value is carried
    to the next on the section (its full state would be outside the next wheel's
    domain).  Every value reaches its closed-form period-one rolling."""
    wheel = hg.RimlessWheel()
    values = [0.40, 0.38, 0.36]
    d = bifurcation_diagram(wheel, "alpha", values, transient=60, record=4)
    assert d.status == ("completed",) * 3 and d.period.tolist() == [1, 1, 1]
    for a, starts in zip(values, d.states):
        w = wheel.with_params(alpha=a)
        np.testing.assert_allclose(starts[:, 0], a, rtol=0, atol=1e-12)
        np.testing.assert_allclose(starts[:, 1], w.fixed_point_rate(), rtol=1e-6)


def test_diagram_refuses_a_bad_value_before_walking_any():
    # A value outside the parameter's range must not cost the values before it.
    with pytest.raises(ValueError, match=r"values holds 0.0, outside the range of mH"):
        bifurcation_diagram(hg.CompassGait(), "mH", [10.0, 9.0, 5.0, 0.0], transient=20, record=4)
    with pytest.raises(ValueError, match="record must be an integer >= 1"):
        bifurcation_diagram(hg.CompassGait(), "mH", [10.0], record=True)


def test_attractor_period():
    s = np.array([[0.0], [1.0], [0.0], [1.0], [0.0]])
    assert attractor_period(s, 4, 1e-9) == 2 and attractor_period(s[:2], 4, 1e-9) == 0


GRID = {"gamma": [0.03, 0.05, 0.3], "mH": [8.0, 10.0]}


@pytest.fixture(scope="module")
def table(compass):
    with ThreadPoolExecutor(1) as ex:
        return sweep(compass, GRID, executor=ex, progress=False)


def test_sweep_records_every_point(table):
    assert len(table) == 6 and set(table.columns) >= {"gamma", "mH", "exists", "stable", "status", "message",
                                                       "step_time", "speed", "spectral_radius", "mult0_re"}
    # No gait on a 0.3 rad slope: recorded, not dropped.
    far = table[table.gamma == 0.3]
    assert len(far) == 2 and not far.exists.any() and (far.status == "no_cycle").all()
    assert table[table.gamma < 0.1].stable.all()


def test_sweep_identical_on_any_executor(compass, table):
    with ProcessPoolExecutor(2) as ex:
        other = sweep(compass, GRID, executor=ex, progress=False)
    pd.testing.assert_frame_equal(table, other)


def test_sweep_resumes_from_results_file(compass, table, tmp_path):
    f = tmp_path / "sweep.jsonl"
    with ThreadPoolExecutor(1) as ex:
        sweep(compass, GRID, executor=ex, progress=False, results_file=f)
    header, *lines = f.read_text().splitlines()
    assert json.loads(header)["study"]["params"] == list(GRID)  # what the lines were computed with
    keys = [json.loads(x)["key"] for x in lines]
    # Interrupted: only the first half of the lines got written.
    f.write_text("\n".join([header] + lines[: len(lines) // 2]) + "\n")

    class Counting(ThreadPoolExecutor):
        submitted = 0

        def submit(self, *a, **k):
            Counting.submitted += 1
            return super().submit(*a, **k)

    with Counting(1) as ex:
        resumed = sweep(compass, GRID, executor=ex, progress=False, results_file=f)
    assert Counting.submitted == len([k for k in keys[len(lines) // 2:]])
    pd.testing.assert_frame_equal(table, resumed)


def test_sweep_bad_input(compass):
    with pytest.raises(ValueError, match="param must be one of"):
        sweep(compass, {"slope": [0.1]}, progress=False)
    with pytest.raises(ValueError, match="one or two"):
        sweep(compass, {"gamma": [0.1], "mH": [1.0], "m": [1.0]}, progress=False)


def test_sweep_on_dask_cluster(compass, table):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        other = sweep(compass, GRID, executor=client.get_executor(), progress=False)
    pd.testing.assert_frame_equal(table, other)


def test_basin_classifies_and_is_executor_independent(compass, compass_cycle):
    kw = dict(axes=(0, 1), span=(0.05, 0.8), n=(5, 5), steps=40)
    with ThreadPoolExecutor(1) as ex:
        b = basin_of_attraction(compass, compass_cycle, executor=ex, **kw)
    assert b.labels.shape == (5, 5) and b.labels[2, 2] == "gait"
    assert set(b.labels.ravel()) <= set(hg.analysis.BASIN_CLASSES)
    assert b.fraction("gait") > 0
    with ProcessPoolExecutor(2) as ex:
        b2 = basin_of_attraction(compass, compass_cycle, executor=ex, **kw)
    assert (b.labels == b2.labels).all() and (b.reasons == b2.reasons).all()


def test_a_basin_axis_of_one_point_is_the_cycles_own_coordinate(compass, compass_cycle):
    with ThreadPoolExecutor(1) as ex:
        b = basin_of_attraction(compass, compass_cycle, axes=(0, 1), span=(0.05, 0.05), n=(1, 3), steps=20,
                                executor=ex)
    z = compass.hybrid.section.reduce(compass_cycle.state)
    assert b.x.tolist() == [z[0]] and b.labels.shape == (3, 1) and b.labels[1, 0] == "gait"


@pytest.mark.parametrize("k", [0.5, 2.0])
def test_compass_gait_scaling_table3(compass, compass_cycle, k):
    """Goswami et al. 1996 / Roa et al. 2007 Table 3: lengths x k leave angles, and
    rates times sqrt(k), unchanged; step length x k, step time and speed x sqrt(k)."""
    big = compass.scaled(k)
    x = compass_cycle.state.copy()
    x[2:] /= np.sqrt(k)
    c = hg.find_limit_cycle(big, x)
    assert c.success
    tol = 1e-8  # a few Newton tolerances (1e-9)
    assert np.allclose(c.state[:2], compass_cycle.state[:2], atol=tol)
    assert np.allclose(c.state[2:] * np.sqrt(k), compass_cycle.state[2:], atol=tol)
    assert c.step_length == pytest.approx(k * compass_cycle.step_length, rel=tol)
    assert c.step_time == pytest.approx(np.sqrt(k) * compass_cycle.step_time, rel=tol)
    assert c.speed == pytest.approx(np.sqrt(k) * compass_cycle.speed, rel=tol)
    # Multipliers are dimensionless: unchanged.
    assert np.allclose(np.sort_complex(c.multipliers), np.sort_complex(compass_cycle.multipliers), atol=1e-8)


@pytest.mark.parametrize("k", [0.5, 2.0])
def test_kneed_walker_scaling_table3(k):
    """Table 3 for the kneed walker (Roa et al. 2007): every length times k."""
    w = hg.KneedWalker()
    c = hg.find_limit_cycle(w)
    big = w.scaled(k)
    cb = hg.find_limit_cycle(big, c.state)
    assert cb.success
    a, b = w.physical(c), big.physical(cb)
    tol = 1e-8
    assert np.allclose(b.state[:3], a.state[:3], atol=tol)  # angles unchanged
    assert np.allclose(b.state[3:] * np.sqrt(k), a.state[3:], atol=tol)  # rates / sqrt(k)
    assert b.step_length == pytest.approx(k * a.step_length, rel=tol)
    assert b.step_time == pytest.approx(np.sqrt(k) * a.step_time, rel=tol)
    assert b.speed == pytest.approx(np.sqrt(k) * a.speed, rel=tol)


def test_kneed_walker_jacobian_through_knee_strike_and_locked_phase():
    """Two phases, a reduced (embed/restrict) locked phase, two impacts: the exact
    Jacobian is the limit of central differences (Richardson-extrapolated)."""
    from hybridgait.analysis import section_map, section_map_jacobian

    w = hg.KneedWalker()
    c = hg.find_limit_cycle(w)
    z = w.hybrid.section.reduce(c.state)
    fine = hg.Tolerances(rtol=1e-13, atol=1e-14)
    _, J, _ = section_map_jacobian(w, z, tol=fine)

    def central(h):
        cols = []
        for j in range(z.size):
            e = np.zeros(z.size)
            e[j] = h
            cols.append((section_map(w, z + e, tol=fine)[0] - section_map(w, z - e, tol=fine)[0]) / (2 * h))
        return np.column_stack(cols)

    R = (4 * central(1e-4) - central(2e-4)) / 3
    assert np.max(np.abs(R - J)) < 1e-8


def test_sweep_refuses_a_results_file_of_another_grid_and_bad_input_early(tmp_path):
    """A results file holding lines this sweep does not have (a larger grid, the other
    continuation setting) is refused rather than mixed into the table; grid values
    outside a parameter's range, a bad period or worker count and a missing directory
    raise before any computation."""
    w = hg.CompassGait()
    ex = ThreadPoolExecutor(1)
    f = tmp_path / "lines.jsonl"
    full = sweep(w, {"gamma": [0.03, 0.04, 0.05, 0.06]}, continuation=False, executor=ex,
                 results_file=f, progress=False)
    assert len(full) == 4
    for kw in (dict(params={"gamma": [0.03, 0.04]}, continuation=False),
               dict(params={"gamma": [0.03, 0.04, 0.05, 0.06]}, continuation=True)):
        with pytest.raises(ValueError, match="another sweep"):
            sweep(w, executor=ex, results_file=f, progress=False, **kw)
    again = sweep(w, {"gamma": [0.03, 0.04, 0.05, 0.06]}, continuation=False, executor=ex,
                  results_file=f, progress=False)
    assert again.equals(full)
    for kw, match in ((dict(params={"gamma": [0.05, 5.0]}), "outside the range of gamma"),
                      (dict(params={"gamma": ["a"]}), "finite numbers"),
                      (dict(params={"gamma": [0.05]}, period=0), "period"),
                      (dict(params={"gamma": [0.05]}, max_workers=0), "max_workers"),
                      (dict(params={"gamma": [0.05]}, tol=1e-8), "Tolerances")):
        with pytest.raises(ValueError, match=match):
            sweep(w, executor=ex, progress=False, **kw)
    with pytest.raises(FileNotFoundError, match="directory"):
        sweep(w, {"gamma": [0.05]}, results_file=tmp_path / "missing" / "x.jsonl", progress=False)
    ex.shutdown()


def test_sweep_rows_for_points_the_model_refuses_and_valid_2d_combinations():
    """A closed loop the plant cannot walk (a commanded step out of reach) is an
    "invalid" row, not an exception ending the sweep; a 2-D grid value valid with some
    value of the other axis is accepted (each combination is then a row)."""
    from hybridgait.control import TwistingWalkingController

    ex = ThreadPoolExecutor(1)
    robot = hg.Biped7()
    df = sweep(robot, {"step_length": [1.2, 1.3]}, controller=TwistingWalkingController(robot),
               continuation=False, executor=ex, progress=False)
    assert not df["exists"].any() and all("out of reach" in m for m in df["message"])
    # l = 0.45 is valid with a1 = 0.3 though not with the base a1 = 0.5
    w = hg.AsymmetricCompassGait(a1=0.5, a2=0.3)
    with pytest.raises(ValueError):
        w.with_params(l=0.45)
    df = sweep(w, {"a1": [0.3, 0.4], "l": [0.45, 1.0]}, continuation=False, executor=ex, progress=False)
    assert len(df) == 4 and df["exists"].sum() >= 3
    ex.shutdown()


def test_sweep_with_energetics(compass, table, tmp_path):
    """energetics=True adds one period's energy budget per point: on these passive gaits
    the cost of transport is sin(gamma) (the slope pays for the impact), NaN where no
    gait exists; the other columns are the plain sweep's.  A results file of the plain
    sweep is refused (its rows lack the columns)."""
    from hybridgait.analysis.sweep import ENERGY_COLUMNS

    f = tmp_path / "energy.jsonl"
    with ThreadPoolExecutor(1) as ex:
        t = sweep(compass, GRID, executor=ex, progress=False, energetics=True, results_file=f)
    assert set(ENERGY_COLUMNS) <= set(t.columns)
    pd.testing.assert_frame_equal(t.drop(columns=list(ENERGY_COLUMNS)), table)
    ok = t[t.exists]
    np.testing.assert_allclose(ok.cost_of_transport, np.sin(ok.gamma), rtol=1e-8)
    np.testing.assert_allclose(ok.impact_loss, ok.step_length * np.sin(ok.gamma) * (ok.mH + 2 * compass.m)
                               * compass.g, rtol=1e-8)
    assert (ok.actuator_work == 0).all() and t[~t.exists].cost_of_transport.isna().all()
    plain = tmp_path / "plain.jsonl"
    with ThreadPoolExecutor(1) as ex:
        sweep(compass, GRID, executor=ex, progress=False, results_file=plain)
        with pytest.raises(ValueError, match="energetics=False"):
            sweep(compass, GRID, executor=ex, progress=False, results_file=plain, energetics=True)
        with pytest.raises(ValueError, match="energetics must be True or False"):
            sweep(compass, GRID, executor=ex, progress=False, energetics="yes")
