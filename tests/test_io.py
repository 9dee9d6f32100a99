"""Results on disk: every result round-trips through JSON, NPZ and HDF5 exactly."""
import dataclasses
import json
import pickle

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.io import from_json, to_json

try:
    import h5py
except ImportError:  # h5py is in the test extra; without it the HDF5 cases are skipped
    h5py = None

needs_h5py = pytest.mark.skipif(h5py is None, reason="h5py not installed (pip install 'hybridgait[io]')")
H5 = pytest.param(".h5", marks=needs_h5py)
SUFFIXES = [".json", ".npz", H5, pytest.param(".hdf5", marks=needs_h5py)]


def same(a, b, path="obj"):
    """Structural equality, NaN equal to NaN, arrays by value and dtype."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, path
        if a.dtype.kind in "fc":
            np.testing.assert_array_equal(a, b, err_msg=path)
        else:
            assert np.array_equal(a, b), path
    elif isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), path
    else:
        assert a == b and type(a) is type(b), path


@pytest.fixture(scope="module")
def traj(compass_cycle, compass):
    return hg.simulate(compass, compass_cycle.state, steps=2, max_step=0.05)


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_cycle_round_trip_knows_its_model(compass_cycle, tmp_path, suffix):
    path = hg.save(compass_cycle, tmp_path / f"cycle{suffix}")
    back = hg.load(path)
    same(compass_cycle, back)
    # The model comes back as the same class with the same parameters.
    assert type(back.model) is hg.CompassGait and back.model == compass_cycle.model
    assert back.multipliers.dtype == np.complex128
    # ... and is usable: the loaded state is still a fixed point of the loaded model.
    r = hg.step_map(back.model, back.state)
    np.testing.assert_allclose(r.state, back.state, atol=1e-8)


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_trajectory_round_trip(traj, tmp_path, suffix):
    back = hg.load(hg.save(traj, tmp_path / f"traj{suffix}"))
    same(traj, back)
    assert back.model == traj.model


def test_failed_results_keep_nan_and_stay_standard_json(compass, tmp_path):
    bad = hg.step_map(compass, [0.3, -0.3, 5.0, 0.0])  # thrown backward: a fall
    assert not bad.success
    text = to_json(bad)
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    same(bad, from_json(text))
    cyc = hg.find_limit_cycle(compass, [0.3, -0.3, 5.0, 0.0])
    same(cyc, hg.load(hg.save(cyc, tmp_path / "failed.json")))


def test_branch_and_sweep_round_trip(simplest, simplest_cycle, tmp_path):
    pytest.importorskip("pandas")
    from hybridgait.analysis import continue_cycles, sweep

    branch = continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.011, step=0.001,
                             max_points=4, detect=False)
    assert len(branch) >= 2
    suffixes = (".json", ".npz") + ((".h5",) if h5py is not None else ())
    for suffix in suffixes:
        back = hg.load(hg.save(branch, tmp_path / f"branch{suffix}"))
        same(branch, back)
        assert isinstance(back.model, hg.SimplestWalker)
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1) as ex:
        table = sweep(simplest, {"gamma": [0.008, 0.009]}, start=simplest_cycle, executor=ex,
                      progress=False)
    for suffix in suffixes:
        back = hg.load(hg.save(table, tmp_path / f"sweep{suffix}"))
        assert list(back.columns) == list(table.columns)
        assert back.attrs == table.attrs
        for c in table.columns:
            np.testing.assert_array_equal(back[c].to_numpy(), table[c].to_numpy())


@pytest.fixture(scope="module")
def diagram(simplest):
    from hybridgait.analysis import bifurcation_diagram

    return bifurcation_diagram(simplest, "gamma", [0.009, 0.016], transient=20, record=4)


@pytest.fixture(scope="module")
def basin(compass, compass_cycle):
    from concurrent.futures import ThreadPoolExecutor

    from hybridgait.analysis import basin_of_attraction

    with ThreadPoolExecutor(1) as ex:
        return basin_of_attraction(compass, compass_cycle, n=(3, 3), steps=15, executor=ex)


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_step_bifurcation_diagram_basin_and_model_round_trip(compass, compass_cycle, diagram, basin,
                                                             tmp_path, suffix):
    from hybridgait.analysis import Bifurcation

    step = hg.step_map(compass, compass_cycle.state)
    bif = Bifurcation(kind="fold", value=0.05, cycle=compass_cycle, index=3, test=1e-12,
                      bracket=np.nan)
    objs = {"step": step, "bifurcation": bif, "diagram": diagram, "basin": basin,
            "compass": compass, "kneed": hg.KneedWalker(gamma=0.06)}
    for name, obj in objs.items():
        back = hg.load(hg.save(obj, tmp_path / f"{name}{suffix}"))
        same(obj, back, name)
    assert hg.load(tmp_path / f"basin{suffix}").labels.dtype.kind == "U"


@needs_h5py
def test_hdf5_layout_is_plain_datasets_and_a_json_attribute(traj, tmp_path):
    path = hg.save(traj, tmp_path / "traj.h5", metadata={"purpose": "layout"})
    with h5py.File(path, "r") as f:
        doc = json.loads(f.attrs["hybridgait"])
        assert doc["format"] == "hybridgait" and doc["type"] == "Trajectory"
        assert doc["purpose"] == "layout"
        assert doc["data"]["fields"]["model"]["__type__"].endswith(":CompassGait")
        t = doc["data"]["fields"]["t"]["__dataset__"]
        ds = f["arrays"][t]
        np.testing.assert_array_equal(ds[()], traj.t)
        assert ds.compression == ("gzip" if traj.t.nbytes >= 4096 else None)
        # Every dataset is a plain numeric or byte-string array: no pickled objects.
        for k in f["arrays"]:
            assert f["arrays"][k].dtype.kind in "biufcS", k
    _, meta = hg.load(path, with_metadata=True)
    assert meta["purpose"] == "layout"


def test_hdf5_without_h5py_names_the_extra(compass_cycle, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "h5py", None)
    with pytest.raises(ImportError, match=r"hybridgait\[io\]"):
        hg.save(compass_cycle, tmp_path / "c.h5")
    (tmp_path / "c.hdf5").write_bytes(b"")
    with pytest.raises(ImportError, match=r"hybridgait\[io\]"):
        hg.load(tmp_path / "c.hdf5")
    assert not (tmp_path / "c.h5").exists()


@needs_h5py
def test_bad_hdf5_files(tmp_path):
    (tmp_path / "x.h5").write_text("not hdf5")
    with pytest.raises(ValueError, match="not a readable HDF5 file"):
        hg.load(tmp_path / "x.h5")
    with h5py.File(tmp_path / "y.h5", "w") as f:
        f["z"] = np.zeros(3)
    with pytest.raises(ValueError, match="not a hybridgait file"):
        hg.load(tmp_path / "y.h5")


def test_metadata_and_header(compass_cycle, tmp_path):
    path = hg.save(compass_cycle, tmp_path / "c.json", metadata={"purpose": "test"})
    obj, meta = hg.load(path, with_metadata=True)
    assert meta["format"] == "hybridgait" and meta["type"] == "LimitCycle"
    assert meta["purpose"] == "test" and meta["hybridgait_version"] == hg.__version__


def test_bad_paths_and_files(compass_cycle, tmp_path):
    with pytest.raises(ValueError, match="must end in one of"):
        hg.save(compass_cycle, tmp_path / "c.pkl")
    with pytest.raises(FileNotFoundError):
        hg.load(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text('{"a": 1}')
    with pytest.raises(ValueError, match="not a hybridgait file"):
        hg.load(tmp_path / "x.json")
    (tmp_path / "y.json").write_text("not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        hg.load(tmp_path / "y.json")
    with pytest.raises(TypeError, match="not supported"):
        hg.save(object(), tmp_path / "o.json")


def test_models_pickle_without_their_cached_system(compass_cycle):
    # The cached hybrid system (closures) is dropped, so cycles go through process pools.
    m = compass_cycle.model
    _ = m.hybrid
    back = pickle.loads(pickle.dumps(compass_cycle))
    same(compass_cycle, back)
    assert "hybrid" not in back.model.__dict__
    assert back.model.hybrid.section.dim == 3


def test_save_refuses_a_missing_directory_and_respects_the_umask(tmp_path, compass_cycle):
    import os
    import stat

    with pytest.raises(FileNotFoundError, match="does not exist"):
        hg.save(compass_cycle, tmp_path / "typo" / "cycle.json")
    assert not (tmp_path / "typo").exists()
    old = os.umask(0o022)
    try:
        path = hg.save(compass_cycle, tmp_path / "cycle.json")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o644
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_damaged_or_foreign_files_are_clear_errors(tmp_path):
    """A file with missing fields, a non-integer version, a foreign type or no data is a
    one-line ValueError (it was a TypeError, or an import of whatever module the file
    named); metadata cannot replace the header's own items."""
    import json

    cycle = hg.find_limit_cycle(hg.SimplestWalker(gamma=0.009))
    good = tmp_path / "c.json"
    hg.save(cycle, good)
    doc = json.loads(good.read_text())

    def write(d):
        p = tmp_path / "bad.json"
        p.write_text(json.dumps(d))
        return p

    broken = json.loads(json.dumps(doc))
    broken["data"]["fields"] = {k: v for k, v in list(broken["data"]["fields"].items())[:2]}
    foreign = json.loads(json.dumps(doc))
    foreign["data"] = {"__type__": "this:s", "fields": {}}
    imported = json.loads(json.dumps(doc))
    imported["data"] = {"__type__": "collections:OrderedDict", "fields": {}}
    cases = [(broken, "incomplete"), (dict(doc, format_version="2"), "format version"),
             (foreign, "import 'this' first"), (imported, "not a dataclass"),
             ({k: v for k, v in doc.items() if k != "data"}, "data")]
    for d, match in cases:
        with pytest.raises(ValueError, match=match):
            hg.load(write(d))
    for meta, match in (({"format": "mine"}, "reserved"), ({"format_version": 2}, "reserved"),
                        ({"x": float("nan")}, "JSON"), ({"x": object()}, "JSON"), (["a"], "dict")):
        for suffix in (".json", ".npz"):
            with pytest.raises(ValueError, match=match):
                hg.save(cycle, tmp_path / f"m{suffix}", metadata=meta)
    with pytest.raises(ValueError, match="path"):
        hg.save(cycle, None)
    assert hg.load(good).step_time == cycle.step_time


@dataclasses.dataclass(frozen=True)
class LongLegCompass(hg.CompassGait):
    """A user's walker in a user's module (here this test module)."""

    label: str = "mine"


def test_a_walker_of_an_imported_user_module_round_trips(tmp_path):
    """A user's own Walker subclass loads when its module is imported (as this one is)."""
    w = LongLegCompass(b=0.6, label="long")
    path = hg.save(w, tmp_path / "w.json")
    back = hg.load(path)
    assert type(back) is LongLegCompass and back == w


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_a_text_column_with_missing_values_loads_them_as_missing(tmp_path, suffix):
    """A DataFrame's text column holding None (or NaN) used to load the text "nan"."""
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame({"a": [1.0, 2.0, 3.0], "label": ["x", None, "z"], "name": ["u", "v", "w"]})
    hg.save(df, tmp_path / f"t{suffix}")
    back = hg.load(tmp_path / f"t{suffix}")
    assert back["label"].isna().tolist() == [False, True, False]
    assert back["label"][0] == "x" and back["label"][2] == "z"
    assert back["name"].tolist() == ["u", "v", "w"] and back["a"].tolist() == [1.0, 2.0, 3.0]


def test_a_field_this_version_derives_is_dropped_on_load(tmp_path):
    """PDLaw.smoothing is no argument any more (fixed at 0): a file that stores it loads."""
    import json

    from hybridgait.control import PDLaw

    path = tmp_path / "law.json"
    hg.save({"law": PDLaw(kp=30.0, kd=12.0)}, path)
    doc = json.loads(path.read_text())
    doc["data"]["__dict__"]["law"]["fields"]["smoothing"] = 0.0  # as the earlier version wrote it
    path.write_text(json.dumps(doc))
    back = hg.load(path)["law"]
    assert back == PDLaw(kp=30.0, kd=12.0) and back.smoothing == 0.0
