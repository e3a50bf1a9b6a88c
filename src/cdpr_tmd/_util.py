"""Small helpers shared by the engine, the studies and the CLI."""

from __future__ import annotations

import math
import os
from datetime import datetime, timezone
from pathlib import Path


def nan_to_none(obj):
    """``obj`` with every float NaN (in nested dicts, lists, tuples) replaced by None, for
    strict JSON."""
    if isinstance(obj, float) and math.isnan(obj):
        return None
    if isinstance(obj, dict):
        return {k: nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [nan_to_none(v) for v in obj]
    return obj


def finite_or_none(v) -> float | None:
    """``float(v)``, or None when it is NaN or infinite (for JSON-ready summaries)."""
    f = float(v)
    return f if math.isfinite(f) else None


def user_cache_dir() -> Path:
    """cdpr-tmd's folder in the user cache (``XDG_CACHE_HOME`` or ``~/.cache``, then
    ``cdpr_tmd``): ``reproduce``'s study times.  (``numerics.codegen._user_cache_dir``
    spells the same folder itself: an edit of codegen.py changes every kernel's source
    hash, so every user would recompile them.)"""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cdpr_tmd"


def utc_now() -> str:
    """The current UTC time, ISO 8601, to the second."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


#: Longest value echoed whole in an error message (:func:`shown`).
SHOWN_CHARS = 60


def shown(value) -> str:
    """``repr(value)`` for an error message, shortened when long: an integer of more
    than :data:`SHOWN_CHARS` digits is ``"an integer of N digits"``, another long repr
    its first characters and its length.  Never fails (an integer too long for ``str``
    included)."""
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            text = repr(value)
        except ValueError:  # more digits than Python converts to text
            return f"an integer of more than {SHOWN_CHARS} digits"
        if len(text) <= SHOWN_CHARS:
            return text
        return f"an integer of {len(text.lstrip('-'))} digits"
    try:
        text = repr(value)
    except ValueError:  # a list holding such an integer
        return f"a {type(value).__name__} holding an integer too long to print"
    if len(text) <= SHOWN_CHARS:
        return text
    return f"{text[:SHOWN_CHARS]}... ({len(text)} characters)"
