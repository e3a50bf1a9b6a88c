"""Figures. Plots are functions of results (arrays, datasets); no simulation here.

Uses matplotlib's Agg backend (no screen needed).  Every function writes the
figure atomically to each path given (PNG, SVG or PDF by suffix) and returns the
paths.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .fileio import atomic_write  # noqa: E402


def save(fig, paths: Sequence[str | Path]) -> list[Path]:
    """Save ``fig`` to each path atomically and close it."""
    written = []
    for p in paths:
        p = Path(p)
        fmt = p.suffix.lstrip(".") or "png"
        written.append(atomic_write(p, lambda tmp, f=fmt: fig.savefig(tmp, format=f, dpi=130)))
    plt.close(fig)
    return written


def plot_response(
    t: np.ndarray,
    z1: np.ndarray,
    paths: Sequence[str | Path],
    *,
    z2: np.ndarray | None = None,
    band: float | None = None,
    settling_time: float | None = None,
    title: str = "Free response of the platform",
) -> list[Path]:
    """Figs. 11-12: z1 (and the TMD's z2) against time, settling band and time marked.

    Parameters
    ----------
    t : ndarray, shape (n,), s
    z1 : ndarray, shape (n,), m
    z2 : ndarray, shape (n,), m, optional
    band : float, m, optional
    settling_time : float, s, optional
    """
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, z1 * 1e3, lw=0.8, label="platform $z_1$")
    if z2 is not None:
        ax.plot(t, z2 * 1e3, lw=0.6, alpha=0.7, label="TMD mass $z_2$")
    if band is not None:
        ax.axhspan(-band * 1e3, band * 1e3, color="tab:green", alpha=0.2, label="settling band")
    if settling_time is not None and np.isfinite(settling_time):
        ax.axvline(settling_time, color="k", ls="--", lw=0.8)
        ax.annotate(
            f"$t_s$ = {settling_time:.3f} s",
            (settling_time, 0),
            xytext=(5, 10),
            textcoords="offset points",
        )
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel("displacement (mm)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, paths)
