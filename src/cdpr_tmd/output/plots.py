"""Figures. Plots are functions of results (arrays, datasets); no simulation here.

Uses matplotlib's Agg backend (no screen needed).  The drawing functions write no
file: :func:`plot_response` returns a :class:`~matplotlib.figure.Figure`, and the
study figures (:func:`plot_responses`, :func:`plot_model_curves`, :func:`plot_linear`,
:func:`plot_optimize`; which figures a results file has is said by its study's
declaration, :mod:`cdpr_tmd.catalog`) return a ``dict`` mapping each file
stem (e.g. ``"fig10_sweep_surface"``) to its figure.  The caller saves them:
:func:`save` writes one figure atomically to each path given (PNG, SVG or PDF by
suffix), :func:`save_figures` writes a dict of figures into a folder in each format;
both close the figures and return the paths written.

Every figure draws what the results hold.  Grid points that did not settle by
``t_max`` or whose simulation failed are drawn hatched in their own colour with a
legend entry ("not settled", "failed", with their counts); a map with no settled
point at all still shows the grid with that marking and says so in the axes.
Colour scales are built from the finite values only (a log scale only when they
are all positive; a single or constant value gets a small range around it).  A
figure that cannot be drawn at all raises :class:`FigureError` with a one-line
reason, which the command line reports with exit status 2.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
#: Resolution of every figure written (dots per inch).  The study figures are also
#: created at it (``figure.dpi`` inside :func:`drawing`), so that a layout computed while
#: a figure is built (``tight_layout``) measures its texts with the renderer that then
#: draws the file: matplotlib reuses the canvas's renderer and its text metrics when the
#: size and the resolution are unchanged (reproduce's figures: 5-8 % less time in all).
DPI = 130
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import ticker  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from cdpr_tmd.errors import CdprTmdError, ConfigError  # noqa: E402
from cdpr_tmd.fileio import atomic_write  # noqa: E402

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")

#: How unsettled and failed grid points are drawn: (legend label, face colour, hatch).
NOT_SETTLED_STYLE = ("not settled", "0.80", "///")
FAILED_STYLE = ("failed", "tab:red", "xx")
NO_VALUE_STYLE = ("no value", "white", "..")

# Result status codes (SimulationResult.status_code, a results file's status: 0 settled, 1 not
# settled by t_max, >= 2 failed).
_SETTLED, _NOT_SETTLED = 0, 1


class FigureError(CdprTmdError):
    """A figure cannot be drawn from the results given (the message says why)."""


def check_figure_path(path: str | Path, key: str) -> Path:
    """Refuse a figure path whose suffix is not PNG, SVG or PDF."""
    p = Path(path)
    if p.suffix.lower() not in FIGURE_SUFFIXES:
        raise ConfigError(key, f"figure file must end in one of {FIGURE_SUFFIXES}, got {p.name!r}")
    return p


#: PNG files: zlib's fastest level (lossless like the others; the files are 5-20 % larger
#: and ``savefig`` is 20-35 % faster, measured on reproduce's figures).
PNG_OPTIONS = {"pil_kwargs": {"compress_level": 1}}


#: The minor ticks of a logarithmic axis: at 2 and 5 times each power of the base (as
#: a written figure has them, :func:`thin_log_minor_ticks`).
LOG_MINOR_SUBS = (2.0, 5.0)


def thin_log_minor_ticks(fig) -> None:
    """Put the minor ticks (and minor grid lines) of every logarithmic axis of ``fig``
    (colour bars included) at 2 and 5 times each power of the base
    (:data:`LOG_MINOR_SUBS`), not at all eight of 2 to 9, where at least two powers of
    the base lie within the axis's limits.

    Decision: a matplotlib tick costs about a millisecond to lay out and draw whether
    it is labelled or not; the eight minor ticks per decade were a third of the time to
    write reproduce's figures with log axes (``friction_stroke``: 64 minor ticks per
    panel), and 2 and 5 are the values read off a log axis.  With two or more major
    ticks in view matplotlib labels none of the minor ones, so no label is lost; an
    axis with fewer (e.g. 0.3 to 4, or a colour bar from 2 to 50) has its minor ticks
    labelled, and keeps all of them."""
    for ax in fig.axes:
        for axis, limits in ((ax.xaxis, ax.get_xlim), (ax.yaxis, ax.get_ylim)):
            if (
                axis.get_scale() != "log"
                or type(axis.get_minor_locator()) is not ticker.LogLocator
            ):
                continue
            base = float(axis.get_transform().base)
            lo, hi = sorted(limits())
            if not (lo > 0.0 and np.isfinite(hi) and base > 1.0):
                continue
            eps = 1e-10  # a limit on a power of the base counts as inside
            powers = math.floor(math.log(hi, base) + eps) - math.ceil(math.log(lo, base) - eps) + 1
            if powers >= 2:
                axis.set_minor_locator(ticker.LogLocator(base=base, subs=LOG_MINOR_SUBS))


def save(fig, paths: Sequence[str | Path], *, key: str | None = None) -> list[Path]:
    """Save ``fig`` to each path atomically (at :data:`DPI`, its log axes' minor ticks
    thinned by :func:`thin_log_minor_ticks`) and close it (``key``, e.g. ``"--plot"``,
    is the option the paths came from, named if one cannot be written)."""
    written = []
    try:
        thin_log_minor_ticks(fig)
        for p in paths:
            p = Path(p)
            fmt = p.suffix.lstrip(".") or "png"
            kw = PNG_OPTIONS if fmt == "png" else {}
            written.append(atomic_write(
                p, lambda tmp, f=fmt, kw=kw: fig.savefig(tmp, format=f, dpi=DPI, **kw), key=key
            ))  # fmt: skip
    finally:
        plt.close(fig)
    return written


def save_figures(
    figs: dict[str, Figure], out_dir: str | Path, formats: Sequence[str] | None = None
) -> list[Path]:
    """Save each figure of ``figs`` (file stem -> figure) as ``<out_dir>/<stem>.<format>``
    in each of ``formats`` (default PNG and SVG, or those of the enclosing
    :func:`figure_formats`), atomically; close every figure (also those not reached when
    a write fails) and return the paths written, figure by figure in the order of
    ``figs``."""
    formats = _FORMATS.get() if formats is None else formats
    written: list[Path] = []
    try:
        for stem, fig in figs.items():
            written += save(fig, _paths(out_dir, stem, formats))
    finally:
        for fig in figs.values():
            plt.close(fig)
    return written


@contextmanager
def drawing(name: str) -> Iterator[None]:
    """Turn a failure while drawing figure ``name`` into a one-line :class:`FigureError`.

    A missing dataset variable or attribute (``KeyError``) and matplotlib's own
    refusals (``ValueError``, ``TypeError``) are reported as such; errors of the
    file system and of cdpr-tmd itself pass through unchanged.  Figures created inside
    are made at :data:`DPI` (``matplotlib.rc_context``: the caller's settings are
    restored on leaving).
    """
    try:
        with matplotlib.rc_context({"figure.dpi": DPI}):
            yield
    except CdprTmdError:
        raise
    except KeyError as exc:
        plt.close("all")
        raise FigureError(f"cannot draw {name}: the results lack {exc}") from exc
    except (ValueError, TypeError, IndexError) as exc:
        plt.close("all")
        reason = str(exc).splitlines()[0] if str(exc) else repr(exc)
        raise FigureError(f"cannot draw {name}: {reason}") from exc


# --- helpers for data with holes -------------------------------------------------------


def finite_or_nan(a) -> np.ndarray:
    """``a`` as a float array with every non-finite value replaced by NaN."""
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)


def color_norm(values, *, log: bool = False) -> Normalize | None:
    """A colour normalisation for the finite ``values``, or None if there are none.

    ``log=True`` gives a :class:`~matplotlib.colors.LogNorm` when every finite value is
    positive and a linear one otherwise.  A single or constant value gets a range
    around it (a factor of 2 on a log scale, +-10 % or +-1 on a linear one).
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    lo, hi = float(v.min()), float(v.max())
    if log and lo > 0.0:
        if hi <= lo:
            lo, hi = lo / 2.0, hi * 2.0
        return LogNorm(vmin=lo, vmax=hi)
    if hi <= lo:
        d = 0.1 * abs(lo) or 1.0
        lo, hi = lo - d, hi + d
    return Normalize(vmin=lo, vmax=hi)


class PlainLogFormatter(ticker.LogFormatter):
    """Tick labels of a logarithmic axis as plain numbers (``20``, ``6``, ``0.01``), not
    ``2x10^1``; which ticks are labelled is matplotlib's usual choice for a log axis."""

    def _num_to_string(self, x, vmin, vmax):  # noqa: ARG002 - matplotlib's signature
        return f"{x:.6g}"


def colorbar(fig, mappable, **kw):
    """``fig.colorbar(mappable, **kw)``; on a logarithmic scale its ticks (major and
    minor) are labelled as plain numbers (:class:`PlainLogFormatter`)."""
    cb = fig.colorbar(mappable, **kw)
    if isinstance(mappable.norm, LogNorm):
        cb.formatter = PlainLogFormatter(labelOnlyBase=False)
        cb.minorformatter = PlainLogFormatter(labelOnlyBase=False)
    return cb


def cell_edges(centres) -> np.ndarray:
    """Edges of the cells around grid ``centres`` (midpoints; a single centre gets a
    cell of width 10 % of its magnitude, or 1 at zero)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        h = 0.05 * abs(c[0]) or 0.5
        return np.array([c[0] - h, c[0] + h])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def status_masks(values, *statuses) -> dict[str, np.ndarray]:
    """Boolean masks ``not settled``, ``failed`` and ``no value`` over a grid.

    Parameters
    ----------
    values : ndarray
        The plotted quantity (NaN where there is none).
    *statuses : ndarray
        Status codes of the simulations behind each point (0 settled, 1 not settled by
        t_max, >= 2 failed); a point is failed if any of them failed, else not settled
        if any did not settle.  Without statuses, a non-finite value is "not settled".

    Returns
    -------
    dict
        The three masks (disjoint), each of the shape of ``values``.
    """
    v = np.asarray(values, dtype=float)
    if statuses:
        st = [np.broadcast_to(np.asarray(s), v.shape) for s in statuses]
        failed = np.zeros(v.shape, dtype=bool)
        not_settled = np.zeros(v.shape, dtype=bool)
        for s in st:
            failed |= (s != _SETTLED) & (s != _NOT_SETTLED)
            not_settled |= s == _NOT_SETTLED
        not_settled &= ~failed
    else:
        failed = np.zeros(v.shape, dtype=bool)
        not_settled = ~np.isfinite(v)
    no_value = ~np.isfinite(v) & ~failed & ~not_settled
    return {
        NOT_SETTLED_STYLE[0]: not_settled,
        FAILED_STYLE[0]: failed,
        NO_VALUE_STYLE[0]: no_value,
    }


def _mark_cells(ax, xe, ye, masks: dict[str, np.ndarray]) -> list[Patch]:
    """Hatch the cells of each mask; return the legend handles (with counts)."""
    handles = []
    for label, face, hatch in (NOT_SETTLED_STYLE, FAILED_STYLE, NO_VALUE_STYLE):
        mask = masks.get(label)
        if mask is None or not mask.any():
            continue
        iy, ix = np.nonzero(mask)
        rects = [
            Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j])
            for j, i in zip(iy, ix, strict=True)
        ]
        ax.add_collection(
            PatchCollection(rects, facecolor=face, edgecolor="0.3", hatch=hatch, linewidth=0.3)
        )
        handles.append(
            Patch(facecolor=face, edgecolor="0.3", hatch=hatch, label=f"{label} ({mask.sum()})")
        )
    return handles


def grid_map(
    fig,
    ax,
    x,
    y,
    values,
    masks,
    *,
    cmap: str,
    log: bool = False,
    label: str = "",
    empty: str = "",
    norm: Normalize | None = None,
) -> list[Patch]:
    """A colour map of ``values`` (shape (len(y), len(x))) over cell edges, the masked
    cells hatched, a colour bar when there is a finite value, else the ``empty`` note.
    With ``norm`` (a scale shared by several maps), that scale and no colour bar."""
    xe, ye = cell_edges(x), cell_edges(y)
    v = finite_or_nan(values)
    own = norm is None
    norm = color_norm(v, log=log) if own else norm
    if norm is not None and np.isfinite(v).any():
        pc = ax.pcolormesh(xe, ye, np.ma.masked_invalid(v), cmap=cmap, norm=norm, rasterized=True)
        if own:
            colorbar(fig, pc, ax=ax, label=label)
    else:
        ax.text(0.5, 0.5, empty or "no finite value", transform=ax.transAxes,
                ha="center", va="center", fontsize=9, wrap=True,
                bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.5"})  # fmt: skip
    handles = _mark_cells(ax, xe, ye, masks)
    ax.update_datalim([(xe.min(), ye.min()), (xe.max(), ye.max())])
    ax.autoscale_view()
    return handles


def t_end_note(ds, var: str = "t_end") -> str:
    """``" (simulations stopped by t = ... s; raise solver.t_max)"`` if known."""
    if var in ds.variables:
        t = finite_or_nan(ds[var].values)
        if np.isfinite(t).any():
            return f" (simulations stopped by t = {np.nanmax(t):.3g} s; raise solver.t_max)"
    return " (raise solver.t_max)"


# --- single responses ------------------------------------------------------------------


def plot_response(
    t: np.ndarray,
    z1: np.ndarray,
    *,
    z2: np.ndarray | None = None,
    band: float | None = None,
    settling_time: float | None = None,
    title: str = "Free response of the platform",
    note: str | None = None,
    name: str = "response",
) -> Figure:
    """Figs. 11-12: z1 (and the TMD's z2) against time, settling band and time marked.

    Returns the figure (unsaved: pass it to :func:`save`).

    Parameters
    ----------
    t : ndarray, shape (n,), s
    z1 : ndarray, shape (n,), m
    z2 : ndarray, shape (n,), m, optional
    band : float, m, optional
        Half-width of the settling band (not drawn if not finite).
    settling_time : float, s, optional
        Marked if finite.
    title : str
    note : str, optional
        A status to show in the legend, e.g. ``"not settled by t_max"``.
    name : str
        What the figure is called in the error if it cannot be drawn (e.g. the file
        name it is meant for).

    Notes
    -----
    Non-finite samples are left out of the lines; a response with none left says so.
    """
    with drawing(name):
        t = finite_or_nan(t)
        y1 = finite_or_nan(z1) * 1e3
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(t, y1, lw=0.8, label="platform $z_1$")
        finite = bool((np.isfinite(t) & np.isfinite(y1)).any())
        if z2 is not None:
            y2 = finite_or_nan(z2) * 1e3
            ax.plot(t, y2, lw=0.6, alpha=0.7, label="TMD mass $z_2$")
            finite = finite or bool((np.isfinite(t) & np.isfinite(y2)).any())
        if band is not None and np.isfinite(band):
            ax.axhspan(-band * 1e3, band * 1e3, color="tab:green", alpha=0.2,
                       label="settling band")  # fmt: skip
        if settling_time is not None and np.isfinite(settling_time):
            ax.axvline(settling_time, color="k", ls="--", lw=0.8)
            ax.annotate(
                f"$t_s$ = {settling_time:.3f} s",
                (settling_time, 0),
                xytext=(5, 10),
                textcoords="offset points",
            )
        if note:
            ax.plot([], [], " ", label=note)
        if not finite:
            ax.text(0.5, 0.5, "no finite samples in this response", transform=ax.transAxes,
                    ha="center", va="center")  # fmt: skip
        ax.set_xlabel("time $t$ (s)")
        ax.set_ylabel("displacement (mm)")
        ax.set_title(title)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
    return fig


# --- study figures: functions of results datasets ------------------------------------

FORMATS = ("png", "svg")

#: The formats :func:`save_figures` writes when given none (:func:`figure_formats`).
_FORMATS: ContextVar[tuple[str, ...]] = ContextVar("figure_formats", default=FORMATS)


@contextmanager
def figure_formats(formats: Sequence[str]) -> Iterator[None]:
    """While open, :func:`save_figures` called without ``formats`` writes ``formats``
    (e.g. ``("png",)``: ``reproduce`` without ``--svg``) instead of :data:`FORMATS`."""
    token = _FORMATS.set(tuple(formats))
    try:
        yield
    finally:
        _FORMATS.reset(token)


def _paths(out_dir: str | Path, stem: str, formats: Sequence[str] = FORMATS) -> list[Path]:
    return [Path(out_dir) / f"{stem}.{f}" for f in formats]


def _legend_if_any(ax, **kw) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(**kw)


def plot_model_curves(ds) -> dict[str, Figure]:
    """Figs. 6 and 7 from a ``model_curves`` dataset (file stem -> figure, unsaved)."""
    figs: dict[str, Figure] = {}
    with drawing("fig06_spring_force"):
        z = finite_or_nan(ds["z"].values)
        fig, ax = plt.subplots(figsize=(6, 4))
        for k, f in zip(ds["stiffness"].values, ds["spring_force"].values, strict=True):
            ax.plot(z, finite_or_nan(f), label=f"$k_c$ = {k:g} N/m")
        ax.set_xlabel("platform displacement $z$ (m)")
        ax.set_ylabel("spring force along $z$ (N)")
        ax.set_title(
            f"Fig. 6: one cable, $l_0$ = {ds.attrs['rest_length']:.4f} m, "
            f"pretension {ds.attrs['pretension']:g} N"
        )
        _legend_if_any(ax, fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
    figs["fig06_spring_force"] = fig
    with drawing("fig07_damper_force"):
        fig, ax = plt.subplots(figsize=(6, 4))
        for v, f in zip(ds["velocity"].values, ds["damper_force"].values, strict=True):
            ax.plot(z, finite_or_nan(f), label=f"$dz/dt$ = {v:g} m/s")
        ax.set_xlabel("platform displacement $z$ (m)")
        ax.set_ylabel("damper force along $z$ (N)")
        ax.set_title(f"Fig. 7: one cable, $b_c$ = {ds.attrs['cable_damping']:.4f} N s/m")
        _legend_if_any(ax, fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
    figs["fig07_damper_force"] = fig
    return figs


def _status_note(ds, label: str) -> str | None:
    var = f"status_{label}"
    if var not in ds.variables:
        return None
    s = int(ds[var].values)
    if s == _SETTLED:
        return None
    return "not settled by t_max" if s == _NOT_SETTLED else f"failed (status {s})"


def plot_responses(ds) -> dict[str, Figure]:
    """Figs. 11-12 (one figure per labelled response) from a ``responses`` dataset
    (file stem -> figure, unsaved)."""
    figs: dict[str, Figure] = {}
    names = {"no_tmd": "fig11_response_no_tmd", "tmd": "fig12_response_tmd"}
    for label in ds.attrs["labels"].split():
        stem = names.get(label, f"response_{label}")
        with drawing(stem):
            has_tmd = bool(ds.attrs.get(f"{label}_tmd_enabled", 1))
            ts = float(ds[f"settling_time_{label}"])
            title = "Free response without TMD" if not has_tmd else (
                f"Free response with TMD: $m_a$ = {ds.attrs[f'{label}_tmd_mass']:.4g} kg, "
                f"$k_a$ = {ds.attrs[f'{label}_tmd_stiffness']:.4g} N/m, "
                f"$b_a$ = {ds.attrs[f'{label}_tmd_damping']:.4g} N s/m"
            )  # fmt: skip
            t = ds[f"time_{label}"].values
            z1 = ds[f"z1_{label}"].values
            z2 = ds[f"z2_{label}"].values if has_tmd else None
            band = float(ds[f"band_{label}"])
        figs[stem] = plot_response(
            t,
            z1,
            z2=z2,
            band=band,
            settling_time=ts if np.isfinite(ts) else None,
            title=title,
            note=_status_note(ds, label),
            name=f"{stem}.png",
        )
    return figs


#: How the mass-ratio figure draws each tuning: (label, colour, line style, marker).
TUNING_STYLES = {
    "den_hartog": ("Den Hartog (H-infinity)", "tab:blue", "-", "o"),
    "h2": ("H2 (impulse)", "tab:orange", "--", "s"),
    "max_decay": ("maximum decay rate", "tab:green", "-.", "^"),
    "max_decay_refined": ("maximum decay rate, refined for b_e", "tab:olive", (0, (1, 1)), "v"),
    "time_domain_optimum": ("time-domain optimum", "k", ":", "*"),
}


def plot_linear(ds) -> dict[str, Figure]:
    """The natural-frequency map and the mass-ratio figure from a ``linear`` dataset
    (``linear_frequency_map`` and ``linear_mass_ratio`` -> figure, unsaved).

    The mass-ratio figure has three panels against mu = m_a / m_e: k_a, b_a and the
    settling time of each tuning (the closed forms and the time-domain optimum).
    Tunings that did not settle are left out of the settling-time panel and counted in
    its legend; a time-domain optimum on the edge of its search box is drawn hollow.
    """
    figs: dict[str, Figure] = {}
    with drawing("linear_frequency_map"):
        hz = finite_or_nan(ds["natural_frequency"].values) / (2 * np.pi)
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        grid_map(fig, ax, ds["x"].values, ds["y"].values, hz, {}, cmap="cividis",
                  label="natural frequency (Hz)", empty="no finite frequency")  # fmt: skip
        ax.plot(ds.attrs["pose_x"], ds.attrs["pose_y"], "r+", ms=10, mew=2,
                label=f"configured pose: {ds.attrs['natural_frequency'] / (2 * np.pi):.3f} Hz")  # fmt: skip
        ax.set_aspect("equal")
        ax.set_xlabel("platform $x$ (m)")
        ax.set_ylabel("platform $y$ (m)")
        ax.set_title(
            r"Linearised natural frequency $\sqrt{k_e / m_e}$, $k_e = \sum_i p_{t,i} / l_{0,i}$",
            fontsize=10,
        )
        ax.legend(fontsize=7, loc="lower left")
        fig.tight_layout()
    figs["linear_frequency_map"] = fig

    with drawing("linear_mass_ratio"):
        mu = np.asarray(ds["mass_ratio"].values, dtype=float)
        names = [str(n) for n in ds["tuning"].values]
        edge = np.asarray(ds["at_edge"].values, dtype=bool)
        fig, axes = plt.subplots(1, 3, figsize=(13, 4))
        for j, name in enumerate(names):
            label, colour, ls, marker = TUNING_STYLES.get(name, (name, None, "-", "."))
            k = finite_or_nan(ds["tmd_stiffness"].values[:, j])
            b = finite_or_nan(ds["tmd_damping"].values[:, j])
            ts = finite_or_nan(ds["settling_time"].values[:, j])
            optimum = name == "time_domain_optimum"
            n_bad = int((~np.isfinite(ts)).sum())
            lab_t = label + (f" ({n_bad} not settled)" if n_bad else "")
            for ax, v, lab in ((axes[0], k, label), (axes[1], b, label), (axes[2], ts, lab_t)):
                ax.plot(mu, v, ls=ls, color=colour, marker=marker, ms=8 if optimum else 5,
                        lw=1.0, label=lab)  # fmt: skip
                if optimum and edge.any():
                    ax.plot(mu[edge], v[edge], marker, ms=12, mfc="none", color="tab:red",
                            label="optimum on the search box's edge" if ax is axes[0] else None)  # fmt: skip
        t0 = float(ds["settling_time_no_tmd"].values)
        for ax, ylab in zip(
            axes, ("$k_a$ (N/m)", "$b_a$ (N s/m)", "settling time (s)"), strict=True
        ):
            ax.set_xlabel(r"mass ratio $\mu = m_a / m_e$")
            ax.set_ylabel(ylab)
            ax.grid(alpha=0.3)
        if np.isfinite(finite_or_nan(ds["settling_time"].values)).any():
            axes[2].set_yscale("log")
        axes[0].legend(fontsize=7)
        axes[2].legend(fontsize=7)
        model = ds.attrs.get("model", "nonlinear")
        axes[0].set_title("TMD stiffness")
        axes[1].set_title("TMD damping")
        axes[2].set_title(
            f"Settling time ({model} model"
            + (f"; no TMD {t0:.1f} s)" if np.isfinite(t0) else "; no TMD: not settled)"),
            fontsize=10,
        )
        fig.suptitle(
            f"Closed-form tunings vs the time-domain optimum at ({ds.attrs['pose_x']:g}, "
            f"{ds.attrs['pose_y']:g}) m, $k_e$ = {ds.attrs['linear_stiffness']:.1f} N/m",
            fontsize=10,
        )
        fig.tight_layout()
    figs["linear_mass_ratio"] = fig
    return figs


def plot_calibration(ds) -> dict[str, Figure]:
    """The calibration's figures from a ``calibration`` dataset:
    ``calibration_profile`` (the best objective at each fixed impulse J, and the other
    fitted parameters there) and ``calibration_landscape`` (every evaluated point of the
    best variant, projected on (J, b_a) and (J, band), coloured by the objective)."""
    figs: dict[str, Figure] = {}
    names = [str(p) for p in ds["parameter"].values]
    i_best = int(np.nanargmin(ds["objective"].values))
    best = ds["fitted"].values[i_best]
    tol = float(ds.attrs["tolerance"])
    with drawing("calibration_profile"):
        fig, axes = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
        j = np.asarray(ds["profile_impulse"].values, dtype=float)
        f = finite_or_nan(ds["profile_objective"].values)
        ax = axes[0]
        if j.size:
            ax.plot(j, f, "o-", color="tab:blue", label="best objective at fixed J")
        ax.plot([best[names.index("impulse")]], [ds["objective"].values[i_best]], "r*", ms=14,
                label=f"best fit ({ds.attrs['best_variant']})")  # fmt: skip
        ax.axhline(3 * tol**2, color="0.5", ls="--", lw=1,
                   label=f"every target within {100 * tol:g} % (3 tol$^2$)")  # fmt: skip
        ax.set_yscale("log")
        ax.set_ylabel(r"objective $r_0^2 + r_1^2 + r_2^2$")
        ax.set_xscale("log")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        ax.set_title(f"Profile over the impulse J ({ds.attrs['best_variant']})", fontsize=10)
        ax = axes[1]
        px = np.asarray(ds["profile_x"].values, dtype=float)
        for name, style in (("air_damping", "s-"), ("tmd_damping", "o-"), ("band", "^-")):
            if j.size:
                ax.plot(j, px[:, names.index(name)], style, label=name.replace("_", " "))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("impulse J (N s)")
        ax.set_ylabel("fitted value (SI)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
    figs["calibration_profile"] = fig
    with drawing("calibration_landscape"):
        mine = ds["sample_variant"].values == i_best
        x = np.asarray(ds["sample_x"].values, dtype=float)[mine]
        f = np.asarray(ds["sample_objective"].values, dtype=float)[mine]
        order = np.argsort(-f)
        x, f = x[order], f[order]
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
        norm = LogNorm(vmin=max(float(np.nanmin(f)), 1e-8), vmax=max(float(np.nanmax(f)), 1e-7))
        for ax, name in zip(axes, ("tmd_damping", "band"), strict=True):
            sc = ax.scatter(x[:, names.index("impulse")], x[:, names.index(name)], c=f, s=6,
                            norm=norm, cmap="viridis_r")  # fmt: skip
            ax.plot(best[names.index("impulse")], best[names.index(name)], "r*", ms=14)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("impulse J (N s)")
            ax.set_ylabel(name.replace("_", " ") + " (SI)")
            ax.grid(alpha=0.3, which="both")
        colorbar(fig, sc, ax=axes, label="objective")
        fig.suptitle(f"Every evaluated point ({ds.attrs['best_variant']}, {int(mine.sum())} "
                     "points; best on top)", fontsize=10)  # fmt: skip
    figs["calibration_landscape"] = fig
    return figs


def plot_measured(ds) -> dict[str, Figure]:
    """``measured_fit``: the measured z1 and the fitted model, and the residual."""
    with drawing("measured_fit"):
        t = ds["time"].values
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        axes[0].plot(t, ds["z1_measured"].values * 1e3, ".", ms=2, color="0.4", label="measured")
        axes[0].plot(t, ds["z1_fitted"].values * 1e3, "-", color="tab:red", lw=1, label="fitted")
        axes[0].set_ylabel("$z_1$ (mm)")
        axes[0].legend(fontsize=8)
        axes[1].plot(t, (ds["z1_measured"].values - ds["z1_fitted"].values) * 1e3, ".", ms=2)
        axes[1].set_ylabel("residual (mm)")
        axes[1].set_xlabel("time (s)")
        axes[0].set_title(f"Least-squares fit (rms residual {ds.attrs['rms_residual']:.3g} m)",
                          fontsize=10)  # fmt: skip
        for ax in axes:
            ax.grid(alpha=0.3)
        fig.tight_layout()
    return {"measured_fit": fig}


#: Labels of the optimize study's compared designs and robust designs.
OPTIMIZE_LABELS = {
    "optimum": "optimum (this search)",
    "paper_tmd": "paper's TMD (0.057 kg, 22.6 N/m)",
    "sweep_optimum": "sweep optimum (grid, fixed b_a)",
    "den_hartog": "Den Hartog",
    "h2": "H2",
    "max_decay": "maximum decay",
    "pose_optimal": "optimal at the configured pose",
    "workspace_robust": "workspace-robust (worst case)",
}


def plot_optimize(ds) -> dict[str, Figure]:
    """The figures of an ``optimize`` dataset (file stem -> figure, unsaved).

    ``optimize_convergence``: the best objective after each batch (evolution, then
    polish); ``optimize_comparison``: settling and certified time at the configured pose
    of each compared design (unsettled ones marked); with the robust study,
    ``optimize_workspace`` (each design's settling time over the workspace grid, one
    colour scale) and ``optimize_detuning`` (the worst-case settling time over the
    optimize pose grid with the mass and stiffness off); with the front,
    ``optimize_pareto`` (objective against mass ratio, coloured by stroke).
    """
    figs: dict[str, Figure] = {}
    metric = ds.attrs.get("metric", "settling")
    with drawing("optimize_convergence"):
        h = finite_or_nan(ds["history"].values)
        phase = np.asarray(ds["history_phase"].values).astype(str)
        fig, ax = plt.subplots(figsize=(6, 4))
        n = np.arange(h.size)
        for ph, style in (("evolution", "o-"), ("polish", "s-")):
            sel = phase == ph
            if sel.any():
                ax.plot(n[sel], h[sel], style, ms=3, label=ph)
        if np.isfinite(h).any() and np.nanmin(h) > 0:
            ax.set_yscale("log")
        ax.set_xlabel("batch (initial population, generations, polish grids)")
        ax.set_ylabel(f"best objective ({metric} time, s)")
        ax.set_title(f"Search convergence: objective '{ds.attrs['objective']}'", fontsize=10)
        ax.grid(alpha=0.3)
        _legend_if_any(ax, fontsize=8)
        fig.tight_layout()
    figs["optimize_convergence"] = fig

    with drawing("optimize_comparison"):
        names = [str(v) for v in ds["compared"].values]
        ts = finite_or_nan(ds["compared_settling_time"].values)
        tc = finite_or_nan(ds["compared_certified_time"].values)
        fig, ax = plt.subplots(figsize=(7, 4))
        y = np.arange(len(names))
        ax.barh(y - 0.2, np.nan_to_num(ts), 0.4, label="settling time")
        ax.barh(y + 0.2, np.nan_to_num(tc), 0.4, label="certified time")
        for i in np.flatnonzero(~np.isfinite(ts)):
            ax.text(0, y[i] - 0.2, " not settled", va="center", fontsize=7)
        ax.set_yticks(y, [OPTIMIZE_LABELS.get(n, n) for n in names], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("time (s)")
        ax.set_title(f"At the configured pose ({ds.attrs['pose_x']:g}, {ds.attrs['pose_y']:g}) m",
                     fontsize=10)  # fmt: skip
        ax.grid(alpha=0.3, axis="x")
        ax.legend(fontsize=8)
        fig.tight_layout()
    figs["optimize_comparison"] = fig

    if "design_tmd" in ds:
        designs = [str(v) for v in ds["design"].values]
        with drawing("optimize_workspace"):
            ws = finite_or_nan(ds["workspace_settling_time"].values)
            fig, axes = plt.subplots(1, len(designs), figsize=(5 * len(designs), 4.3))
            axes = np.atleast_1d(axes)
            for d, ax in enumerate(axes):
                masks = {"not settled": ~np.isfinite(ws[d])}
                handles = grid_map(fig, ax, ds["x"].values, ds["y"].values, ws[d], masks,
                                    cmap="viridis", log=True, label="settling time (s)")  # fmt: skip
                if handles:
                    ax.legend(handles=handles, fontsize=7, loc="lower left")
                worst = np.nanmax(ws[d]) if np.isfinite(ws[d]).any() else np.nan
                ax.set_title(f"{OPTIMIZE_LABELS.get(designs[d], designs[d])}\nworst {worst:.3g} s",
                             fontsize=9)  # fmt: skip
                ax.set_aspect("equal")
                ax.set_xlabel("platform $x$ (m)")
                ax.set_ylabel("platform $y$ (m)")
            fig.tight_layout()
        figs["optimize_workspace"] = fig

        with drawing("optimize_detuning"):
            err = 100 * np.asarray(ds["mass_error"].values, dtype=float)
            det = finite_or_nan(ds["detuning_worst"].values)
            fig, axes = plt.subplots(1, len(designs), figsize=(5 * len(designs), 4.3))
            axes = np.atleast_1d(axes)
            for d, ax in enumerate(axes):
                grid_map(fig, ax, err, err, det[d], {}, cmap="magma_r", log=True,
                          label="worst over the pose grid (s)")  # fmt: skip
                ax.set_xlabel("stiffness error (%)")
                ax.set_ylabel("mass error (%)")
                ax.set_title(OPTIMIZE_LABELS.get(designs[d], designs[d]), fontsize=9)
            fig.suptitle("Detuning: worst-case settling time with the TMD's mass and stiffness off",
                         fontsize=10)  # fmt: skip
            fig.tight_layout()
        figs["optimize_detuning"] = fig

    if "front_tmd" in ds:
        with drawing("optimize_pareto"):
            mu = finite_or_nan(ds["front_mass_ratio"].values)
            f = finite_or_nan(ds["front_objective"].values)
            st = finite_or_nan(ds["front_stroke"].values)
            fig, ax = plt.subplots(figsize=(6, 4.3))
            if mu.size:
                sc = ax.scatter(mu, f, c=st, cmap="viridis", s=22, zorder=3)
                fig.colorbar(sc, ax=ax, label="TMD stroke max |z2 - z1| (m)")
                ax.plot(mu, f, "-", color="0.6", lw=0.8)
                if np.isfinite(f).any() and np.nanmin(f) > 0:
                    ax.set_yscale("log")
            else:
                ax.text(0.5, 0.5, "no feasible point", transform=ax.transAxes, ha="center")
            ax.set_xlabel(r"mass ratio $m_a / m_e$")
            ax.set_ylabel(f"objective '{ds.attrs['objective']}' ({metric} time, s)")
            ax.set_title("Pareto front (NSGA-II)", fontsize=10)
            ax.grid(alpha=0.3)
            fig.tight_layout()
        figs["optimize_pareto"] = fig
    return figs


def close_figures(figs: dict[str, Figure]) -> None:
    """Close every figure of ``figs`` (after an error while drawing more)."""
    for fig in figs.values():
        plt.close(fig)
