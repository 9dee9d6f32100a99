"""Compose, cache and load one compiled kernel module per model.

numba compiles a function that receives other compiled functions as *arguments*
only as a call through run-time addresses, which it refuses to cache and cannot
inline.  A model's functions must therefore be module globals of the engine that
calls them.  This module writes, per model, one source file: the model's kernel
fragments (``fast/kernels/``) followed by the engine (``_dop853.py``,
``_driver.py``), with the fragments' cross-imports (lines marked ``# fragment``)
removed, and imports it.  Every function in it is ``njit(cache=True)``, so the
machine code is cached next to that file and reused by later processes.

The file's name carries a hash of everything it compiles: its own text, the text
of the generated equations module it imports, and the numba version.  Changing any
of them yields a new file and a fresh compilation, so a stale cache can never be
loaded (numba itself only checks the timestamp of the file a function is in).

The files live in ``$HYBRIDGAIT_CACHE_DIR`` or else ``$XDG_CACHE_HOME/hybridgait``
(``~/.cache/hybridgait``); see :func:`cache_dir`.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path

from ._registry import spec_for, spec_key

_HERE = Path(__file__).resolve().parent
_HEADER = '''# Composed by hybridgait.fast._compose from {parts}: do not edit (delete freely).
import math  # noqa: F401

import numpy as np  # noqa: F401
from numba import njit  # noqa: F401
'''


def cache_dir() -> Path:
    """Directory of the composed kernel modules and their numba caches."""
    env = os.environ.get("HYBRIDGAIT_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hybridgait"


def _fragment_text(path: Path) -> str:
    lines = []
    for line in path.read_text().splitlines():
        if line.rstrip().endswith("# fragment") or "# fragment  #" in line:
            continue
        if line.startswith("from __future__"):
            continue
        lines.append(line)
    return "\n".join(lines) + "\n"


def compose_source(model) -> tuple[str, str]:
    """``(source, digest)`` of the kernel module of ``model``'s class."""
    import numba

    spec = spec_for(model)
    paths = [_HERE / "kernels" / f"{name}.py" for name in spec.fragments]
    paths += [_HERE / "_dop853.py", _HERE / "_driver.py"]
    parts = ", ".join(p.relative_to(_HERE.parent).as_posix() for p in paths)
    src = _HEADER.format(parts=parts) + "\n\n".join(_fragment_text(p) for p in paths)
    for old, new in spec.substitutions:
        src = src.replace(old, new)
    eq = importlib.import_module(f"hybridgait.models._generated.{spec.equations}")
    h = hashlib.sha256(src.encode())
    h.update(Path(eq.__file__).read_bytes())
    h.update(numba.__version__.encode())
    return src, h.hexdigest()[:16]


#: Kernel modules loaded by this process, by registry key: like ``sys.modules``, it only
#: saves recomposing and rehashing the sources on every call.
_LOADED = {}


def load(model):
    """The compiled kernel module of ``model``'s class (composed and written if new)."""
    key = spec_key(model)
    mod = _LOADED.get(key)
    if mod is None:
        mod = _LOADED[key] = _load(model)
    return mod


def _load(model):
    spec = spec_for(model)
    src, digest = compose_source(model)
    key = spec_key(model).replace("[", "_").replace("]", "")
    name = f"_hybridgait_kernels_{key}_{digest}"
    mod = sys.modules.get(name)
    if mod is not None:
        return mod
    d = cache_dir() / "kernels"
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"{key}_{digest}.py"
    if not path.exists() or path.read_text() != src:
        # Atomic: concurrent processes (sweeps) may compose the same module.
        fd, tmp = tempfile.mkstemp(dir=d, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        os.replace(tmp, path)
    if not any((d / "__pycache__").glob(f"{path.stem}.*.nbi")):
        # Nothing of this module compiled yet: its first calls compile (tens of
        # seconds); say so once, on stderr, so a silent first call is not a surprise.
        print(f"hybridgait: compiling the fast kernels of {type(model).__name__} (first use of this "
              f"version on this machine, typically 30-80 s; cached in {d})", file=sys.stderr, flush=True)
    mspec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(mspec)
    sys.modules[name] = mod
    try:
        mspec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod
