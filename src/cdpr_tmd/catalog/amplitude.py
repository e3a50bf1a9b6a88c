"""The amplitude dependence (``cdpr-tmd amplitude``, ``docs/calibration.md``): the
backbone curve of the platform (no TMD, no damping) and the time-domain optimum TMD
against the impulse.  Part of the paper's section of ``reproduce`` (not one of the
studies it runs after the paper's)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import amplitude_axes, amplitude_study_size
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import (  # pyplot with the Agg backend set
    drawing,
    plt,
)
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.amplitude import SCHEMA, amplitude_key, run_amplitude_study


@dataclass(frozen=True)
class AmplitudeSettings:
    """The study's inputs: the case, its grids (``axes``: :func:`~cdpr_tmd.config.grids.amplitude_axes`:
    impulses and backbone impulses in N s, stiffness N/m, damping N s/m, periods), the
    size and the configuration text."""

    case: Case
    axes: Any
    size: int
    toml: str


def settings(r: Resolved) -> AmplitudeSettings:
    """From ``[amplitude]``, every grid checked (ConfigError naming the key)."""
    return AmplitudeSettings(r.case, amplitude_axes(r.raw), amplitude_study_size(r.raw), r.toml)


def key(s: AmplitudeSettings) -> str:
    return amplitude_key(s.case, s.axes, s.toml)


def compute(s: AmplitudeSettings, backend, progress):
    return run_amplitude_study(s.case, s.axes, config_toml=s.toml, created=utc_now(),
                               progress=progress, backend=backend)  # fmt: skip


def amplitude_summary(ds: xr.Dataset) -> dict:
    """JSON-ready summary of an amplitude dataset: the backbone (impulse N s, amplitude m,
    frequency and harmonic-balance frequency rad/s), the optimum per impulse (N/m, N s/m)
    and the reference tunings."""
    a = ds.attrs
    return {
        "linear_frequency": float(a["linear_frequency"]),
        "cubic_stiffness": float(a["cubic_stiffness"]),
        "backbone": [
            {"impulse": float(j), "amplitude": float(x), "frequency": _num(w),
             "harmonic_balance": _num(h)}
            for j, x, w, h in zip(ds["backbone_impulse"].values, ds["backbone_amplitude"].values,
                                  ds["backbone_frequency"].values,
                                  ds["harmonic_balance_frequency"].values, strict=True)
        ],
        "optimum": [
            {"impulse": float(j), "no_tmd_peak": _num(p), "optimum_stiffness": _num(k),
             "joint_stiffness": _num(kj), "joint_damping": _num(bj),
             "den_hartog_at_peak": _num(d)}
            for j, p, k, kj, bj, d in zip(ds["impulse"].values, ds["no_tmd_peak"].values,
                                          ds["optimum_stiffness"].values,
                                          ds["joint_stiffness"].values,
                                          ds["joint_damping"].values,
                                          ds["den_hartog_at_peak"].values, strict=True)
        ],
        "tmd_mass": float(a["tmd_mass"]),
        "configured_tmd_damping": float(a["configured_tmd_damping"]),
        "den_hartog_stiffness": float(a["den_hartog_stiffness"]),
        "paper_stiffness": float(a["paper_stiffness"]),
        "paper_stiffness_frequency": float(a["paper_stiffness_frequency"]),
        "paper_stiffness_amplitude": _num(a["paper_stiffness_amplitude"]),
        "paper_stiffness_impulse": _num(a["paper_stiffness_impulse"]),
        "n_simulations": int(a["n_simulations"]),
    }  # fmt: skip


def summarise(s: AmplitudeSettings, ds) -> dict:
    """:func:`amplitude_summary` with ``paragraph`` (the report's text)."""
    out = amplitude_summary(ds)
    out["paragraph"] = amplitude_paragraph(out)
    return out


def lines(s: dict) -> list[str]:
    out = []
    for b in s["backbone"][:: max(1, len(s["backbone"]) // 8)]:
        out.append(f"  amplitude {b['amplitude'] * 1e3:9.4g} mm: {fmt(b['frequency'])} rad/s")
    for o in s["optimum"]:
        out.append(f"  J {o['impulse']:8.4g} N s: optimum k_a {fmt(o['optimum_stiffness'])} "
                   f"N/m (joint {fmt(o['joint_stiffness'])} N/m, "
                   f"{fmt(o['joint_damping'])} N s/m)")  # fmt: skip
    out.append(s["paragraph"])
    return out


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """``amplitude``: the backbone curve (free-oscillation frequency against amplitude,
    with the linear frequency and the harmonic-balance estimate) and the optimum TMD
    stiffness against the impulse (with Den Hartog's and the paper's)."""
    with drawing("amplitude"):
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
        ax = axes[0]
        a = ds["backbone_amplitude"].values * 1e3
        ax.plot(
            a,
            ds["backbone_frequency"].values,
            "o-",
            ms=4,
            label="nonlinear model (zero crossings)",
        )
        ax.plot(a, ds["harmonic_balance_frequency"].values, "--", label="harmonic balance (cubic)")
        ax.axhline(ds.attrs["linear_frequency"], color="k", lw=1,
                   label=f"linear sqrt(k_e/m_e) = {ds.attrs['linear_frequency']:.3f} rad/s")  # fmt: skip
        ax.axhline(ds.attrs["paper_stiffness_frequency"], color="tab:red", ls=":",
                   label="platform frequency Den Hartog tunes to 22.6 N/m")  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("amplitude max |z1| (mm)")
        ax.set_ylabel("free-oscillation frequency (rad/s)")
        ax.set_title("Backbone curve (no TMD, no damping)", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        ax = axes[1]
        j = ds["impulse"].values
        ax.plot(j, ds["optimum_stiffness"].values, "o-",
                label=f"optimum k_a at b_a = {ds.attrs['configured_tmd_damping']:g} N s/m")  # fmt: skip
        ax.plot(j, ds["joint_stiffness"].values, "s--", label="optimum over (k_a, b_a)")
        ax.axhline(ds.attrs["den_hartog_stiffness"], color="k", lw=1,
                   label=f"Den Hartog (linear) {ds.attrs['den_hartog_stiffness']:.2f} N/m")  # fmt: skip
        ax.axhline(ds.attrs["paper_stiffness"], color="tab:red", ls=":", label="paper 22.6 N/m")
        ax.set_xscale("log")
        ax.set_xlabel("impulse J (N s)")
        ax.set_ylabel("TMD stiffness k_a (N/m)")
        ax.set_title(f"Optimum TMD at m_a = {ds.attrs['tmd_mass']:g} kg", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        fig.tight_layout()
    return {"amplitude": fig}


def amplitude_paragraph(s: dict) -> str:
    """The report's paragraph on the amplitude dependence, from
    :func:`cdpr_tmd.catalog.amplitude.amplitude_summary` (formats only)."""
    bb = s["backbone"]
    w0 = s["linear_frequency"]
    small, large = bb[0], bb[-1]
    opt = [o for o in s["optimum"] if o["optimum_stiffness"] is not None]
    a_need = s["paper_stiffness_amplitude"]
    j_need = s["paper_stiffness_impulse"]
    text = (
        f"The cables harden with the amplitude: the platform's free oscillation (no TMD, no "
        f"damping) runs at {small['frequency']:.6g} rad/s at {small['amplitude'] * 1e3:.3g} mm, "
        f"the linear sqrt(k_e/m_e) = {w0:.6g} rad/s, and at {large['frequency']:.4g} rad/s at "
        f"{large['amplitude'] * 1e3:.3g} mm (cubic coefficient k3 = {s['cubic_stiffness']:.4g} "
        f"N/m^3). Den Hartog's tuning for m_a = {s['tmd_mass']:g} kg on the linear platform is "
        f"{s['den_hartog_stiffness']:.2f} N/m; it would be the paper's {s['paper_stiffness']:g} "
        f"N/m on a platform at {s['paper_stiffness_frequency']:.3f} rad/s "
        f"({100 * (s['paper_stiffness_frequency'] / w0 - 1):.1f} % above the linear frequency), "
        "which the backbone reaches at an amplitude of "
        + (f"{a_need * 1e3:.1f} mm." if a_need is not None else "more than the largest simulated.")
    )
    if opt:
        ks = [o["optimum_stiffness"] for o in opt]
        text += (
            f" The time-domain optimum k_a at b_a = {s['configured_tmd_damping']:g} N s/m goes "
            f"from {ks[0]:.1f} N/m at J = {opt[0]['impulse']:.3g} N s to a largest "
            f"{max(ks):.1f} N/m (J = {opt[int(np.argmax(ks))]['impulse']:.3g} N s) and "
            f"{ks[-1]:.1f} N/m at J = {opt[-1]['impulse']:.3g} N s"
            + (f"; it reaches 22.6 N/m at J = {j_need:.3g} N s." if j_need is not None
               else "; it never reaches 22.6 N/m in this range.")
            + " With a band relative to the peak the settling time is decided at the end of "
            "the decay, at a few per cent of the peak, where the platform is nearly linear: "
            "the optimum stays near Den Hartog's tuning however large the impulse. The "
            "paper's 22.6 N/m needs the decay to end at a large amplitude (a wide band, or "
            "an absolute band with a large impulse: docs/calibration.md)."
        )  # fmt: skip
    return text


def report(s: dict) -> list[tuple]:
    """The report's section on the amplitude dependence (``cdpr-tmd amplitude``)."""
    return [("h2", "Amplitude dependence: backbone curve and optimum TMD against the impulse"),
            ("p", s["paragraph"])]  # fmt: skip


STUDY = Study(
    name="amplitude",
    title="cdpr-tmd: backbone curve and optimum TMD against the impulse",
    help="backbone curve and the optimum TMD against the impulse size",
    docs="docs/calibration.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="amplitude.n_impulses/amplitude.stiffness_step",
    size_detail=lambda s: (
        f"{s.axes['backbone_impulses'].size} backbone points + {s.axes['impulses'].size} "
        f"impulses x (1 + {s.axes['stiffness'].size} stiffnesses x "
        f"({s.axes['damping'].size} dampings + 1))"
    ),
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    in_reproduce=False,
    tiny=(
        "amplitude.n_impulses=2",
        "amplitude.backbone_points=3",
        "amplitude.backbone_periods=3",
        "amplitude.stiffness_min=16",
        "amplitude.stiffness_max=20",
        "amplitude.stiffness_step=2",
        "amplitude.n_dampings=2",
    ),
)
