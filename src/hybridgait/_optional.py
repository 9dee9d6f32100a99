"""Optional dependencies, imported when first needed with an error that names the extra."""
from __future__ import annotations

__all__ = ["pandas"]


def pandas(what: str):
    """The pandas module; ``ImportError`` naming the ``analysis`` extra if it is missing
    (``what`` says what needed it, e.g. ``"sweep"``)."""
    try:
        import pandas as pd
    except ImportError as exc:
        raise ImportError(f"{what} needs pandas, the 'analysis' extra: "
                          "pip install 'hybridgait[analysis]'") from exc
    return pd
