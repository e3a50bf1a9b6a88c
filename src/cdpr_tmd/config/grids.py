"""Study grids built from ``[sweep]`` and ``[workspace]`` configuration keys."""

from __future__ import annotations

import math

import numpy as np

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.params import check_range


def axis(name: str, lo: float, hi: float, step: float, unit: str) -> np.ndarray:
    """Values ``lo, lo + step, ...`` up to ``hi`` (included when on the grid).

    ``name`` is the configuration prefix, e.g. ``"sweep.mass"`` (keys ``_min``,
    ``_max``, ``_step``).  Values are rounded to 12 decimals so that, e.g.,
    22.6 N/m is exactly representable as the same float on every grid that holds it.
    """
    lo = check_range(f"{name}_min", lo, unit=unit)
    hi = check_range(f"{name}_max", hi, unit=unit)
    step = check_range(f"{name}_step", step, 0.0, lo_open=True, unit=unit)
    if hi < lo:
        raise ConfigError(f"{name}_max", f"must be >= {name}_min ({lo:g}), got {hi:g}")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if n > 100_000:
        raise ConfigError(f"{name}_step", f"gives {n} grid points; at most 100000 allowed")
    return np.round(lo + step * np.arange(n), 12)


def sweep_axes(cfg: dict, *, extended: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """TMD masses (kg) and stiffnesses (N/m) of the sweep.

    With ``extended=True`` the stiffness axis runs to
    ``max(stiffness_max, extended_stiffness_max)`` on the same step (reproduce's
    second grid, which contains the paper's reported k_a = 22.6 N/m).
    """
    s = cfg["sweep"]
    masses = axis("sweep.mass", s["mass_min"], s["mass_max"], s["mass_step"], "kg")
    if masses[0] <= 0:
        raise ConfigError("sweep.mass_min", f"must be > 0 kg, got {masses[0]:g}")
    k_max = s["stiffness_max"]
    if extended:
        k_max = max(k_max, s.get("extended_stiffness_max", k_max))
    stiff = axis("sweep.stiffness", s["stiffness_min"], k_max, s["stiffness_step"], "N/m")
    if stiff[0] < 0:
        raise ConfigError("sweep.stiffness_min", f"must be >= 0 N/m, got {stiff[0]:g}")
    return masses, stiff


def workspace_axes(cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """Pose grid x (m, shape (nx,)) and y (m, shape (ny,)), end points included."""
    w = cfg["workspace"]
    out = []
    for a in ("x", "y"):
        lo = check_range(f"workspace.{a}_min", w[f"{a}_min"], unit="m")
        hi = check_range(f"workspace.{a}_max", w[f"{a}_max"], unit="m")
        n = w[f"n{a}"]
        if not isinstance(n, int) or n < 1 or n > 2000:
            raise ConfigError(f"workspace.n{a}", f"must be an integer in [1, 2000], got {n!r}")
        if hi < lo:
            raise ConfigError(f"workspace.{a}_max", f"must be >= workspace.{a}_min ({lo:g})")
        if n == 1 and hi != lo:
            raise ConfigError(f"workspace.n{a}", "must be >= 2 when the extent is not a point")
        out.append(np.round(np.linspace(lo, hi, n), 12))
    return out[0], out[1]
