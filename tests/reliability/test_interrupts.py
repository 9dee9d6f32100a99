"""Ctrl-C on a long analysis returns what was finished, marked as interrupted (the
standard: nothing is lost).  The interrupt is raised from inside the computation, where
a user's Ctrl-C lands: in a setter, or in a walk of a worker thread."""
import numpy as np

from hybridgait.analysis import basin_of_attraction, bifurcation_diagram, continue_cycles, sweep


class InterruptAfter:
    """A plain ``gamma`` setter that raises KeyboardInterrupt from its ``n``-th call on
    (only at that call with ``once``)."""

    def __init__(self, n, once=False):
        self.n, self.once, self.calls = n, once, 0

    def __call__(self, model, values):
        self.calls += 1
        if self.calls == self.n or (self.calls > self.n and not self.once):
            raise KeyboardInterrupt
        return model.with_params(**values)


def test_interrupted_continuation_keeps_its_points(simplest, simplest_cycle):
    full = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.0105, step=5e-4)
    b = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.0105, step=5e-4,
                        setter=InterruptAfter(12))
    assert b.status == "interrupted" and not b.success and "interrupted" in b.message
    assert 1 <= len(b) < len(full) and len(b.cycles) == len(b.values)
    assert all(c.success for c in b.cycles) and b.bifurcations == ()
    np.testing.assert_allclose(b.values, full.values[:len(b)])


def test_interrupted_diagram_keeps_the_finished_values(simplest):
    values = np.linspace(0.009, 0.010, 6)
    # The first six calls are the range checks of every value, before any is walked.
    d = bifurcation_diagram(simplest, "gamma", values, transient=10, record=4,
                            setter=InterruptAfter(6 + 5))
    assert d.interrupted and 1 <= len(d.values) < 6
    np.testing.assert_array_equal(d.values, values[:len(d.values)])
    assert len(d.status) == len(d.period) == len(d.step_time) == len(d.values)
    assert not bifurcation_diagram(simplest, "gamma", values[:2], transient=10, record=4).interrupted


def test_interrupted_sweep_returns_the_finished_lines_and_drops_the_rest(compass):
    """On the caller's executor too: the lines not started are cancelled (the command
    line's executor waited for every queued line after a Ctrl-C)."""
    from concurrent.futures import ThreadPoolExecutor

    values = [0.03, 0.035, 0.04, 0.045, 0.05, 0.055, 0.06]
    setter = InterruptAfter(12, once=True)  # later lines would run normally
    ex = ThreadPoolExecutor(1)
    df = sweep(compass, {"gamma": values}, continuation=False, executor=ex, progress=False,
               setter=setter)
    calls = setter.calls
    ex.shutdown(wait=True)
    assert df.attrs["interrupted"] and 0 < len(df) < len(values)
    assert set(df["gamma"]) <= set(values)
    assert setter.calls == calls  # nothing ran after the interrupt


def test_interrupted_basin_labels_the_rest(compass, compass_cycle, interrupt_after):
    from concurrent.futures import ThreadPoolExecutor

    from hybridgait.analysis import basin as basin_module

    interrupt_after(basin_module, "simulate", 7)
    with ThreadPoolExecutor(1) as ex:
        b = basin_of_attraction(compass, compass_cycle, n=(4, 4), steps=5, chunk=4, executor=ex)
    counts = b.counts()
    assert b.interrupted and counts["interrupted"] == 12 and sum(counts.values()) == 16
    assert np.all(b.labels.ravel()[:4] != "interrupted")
