"""Results on disk: ``hybridgait.save(obj, path)`` and ``hybridgait.load(path)``.

Three standard formats, chosen by the file's extension:

* ``.json`` — plain JSON (RFC 8259: no ``NaN`` literals), for small objects: cycles,
  step results, branches, sweep tables.  Human-readable and diff-able (golden files
  of :mod:`hybridgait.testing` use it).
* ``.npz`` — numpy's zip of ``.npy`` arrays, for large objects: trajectories, big
  sweeps and basins.  Every array is its own member; the structure around them is a
  JSON document in the member ``__meta__``.  Any numpy reads it without hybridgait
  (``np.load(path)``; nothing is pickled, so loading never runs code from the file).
  Needs nothing beyond numpy; the whole file is read into memory on load.
* ``.h5`` / ``.hdf5`` — HDF5 through h5py (``pip install 'hybridgait[io]'``), for
  large objects that other tools should read (h5py, MATLAB, Julia, HDFView,
  netCDF-4 readers): every array is a dataset ``/arrays/aN`` (gzip-compressed and
  chunked above 4 KiB), the structure is the same JSON document, stored as the root
  attribute ``hybridgait``; each dataset carries its numpy dtype as the attribute
  ``dtype`` (strings are stored UTF-8 encoded).  Nothing is pickled.

All three hold the same tree.  Every dataclass of the library (``Trajectory``,
``Impact``, ``StepResult``, ``LimitCycle``, ``Branch``, ``Bifurcation``,
``BifurcationDiagram``, ``Basin``, and the models) is stored by its class
(``"module:QualName"``) and its fields; a model is stored with its parameters, so a
loaded cycle or branch knows its model (``branch.model`` is again a ``KneedWalker``
with the same parameters).  A sweep table (a ``pandas.DataFrame``) is stored by
column with its ``attrs``.  Complex multipliers, ``NaN`` and infinities round-trip
exactly.

Loading imports the module that defines each stored class (``hybridgait.models``
for the library's walkers) and calls the class with the stored fields; fields
unknown to the installed version are reported.  A walker of your own package (a
dataclass subclass of ``hybridgait.models.base.Walker``) loads once your program has
imported that package: a file never makes ``load`` import another module.
"""
from __future__ import annotations

import dataclasses
import importlib
import io as _io
import json
import math
import os
import sys
import uuid
from pathlib import Path

import numpy as np

__all__ = ["save", "load", "to_json", "from_json", "FORMAT_VERSION"]

#: Version of the on-disk layout; bumped when it changes incompatibly.
FORMAT_VERSION = 1
_FORMATS = (".json", ".npz", ".h5", ".hdf5")
_HDF5 = (".h5", ".hdf5")
#: Arrays of at least this many bytes are stored gzip-compressed (and chunked) in HDF5.
_H5_COMPRESS_BYTES = 4096


def _float(v):
    v = float(v)
    if math.isfinite(v):
        return v
    return {"__float__": "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")}


def _unfloat(d):
    return float(d["__float__"])


class _Encoder:
    """Turns a result into a JSON-compatible tree; arrays go to ``arrays`` (NPZ) or inline."""

    def __init__(self, inline_arrays, tag="__npz__"):
        self.inline = inline_arrays
        self.tag = tag
        self.arrays = {}

    def _column(self, series, path):
        """A DataFrame column: an array, or for text with missing values (None or NaN
        in an object column) a list with null for each missing one, so that they load
        as missing rather than as the text "nan"; other objects are stored as text."""
        values = series.to_numpy()
        if values.dtype == object:
            if all(isinstance(v, str) or _missing(v) for v in values) and any(map(_missing, values)):
                return self([None if _missing(v) else v for v in values], path)
            values = np.array([str(v) for v in values], dtype=str)
        return self.array(values, path)

    def array(self, a, path):
        a = np.asarray(a)
        if a.dtype == object:
            if all(isinstance(v, str) for v in a.ravel()):
                a = a.astype(str)
            else:
                raise TypeError(f"cannot save {path}: object array with non-string items")
        if a.dtype.kind not in "biufcU":
            raise TypeError(f"cannot save {path}: array of dtype {a.dtype}")
        if not self.inline:
            key = f"a{len(self.arrays)}"
            self.arrays[key] = a
            return {self.tag: key}
        if a.dtype.kind == "c":
            flat = [[_float(v.real), _float(v.imag)] for v in a.ravel()]
        elif a.dtype.kind == "f":
            flat = [_float(v) for v in a.ravel()]
        else:
            flat = a.ravel().tolist()
        return {"__ndarray__": flat, "dtype": a.dtype.str, "shape": list(a.shape)}

    def __call__(self, obj, path="obj"):
        if obj is None or isinstance(obj, (bool, str)):
            return obj
        if isinstance(obj, np.bool_):
            return bool(obj)
        if isinstance(obj, (int, np.integer)):
            return int(obj)
        if isinstance(obj, (float, np.floating)):
            return _float(obj)
        if isinstance(obj, (complex, np.complexfloating)):
            return {"__complex__": [_float(obj.real), _float(obj.imag)]}
        if isinstance(obj, np.ndarray):
            return self.array(obj, path)
        if isinstance(obj, tuple):
            return {"__tuple__": [self(v, f"{path}[{i}]") for i, v in enumerate(obj)]}
        if isinstance(obj, list):
            return [self(v, f"{path}[{i}]") for i, v in enumerate(obj)]
        if isinstance(obj, dict):
            bad = [k for k in obj if not isinstance(k, str)]
            if bad:
                raise TypeError(f"cannot save {path}: dict keys must be strings, got {bad[0]!r}")
            return {"__dict__": {k: self(v, f"{path}[{k!r}]") for k, v in obj.items()}}
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            cls = type(obj)
            fields = {f.name: self(getattr(obj, f.name), f"{path}.{f.name}")
                      for f in dataclasses.fields(obj) if f.init}
            return {"__type__": f"{cls.__module__}:{cls.__qualname__}", "fields": fields}
        if type(obj).__name__ == "DataFrame" and hasattr(obj, "columns"):
            cols = [str(c) for c in obj.columns]
            data = {str(c): self._column(obj[c], f"{path}[{c!r}]") for c in obj.columns}
            return {"__dataframe__": {"columns": cols, "data": data,
                                      "attrs": self(dict(obj.attrs), f"{path}.attrs")}}
        raise TypeError(f"cannot save {path}: objects of type {type(obj).__name__} are not supported "
                        "(hybridgait results, models, numbers, strings, arrays, tuples, lists, "
                        "dicts and pandas DataFrames are)")


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and v != v)


def to_tree(obj):
    """``obj`` as the JSON tree a ``.json`` file stores (arrays inline; numpy scalars as
    numbers; NaN, infinities, complex numbers and tuples tagged): a canonical form, the
    same for equal values.  ``TypeError`` for what cannot be saved."""
    return _Encoder(inline_arrays=True)(obj)


class _Decoder:
    def __init__(self, arrays):
        self.arrays = arrays

    def __call__(self, node):
        if isinstance(node, list):
            return [self(v) for v in node]
        if not isinstance(node, dict):
            return node
        if "__float__" in node:
            return _unfloat(node)
        if "__complex__" in node:
            re, im = (self(v) for v in node["__complex__"])
            return complex(re, im)
        if "__npz__" in node:
            return np.array(self.arrays[node["__npz__"]])
        if "__dataset__" in node:
            return np.array(self.arrays[node["__dataset__"]])
        if "__ndarray__" in node:
            dtype = np.dtype(node["dtype"])
            flat = node["__ndarray__"]
            if dtype.kind == "c":
                vals = [complex(self(r), self(i)) for r, i in flat]
            elif dtype.kind == "f":
                vals = [self(v) for v in flat]
            else:
                vals = flat
            return np.array(vals, dtype=dtype).reshape(node["shape"])
        if "__tuple__" in node:
            return tuple(self(v) for v in node["__tuple__"])
        if "__dict__" in node:
            return {k: self(v) for k, v in node["__dict__"].items()}
        if "__type__" in node:
            return self.dataclass(node["__type__"], node["fields"])
        if "__dataframe__" in node:
            from ._optional import pandas

            pd = pandas("loading a sweep table")
            d = node["__dataframe__"]
            df = pd.DataFrame({c: self(d["data"][c]) for c in d["columns"]}, columns=d["columns"])
            df.attrs.update(self(d["attrs"]))
            return df
        raise ValueError(f"not a hybridgait file: unknown node with keys {sorted(node)}")

    def dataclass(self, spec, fields):
        module, _, qualname = str(spec).partition(":")
        if not isinstance(fields, dict):
            raise ValueError(f"the file's {spec} has no field table")
        # A file must not make load() import (and so run) an arbitrary module: the
        # library's modules are imported, any other only if the program imported it.
        own = module == "hybridgait" or module.startswith("hybridgait.")
        if not own and module not in sys.modules:
            raise ValueError(f"the file stores a {spec}: import {module!r} first (load() imports "
                             "only hybridgait's own modules)")
        try:
            obj = importlib.import_module(module)
            for part in qualname.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"the file stores a {spec}, which this installation cannot import "
                             f"({exc})") from None
        if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
            raise ValueError(f"the file stores {spec}, which is not a dataclass")
        if not own:
            from .models.base import Walker

            if not issubclass(obj, Walker):
                raise ValueError(f"the file stores {spec}, not a hybridgait type or a walker "
                                 "model (a subclass of hybridgait.models.base.Walker)")
        known = {f.name for f in dataclasses.fields(obj) if f.init}
        derived = {f.name: f for f in dataclasses.fields(obj) if not f.init}
        # A field this version derives (no argument; PDLaw.smoothing) is dropped, not
        # refused; a stored value other than the derived default is said to be dropped.
        for k in sorted(set(fields) & set(derived)):
            default = derived[k].default
            try:
                same = default is not dataclasses.MISSING and bool(np.all(self(fields[k]) == default))
            except (TypeError, ValueError):
                same = False
            if not same:
                import warnings

                warnings.warn(f"the file's {obj.__name__}.{k} is dropped: this version derives it "
                              f"(no longer an argument)", stacklevel=3)
        fields = {k: v for k, v in fields.items() if k not in derived}
        unknown = sorted(set(fields) - known)
        if unknown:
            raise ValueError(f"the file stores fields {unknown} that {obj.__name__} of this "
                             f"version does not have (saved by a newer hybridgait?)")
        try:
            return obj(**{k: self(v) for k, v in fields.items()})
        except TypeError as exc:  # a field missing (a damaged or hand-edited file)
            raise ValueError(f"the file's {obj.__name__} is incomplete: {exc}") from None


def _header(obj):
    from . import __version__

    return {"format": "hybridgait", "format_version": FORMAT_VERSION,
            "hybridgait_version": __version__, "numpy_version": np.__version__,
            "type": type(obj).__name__}


def _with_metadata(header, metadata):
    """The header with the user's ``metadata`` items: a dict of JSON-compatible values
    whose keys do not replace the header's own (the file could not be read back)."""
    if metadata is None:
        return header
    if not isinstance(metadata, dict) or not all(isinstance(k, str) for k in metadata):
        raise ValueError(f"metadata must be a dict with string keys, got {type(metadata).__name__}")
    clash = sorted(set(metadata) & (set(header) | {"data"}))
    if clash:
        raise ValueError(f"metadata must not set the header items {clash} (reserved)")
    try:
        json.dumps(metadata, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"metadata must hold JSON values (str, finite numbers, bool, None, lists, "
                         f"dicts): {exc}") from None
    return header | metadata


def to_json(obj, *, indent=1, metadata=None) -> str:
    """The JSON text that :func:`save` writes for ``obj`` (``metadata``: extra header items)."""
    doc = _with_metadata(_header(obj), metadata)
    doc["data"] = to_tree(obj)
    return json.dumps(doc, indent=indent, allow_nan=False) + "\n"


def from_json(text: str):
    """Inverse of :func:`to_json`."""
    doc = json.loads(text)
    _check_header(doc, "<text>")
    return _Decoder({})(doc["data"])


def _check_header(doc, where):
    if not isinstance(doc, dict) or doc.get("format") != "hybridgait":
        raise ValueError(f"{where} is not a hybridgait file (no 'format': 'hybridgait' header)")
    version = doc.get("format_version", 0)
    if isinstance(version, bool) or not isinstance(version, int):
        raise ValueError(f"{where} has a format version that is not an integer: {version!r}")
    if "data" not in doc:
        raise ValueError(f"{where} has no 'data' item (a damaged file)")
    if version > FORMAT_VERSION:
        raise ValueError(f"{where} has format version {doc['format_version']}; this hybridgait "
                         f"reads up to {FORMAT_VERSION}")


def _suffix(path):
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path must be a str or a path, got {type(path).__name__} {path!r}")
    suffix = Path(path).suffix.lower()
    if suffix not in _FORMATS:
        raise ValueError(f"path must end in one of {_FORMATS} (JSON for small objects, NPZ or "
                         f"HDF5 for large ones), got {str(path)!r}")
    return suffix


def save(obj, path, *, metadata=None):
    """Save a result (trajectory, cycle, step, branch, diagram, basin, sweep table, model).

    Parameters
    ----------
    obj : hybridgait result, model, or pandas.DataFrame from :func:`~hybridgait.analysis.sweep`
    path : str or Path
        ``*.json`` (small objects), ``*.npz`` or ``*.h5`` / ``*.hdf5`` (large ones;
        HDF5 needs h5py, ``pip install 'hybridgait[io]'``); written atomically, into an
        existing directory (``FileNotFoundError`` otherwise).
    metadata : dict, optional
        Extra JSON-compatible header items (provenance: who, what command, why).

    Returns
    -------
    Path
        The path written.

    Examples
    --------
    >>> import hybridgait as hg, tempfile, os
    >>> cycle = hg.find_limit_cycle(hg.SimplestWalker(gamma=0.009))
    >>> path = hg.save(cycle, os.path.join(tempfile.mkdtemp(), "cycle.json"))
    >>> bool(abs(hg.load(path).step_time - cycle.step_time) == 0)
    True
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path must be a str or a path, got {type(path).__name__} {path!r}")
    path = Path(path)
    suffix = _suffix(path)
    if suffix in _HDF5:
        h5py = _h5py()
        enc = _Encoder(inline_arrays=False, tag="__dataset__")
        doc = _with_metadata(_header(obj), metadata)
        doc["data"] = enc(obj)
        meta = json.dumps(doc, allow_nan=False)

        def write(tmp):
            with h5py.File(tmp, "w", libver=("v108", "latest")) as f:
                f.attrs["hybridgait"] = meta
                group = f.create_group("arrays")
                for key, a in enc.arrays.items():
                    _h5_write(group, key, a)

        return _atomic(path, write)
    if suffix == ".json":
        payload = to_json(obj, metadata=metadata).encode()
    else:
        enc = _Encoder(inline_arrays=False)
        doc = _with_metadata(_header(obj), metadata)
        doc["data"] = enc(obj)
        buf = _io.BytesIO()
        np.savez_compressed(buf, __meta__=np.array(json.dumps(doc, allow_nan=False)), **enc.arrays)
        payload = buf.getvalue()

    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(payload)

    return _atomic(path, write)


def _atomic(path, write):
    """Run ``write(tmp)`` on a temporary file next to ``path``, then rename it to ``path``.

    The directory must exist (a mistyped directory is an error, not a new folder), and
    the file gets the permissions of any new file (``0o666`` less the umask).
    """
    if not path.parent.is_dir():
        raise FileNotFoundError(f"cannot save {path}: the directory {path.parent} does not exist "
                                "(hybridgait.save does not create directories)")
    while True:
        tmp = path.parent / f".{path.name}.{uuid.uuid4().hex[:12]}.tmp"
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:  # pragma: no cover - a 48-bit name collision
            continue
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _h5py():
    try:
        import h5py
    except ImportError as exc:
        raise ImportError("HDF5 files (.h5, .hdf5) need h5py: pip install 'hybridgait[io]' "
                          "(or use .npz, which needs only numpy)") from exc
    return h5py


def _h5_write(group, key, a):
    """One array as a dataset; strings UTF-8 encoded, the numpy dtype kept as an attribute."""
    stored = a
    if a.dtype.kind == "U":
        stored = np.char.encode(a, "utf-8") if a.size else np.zeros(a.shape, "S1")
    kwargs = {}
    if a.nbytes >= _H5_COMPRESS_BYTES and a.ndim > 0:
        kwargs = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
    ds = group.create_dataset(key, data=stored, **kwargs)
    ds.attrs["dtype"] = a.dtype.str


def _h5_read(ds):
    a = ds[()]
    a = np.asarray(a)
    dtype = np.dtype(ds.attrs["dtype"]) if "dtype" in ds.attrs else a.dtype
    if dtype.kind == "U":
        a = np.char.decode(a, "utf-8") if a.size else np.zeros(a.shape, dtype)
    return a.astype(dtype, copy=False)


def load(path, *, with_metadata=False):
    """Load what :func:`save` wrote.

    Parameters
    ----------
    path : str or Path
    with_metadata : bool
        Also return the header (versions, type, and the ``metadata`` given to
        :func:`save`).

    Returns
    -------
    object, or (object, dict) with ``with_metadata``
    """
    path = Path(path)
    suffix = _suffix(path)
    if not path.exists():
        raise FileNotFoundError(f"no such file: {str(path)!r}")
    if suffix == ".json":
        try:
            doc = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{str(path)!r} is not valid JSON: {exc}") from None
        arrays = {}
    elif suffix in _HDF5:
        h5py = _h5py()
        try:
            with h5py.File(path, "r") as f:
                text = f.attrs.get("hybridgait")
                group = f.get("arrays")
                arrays = {k: _h5_read(group[k]) for k in group} if group is not None else {}
        except OSError as exc:
            raise ValueError(f"{str(path)!r} is not a readable HDF5 file: {exc}") from None
        if text is None:
            raise ValueError(f"{str(path)!r} is not a hybridgait file (no 'hybridgait' attribute)")
        doc = json.loads(text if isinstance(text, str) else bytes(text).decode())
    else:
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as exc:
            raise ValueError(f"{str(path)!r} is not a readable NPZ file: {exc}") from None
        if "__meta__" not in arrays:
            raise ValueError(f"{str(path)!r} is not a hybridgait file (no __meta__ member)")
        doc = json.loads(str(arrays.pop("__meta__")))
    _check_header(doc, repr(str(path)))
    try:
        obj = _Decoder(arrays)(doc["data"])
    except (KeyError, TypeError, IndexError, AttributeError) as exc:
        raise ValueError(f"{str(path)!r} is damaged: {type(exc).__name__} {exc}") from None
    if with_metadata:
        return obj, {k: v for k, v in doc.items() if k != "data"}
    return obj
