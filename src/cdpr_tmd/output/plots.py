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

from cdpr_tmd.errors import ConfigError  # noqa: E402
from cdpr_tmd.fileio import atomic_write  # noqa: E402

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


def check_figure_path(path: str | Path, key: str) -> Path:
    """Refuse a figure path whose suffix is not PNG, SVG or PDF."""
    p = Path(path)
    if p.suffix.lower() not in FIGURE_SUFFIXES:
        raise ConfigError(key, f"figure file must end in one of {FIGURE_SUFFIXES}, got {p.name!r}")
    return p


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


# --- study figures: functions of results datasets ------------------------------------

FORMATS = ("png", "svg")


def _paths(out_dir: str | Path, stem: str, formats: Sequence[str] = FORMATS) -> list[Path]:
    return [Path(out_dir) / f"{stem}.{f}" for f in formats]


def plot_model_curves(ds, out_dir, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Figs. 6 and 7 from a ``model_curves`` dataset."""
    z = ds.z.values
    written = []
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, f in zip(ds.stiffness.values, ds.spring_force.values, strict=True):
        ax.plot(z, f, label=f"$k_c$ = {k:g} N/m")
    ax.set_xlabel("platform displacement $z$ (m)")
    ax.set_ylabel("spring force along $z$ (N)")
    ax.set_title(
        f"Fig. 6: one cable, $l_0$ = {ds.attrs['rest_length']:.4f} m, "
        f"pretension {ds.attrs['pretension']:g} N"
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    written += save(fig, _paths(out_dir, "fig06_spring_force", formats))
    fig, ax = plt.subplots(figsize=(6, 4))
    for v, f in zip(ds.velocity.values, ds.damper_force.values, strict=True):
        ax.plot(z, f, label=f"$dz/dt$ = {v:g} m/s")
    ax.set_xlabel("platform displacement $z$ (m)")
    ax.set_ylabel("damper force along $z$ (N)")
    ax.set_title(f"Fig. 7: one cable, $b_c$ = {ds.attrs['cable_damping']:.4f} N s/m")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    written += save(fig, _paths(out_dir, "fig07_damper_force", formats))
    return written


def plot_responses(ds, out_dir, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Figs. 11-12 (one figure per labelled response) from a ``responses`` dataset."""
    written = []
    names = {"no_tmd": "fig11_response_no_tmd", "tmd": "fig12_response_tmd"}
    for label in ds.attrs["labels"].split():
        has_tmd = bool(ds.attrs.get(f"{label}_tmd_enabled", 1))
        ts = float(ds[f"settling_time_{label}"])
        title = "Free response without TMD" if not has_tmd else (
            f"Free response with TMD: $m_a$ = {ds.attrs[f'{label}_tmd_mass']:.4g} kg, "
            f"$k_a$ = {ds.attrs[f'{label}_tmd_stiffness']:.4g} N/m, "
            f"$b_a$ = {ds.attrs[f'{label}_tmd_damping']:.4g} N s/m"
        )  # fmt: skip
        written += plot_response(
            ds[f"time_{label}"].values,
            ds[f"z1_{label}"].values,
            _paths(out_dir, names.get(label, f"response_{label}"), formats),
            z2=ds[f"z2_{label}"].values if has_tmd else None,
            band=float(ds[f"band_{label}"]),
            settling_time=ts if np.isfinite(ts) else None,
            title=title,
        )
    return written


def plot_sweep(
    ds, out_dir, formats: Sequence[str] = FORMATS, stem: str = "fig10_sweep"
) -> list[Path]:
    """Fig. 10 (settling-time surface over m_a, k_a) and a heat map with the optimum."""
    from cdpr_tmd.studies.sweep import sweep_optimum

    m = ds.tmd_mass.values
    k = ds.tmd_stiffness.values
    ts = ds.settling_time.values
    opt = sweep_optimum(ds)
    written = []
    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    K, M = np.meshgrid(k, m)
    ax.plot_surface(
        K, M, np.where(np.isfinite(ts), ts, np.nan), cmap="viridis", linewidth=0, rasterized=True
    )
    ax.set_xlabel("$k_a$ (N/m)")
    ax.set_ylabel("$m_a$ (kg)")
    ax.set_zlabel("settling time (s)")
    ax.set_title("Fig. 10: settling time over the TMD sweep")
    fig.tight_layout()
    written += save(fig, _paths(out_dir, f"{stem}_surface", formats))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    pc = ax.pcolormesh(k, m, ts, shading="nearest", cmap="viridis", rasterized=True,
                       norm=matplotlib.colors.LogNorm())  # fmt: skip
    fig.colorbar(pc, ax=ax, label="settling time (s)")
    if opt["optimum_mass"] is not None:
        ax.plot(opt["optimum_stiffness"], opt["optimum_mass"], "r*", ms=12,
                label=f"optimum {opt['optimum_mass']:.3f} kg, {opt['optimum_stiffness']:.1f} N/m: "
                f"{opt['optimum_settling_time']:.3f} s")  # fmt: skip
    ax.plot(22.6, 0.057, "wx", ms=9, mew=2, label="paper's optimum 0.057 kg, 22.6 N/m")
    ax.set_xlabel("$k_a$ (N/m)")
    ax.set_ylabel("$m_a$ (kg)")
    ax.set_title(f"Settling time, $b_a$ = {ds.attrs['tmd_damping']:g} N s/m")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    written += save(fig, _paths(out_dir, f"{stem}_heatmap", formats))
    return written


def plot_workspace(
    ds, out_dir, formats: Sequence[str] = FORMATS, full: bool = False
) -> list[Path]:
    """Figs. 13-15: settling time without and with the TMD, and the reduction (%)."""
    from cdpr_tmd.studies.workspace import mirror_quadrant

    if full:
        ds = mirror_quadrant(ds)
    suffix = "_full" if full else ""
    where = "whole workspace (mirrored)" if full else "quadrant IV"
    specs = [
        ("settling_time_no_tmd", "fig13_workspace_no_tmd", "Fig. 13: settling time without TMD (s)", "magma"),
        ("settling_time_tmd", "fig14_workspace_tmd", "Fig. 14: settling time with TMD (s)", "magma"),
        ("reduction_percent", "fig15_workspace_reduction", "Fig. 15: reduction of settling time (%)", "viridis"),
    ]  # fmt: skip
    written = []
    for var, stem, title, cmap in specs:
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        pc = ax.pcolormesh(
            ds.x.values, ds.y.values, ds[var].values, shading="nearest", cmap=cmap, rasterized=True
        )
        fig.colorbar(pc, ax=ax)
        ax.set_aspect("equal")
        ax.set_xlabel("platform $x$ (m)")
        ax.set_ylabel("platform $y$ (m)")
        ax.set_title(f"{title}\n{where}", fontsize=10)
        fig.tight_layout()
        written += save(fig, _paths(out_dir, stem + suffix, formats))
    return written


def figures_for(ds, out_dir, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Every figure a results dataset supports, by its ``study`` attribute."""
    study = ds.attrs.get("study")
    if study == "sweep":
        return plot_sweep(ds, out_dir, formats)
    if study == "workspace":
        out = plot_workspace(ds, out_dir, formats)
        x, y = ds.x.values, ds.y.values
        quadrant = np.isclose(x[0], 0.0) and np.isclose(y[-1], 0.0) and x.size > 1 and y.size > 1
        if quadrant and ds.attrs.get("mirror_symmetric", 0):
            out += plot_workspace(ds, out_dir, formats, full=True)
        return out
    if study == "responses":
        return plot_responses(ds, out_dir, formats)
    if study == "model_curves":
        return plot_model_curves(ds, out_dir, formats)
    raise ValueError(f"no figures for study {study!r}")
