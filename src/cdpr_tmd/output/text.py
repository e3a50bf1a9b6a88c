"""Numbers as the command line prints them."""

from __future__ import annotations


def fmt(v: float | None, unit: str = "", nd: int = 5) -> str:
    """``v`` to ``nd`` significant digits with ``unit`` appended, or ``"n/a"`` for None."""
    return "n/a" if v is None else f"{v:.{nd}g}{unit}"


__all__ = ["fmt"]
