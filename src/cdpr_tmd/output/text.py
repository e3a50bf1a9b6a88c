"""Numbers as the command line prints them."""

from __future__ import annotations


def fmt(v: float | None, unit: str = "", nd: int = 5) -> str:
    """``v`` to ``nd`` significant digits with ``unit`` appended, or ``"n/a"`` for None."""
    return "n/a" if v is None else f"{v:.{nd}g}{unit}"


def modes_lines(modes: list[dict], tuned: int | None = None) -> list[str]:
    """The out-of-plane modes table of ``linear`` as plain-text lines: one row per mode
    of ``modes`` (``linear --json``'s ``"out_of_plane_modes"``: ``frequency_rad_s``
    rad/s and the shape's ``heave`` m, ``roll`` and ``pitch`` rad), numbered from 1,
    the mode ``tuned`` (``linear.mode``) marked with ``*``; no lines without modes."""
    if not modes:
        return []
    out = [
        "out-of-plane modes of the platform alone (shape scaled to v^T M v = m_e):",
        f"  {'mode':>5} {'frequency (rad/s)':>18} {'heave (m)':>11} {'roll (rad)':>11} "
        f"{'pitch (rad)':>11}",
    ]
    for j, m in enumerate(modes, start=1):
        mark = "*" if j == tuned else " "
        out.append(
            f"  {mark}{j:>4} {m['frequency_rad_s']:>18.6g} {m['heave']:>11.4g} "
            f"{m['roll']:>11.4g} {m['pitch']:>11.4g}"
        )
    if tuned is not None:
        out.append(f"  (* the mode the TMD is tuned for: linear.mode = {tuned})")
    return out


__all__ = ["fmt", "modes_lines"]
