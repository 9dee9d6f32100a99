"""Sweeps and continuation never lose finished work, and repeat themselves exactly.

tests/analysis/test_studies.py checks a 2-D compass-gait sweep on a thread pool, a process
pool and Dask, and a resume after half the lines.  Here: failed points with their reason
on a model with a closed-form existence boundary (the rimless wheel), bit-identical tables
over executors, worker counts and repeats in both sweep modes, a results file cut in the
middle of a line (a killed run), a results file of another sweep, and continuation that
stops where the gait ceases to exist, repeats bit for bit and resumes from a saved branch.
"""
import json
import math
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from scipy.optimize import brentq

import hybridgait as hg
from hybridgait.analysis import continue_cycles, sweep

pd = pytest.importorskip("pandas")

WHEEL = hg.RimlessWheel()
GRID = {"gamma": [0.04, 0.06, 0.07, 0.08, 0.1, 0.12], "alpha": [0.35, WHEEL.alpha, 0.45]}


def existence_boundary(alpha):
    """Smallest slope at which the rimless wheel has a rolling gait (closed form: it must
    get over the top, ``w+^2 / 2 > (g / l) (1 - cos(alpha - gamma))``)."""
    def margin(gamma):
        w = WHEEL.with_params(alpha=alpha, gamma=gamma)
        a, c = alpha, math.cos(2 * alpha)
        w_plus2 = c * c * 4 * (w.g / w.l) * math.sin(a) * math.sin(gamma) / (1 - c * c)
        return 0.5 * w_plus2 - (w.g / w.l) * (1 - math.cos(a - gamma))
    return brentq(margin, 1e-6, alpha)


def run(executor, **kw):
    with executor as ex:
        return sweep(WHEEL, GRID, executor=ex, progress=False, **kw)


@pytest.fixture(scope="module")
def table():
    return run(ThreadPoolExecutor(1))


def test_every_point_is_recorded_and_failures_say_why(table):
    assert len(table) == 18
    for _, r in table.iterrows():
        gait = r.gamma > existence_boundary(r.alpha)
        assert r.exists == gait, (r.gamma, r.alpha, r.message)
        if gait:
            w = WHEEL.with_params(alpha=r.alpha, gamma=r.gamma)
            # The closed form, to a few Newton tolerances.
            assert r.dth == pytest.approx(w.fixed_point_rate(), abs=10 * hg.Tolerances().newton)
            assert r.mult0_re == pytest.approx(math.cos(2 * r.alpha) ** 2, abs=1e-9)
        else:
            assert r.status == "no_cycle" and r.message and math.isnan(r.step_time)


@pytest.mark.parametrize("make", [lambda: ThreadPoolExecutor(1), lambda: ThreadPoolExecutor(3),
                                  lambda: ProcessPoolExecutor(2)],
                         ids=["threads-1", "threads-3", "processes-2"])
def test_tables_are_bit_identical_over_executors_workers_and_repeats(table, make):
    pd.testing.assert_frame_equal(table, run(make()), check_exact=True)


def test_independent_points_are_bit_identical_over_executors(table):
    a = run(ThreadPoolExecutor(1), continuation=False)
    b = run(ProcessPoolExecutor(2), continuation=False)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    # Without continuation each point starts from the default guess (the closed form
    # here), so the existing gaits are the same as with it, to Newton's tolerance.
    ref = table
    assert (a.exists == ref.exists).all()
    np.testing.assert_allclose(a.dth[a.exists], ref.dth[ref.exists], atol=10 * hg.Tolerances().newton)


class Counting(ThreadPoolExecutor):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.submitted = 0

    def submit(self, *a, **k):
        self.submitted += 1
        return super().submit(*a, **k)


def test_a_run_killed_in_the_middle_of_a_line_resumes(table, tmp_path):
    """A process killed while appending leaves a partial last line: the finished lines
    are kept and only the missing ones run again."""
    f = tmp_path / "sweep.jsonl"
    run(ThreadPoolExecutor(1), results_file=f)
    lines = f.read_text().splitlines()
    keep = len(lines) // 2
    f.write_text("\n".join(lines[:keep]) + "\n" + lines[keep][: len(lines[keep]) // 2])
    ex = Counting(1)
    resumed = run(ex, results_file=f)
    assert ex.submitted == len(lines) - keep
    pd.testing.assert_frame_equal(table, resumed, check_exact=True)
    # The file is whole again: a second resume runs nothing.
    assert all(json.loads(x) for x in f.read_text().splitlines() if x.strip())
    ex = Counting(1)
    pd.testing.assert_frame_equal(table, run(ex, results_file=f), check_exact=True)
    assert ex.submitted == 0


def test_a_results_file_of_another_sweep_is_refused(tmp_path):
    """Lines are keyed by their place in the grid ("down", "line3_up"): reusing a file
    written for other values would silently mix two studies."""
    f = tmp_path / "sweep.jsonl"
    with ThreadPoolExecutor(1) as ex:
        sweep(WHEEL, {"gamma": [0.08, 0.1]}, executor=ex, progress=False, results_file=f)
        with pytest.raises(ValueError, match="results_file"):
            sweep(WHEEL, {"gamma": [0.08, 0.12]}, executor=ex, progress=False, results_file=f)


def test_a_results_file_of_another_study_is_refused(tmp_path):
    """The same grid on another model, period, tolerance or start: the lines' keys and
    grid values match, so only the file's study header tells the studies apart; the
    refusal names what differs, and the file is left as it was."""
    f = tmp_path / "sweep.jsonl"
    grid = {"gamma": [0.08, 0.1]}
    with ThreadPoolExecutor(1) as ex:
        first = sweep(WHEEL, grid, executor=ex, progress=False, results_file=f)
        stored = f.read_text()
        cycle = hg.find_limit_cycle(WHEEL)
        other_start = hg.find_limit_cycle(WHEEL.with_params(gamma=0.11))  # another seed state
        for kw, what in ((dict(model=WHEEL.with_params(alpha=0.45)), "model"),
                         (dict(period=2), "period"),
                         (dict(tol=hg.Tolerances(rtol=1e-9, atol=1e-11)), "tol"),
                         (dict(start=other_start.state), "seed")):
            model = kw.pop("model", WHEEL)
            with pytest.raises(ValueError, match=rf"another sweep: its [a-z, ]*\b{what}\b[a-z, ]* differ"):
                sweep(model, grid, executor=ex, progress=False, results_file=f, **kw)
            assert f.read_text() == stored
        # The same study, from its own start gait given explicitly: resumed, nothing new.
        again = sweep(WHEEL, grid, start=cycle, executor=ex, progress=False, results_file=f)
    pd.testing.assert_frame_equal(first, again, check_exact=True)
    assert f.read_text() == stored


def test_the_study_header_compares_values_not_reprs(tmp_path):
    """The same study written with numpy scalars (``np.float64``) resumes: the header
    describes objects by their values.  A lambda setter cannot be told from another
    lambda: resuming with one warns."""
    f = tmp_path / "sweep.jsonl"
    grid = {"gamma": [0.08, 0.1]}
    same = WHEEL.with_params(alpha=np.float64(WHEEL.alpha))
    tol = hg.Tolerances(rtol=np.float64(1e-10), atol=1e-12)
    with ThreadPoolExecutor(1) as ex:
        first = sweep(WHEEL, grid, tol=hg.Tolerances(rtol=1e-10, atol=1e-12), executor=ex, progress=False,
                      results_file=f)
        counting = Counting(1)
        again = sweep(same, grid, tol=tol, executor=counting, progress=False, results_file=f)
        assert counting.submitted == 0
        pd.testing.assert_frame_equal(first, again, check_exact=True)
        g = tmp_path / "lambda.jsonl"
        setter = lambda m, v: m.with_params(**v)  # noqa: E731
        sweep(WHEEL, grid, setter=setter, executor=ex, progress=False, results_file=g)
        with pytest.warns(UserWarning, match="a lambda, a local function or an object without public state"):
            sweep(WHEEL, grid, setter=setter, executor=ex, progress=False, results_file=g)


def test_the_study_header_tells_partial_setters_apart_and_has_a_layout_version(tmp_path):
    """A ``functools.partial`` setter is described by its function and arguments (the
    same grid with another bound argument is another study); a header of another
    layout is not compared: the resume warns and checks the grid values only."""
    import functools

    def with_alpha(m, v, alpha=WHEEL.alpha):
        return m.with_params(alpha=alpha, **v)

    f = tmp_path / "sweep.jsonl"
    grid = {"gamma": [0.08, 0.1]}
    with ThreadPoolExecutor(1) as ex:
        first = sweep(WHEEL, grid, setter=functools.partial(with_alpha, alpha=0.39), executor=ex, progress=False,
                      results_file=f)
        with pytest.raises(ValueError, match="its setter differ"):
            sweep(WHEEL, grid, setter=functools.partial(with_alpha, alpha=0.45), executor=ex, progress=False,
                  results_file=f)
        header, *lines = f.read_text().splitlines()
        old = json.loads(header)
        old["study"]["version"] = 1
        f.write_text("\n".join([json.dumps(old)] + lines) + "\n")
        with pytest.warns(UserWarning, match="another layout"):
            again = sweep(WHEEL, grid, setter=functools.partial(with_alpha, alpha=0.39), executor=ex,
                          progress=False, results_file=f)
    pd.testing.assert_frame_equal(first, again, check_exact=True)


def test_a_refused_file_keeps_its_partial_last_line(tmp_path):
    """A file of another study whose last line is partial (its sweep still appending,
    or killed) is refused before anything is cut from it."""
    f = tmp_path / "sweep.jsonl"
    grid = {"gamma": [0.08, 0.1]}
    with ThreadPoolExecutor(1) as ex:
        sweep(WHEEL, grid, executor=ex, progress=False, results_file=f)
        cut = f.read_text()[:-20]  # the last record, partly written
        f.write_text(cut)
        with pytest.raises(ValueError, match="another sweep: its model"):
            sweep(WHEEL.with_params(alpha=0.45), grid, executor=ex, progress=False, results_file=f)
    assert f.read_text() == cut


def test_a_results_file_without_a_study_header_resumes_with_a_warning(tmp_path):
    """A file written before the study header existed: its lines are still used (only
    their grid values can be checked), and the user is told."""
    f = tmp_path / "sweep.jsonl"
    grid = {"gamma": [0.08, 0.1]}
    with ThreadPoolExecutor(1) as ex:
        first = sweep(WHEEL, grid, executor=ex, progress=False, results_file=f)
        f.write_text("\n".join(f.read_text().splitlines()[1:]) + "\n")
        counting = Counting(1)
        with pytest.warns(UserWarning, match="no study header"):
            again = sweep(WHEEL, grid, executor=counting, progress=False, results_file=f)
    assert counting.submitted == 0
    pd.testing.assert_frame_equal(first, again, check_exact=True)


@pytest.mark.parametrize("text", ["my notes\nimportant last line", "one line of notes, no newline"])
def test_a_file_that_is_not_a_results_file_is_refused_untouched(tmp_path, text):
    """A wrong path must not cost the file anything: neither its last line (a partial
    last line is cut only when the sweep appends, after every check) nor, for a file of
    one line, all of it."""
    f = tmp_path / "notes.txt"
    f.write_text(text)
    with pytest.raises(ValueError, match="line 1 is not a sweep record"):
        sweep(WHEEL, {"gamma": [0.08]}, executor=ThreadPoolExecutor(1), progress=False, results_file=f)
    assert f.read_text() == text


def test_a_corrupt_line_inside_the_file_is_an_error_not_a_silent_skip(tmp_path):
    f = tmp_path / "sweep.jsonl"
    with ThreadPoolExecutor(1) as ex:
        sweep(WHEEL, {"gamma": [0.08, 0.1]}, executor=ex, progress=False, results_file=f)
        lines = f.read_text().splitlines()
        f.write_text("{not json\n" + "\n".join(lines) + "\n")
        with pytest.raises(ValueError, match="line 1"):
            sweep(WHEEL, {"gamma": [0.08, 0.1]}, executor=ex, progress=False, results_file=f)


# -- continuation ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def wheel_branch():
    start = hg.find_limit_cycle(WHEEL)
    return start, continue_cycles(WHEEL, "gamma", start=start, stop=0.0, step=0.01)


def test_continuation_keeps_every_point_up_to_where_the_gait_ceases(wheel_branch):
    _, b = wheel_branch
    g_star = existence_boundary(WHEEL.alpha)
    assert not b.success and b.status == "step_too_small" and "ceases to exist" in b.message
    assert len(b) > 3 and np.all(np.diff(b.values) < 0)
    assert all(c.success for c in b.cycles)
    # It stops just above the boundary, within a few of the smallest steps (1e-5 here).
    assert 0 < b.values[-1] - g_star < 1e-3
    for v, c in zip(b.values, b.cycles):
        assert c.state[1] == pytest.approx(WHEEL.with_params(gamma=v).fixed_point_rate(), abs=1e-8)


def test_continuation_repeats_bit_for_bit(wheel_branch):
    start, b = wheel_branch
    again = continue_cycles(WHEEL, "gamma", start=start, stop=0.0, step=0.01)
    np.testing.assert_array_equal(b.values, again.values)
    np.testing.assert_array_equal(b.states, again.states)
    np.testing.assert_array_equal(b.multipliers, again.multipliers)
    assert b.status == again.status


def test_an_interrupted_branch_resumes_from_its_saved_file(simplest, simplest_cycle, tmp_path):
    """A branch saved with hybridgait.save is the checkpoint: continuing from its last
    cycle (loaded from disk, bit-identical) reaches the stop, and its points agree with
    an uninterrupted run to Newton's tolerance (the arclength steps differ)."""
    first = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.011, step=5e-4, detect=False)
    path = tmp_path / "branch.json"
    hg.save(first, path)
    loaded = hg.load(path)
    np.testing.assert_array_equal(loaded.states, first.states)
    np.testing.assert_array_equal(loaded.values, first.values)
    last = loaded.cycles[-1]
    rest = continue_cycles(simplest.with_params(gamma=float(loaded.values[-1])), "gamma", start=last,
                           stop=0.013, step=5e-4, detect=False)
    assert rest.success and rest.values[-1] == pytest.approx(0.013, abs=1e-15)
    np.testing.assert_array_equal(rest.states[0], last.state)
    whole = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.013, step=5e-4, detect=False)
    ref = hg.find_limit_cycle(simplest.with_params(gamma=0.013), whole.states[-1])
    np.testing.assert_allclose(rest.states[-1], ref.state, atol=10 * hg.Tolerances().newton)
