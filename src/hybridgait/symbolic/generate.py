"""Regenerate the numeric model modules: ``python -m hybridgait.symbolic.generate``.

Each builder in :mod:`hybridgait.symbolic.builders` describes one model; its module
is written to ``hybridgait/models/_generated/<name>.py`` with a DO-NOT-EDIT header,
the sympy version and a hash of the generator sources.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from . import codegen

BUILDERS = ("compass_gait", "simplest_walker", "rimless_wheel", "kneed_walker", "biped7",
            "asymmetric_compass_gait")
_HERE = Path(__file__).resolve().parent
OUTPUT_DIR = _HERE.parent / "models" / "_generated"
CORE_SOURCES = [_HERE / "mechanics.py", _HERE / "codegen.py", _HERE / "impact.py"]


def spec_for(name):
    """Build the ModelSpec of one model, its hash covering the core generator too."""
    builder = importlib.import_module(f"{__package__}.builders.{name}")
    spec = builder.build()
    spec.sources = list(spec.sources) + CORE_SOURCES
    return spec


def expected_hash(name):
    """The source hash a freshly generated module of ``name`` would carry."""
    builder = importlib.import_module(f"{__package__}.builders.{name}")
    return codegen.source_hash([Path(builder.__file__)] + CORE_SOURCES)


def render(name):
    return codegen.render_module(spec_for(name))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", default=list(BUILDERS), help="models to regenerate")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if a checked-in module differs from a fresh generation")
    args = parser.parse_args(argv)
    stale = []
    for name in args.models:
        text = render(name)
        path = OUTPUT_DIR / f"{name}.py"
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(name)
            continue
        path.write_text(text)
        print(f"wrote {path}")
    if stale:
        print("stale generated modules: " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
