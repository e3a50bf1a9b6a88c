"""The amplitude dependence (``cdpr-tmd amplitude``, ``docs/calibration.md``): the
backbone curve of the platform (no TMD, no damping) and the time-domain optimum TMD
against the impulse.  Part of the paper's section of ``reproduce`` (not one of the
studies it runs after the paper's)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import xarray as xr

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import amplitude_axes, amplitude_study_size
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import plot_amplitude
from cdpr_tmd.output.report import amplitude_blocks, amplitude_paragraph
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


STUDY = Study(
    name="amplitude",
    title="cdpr-tmd: backbone curve and optimum TMD against the impulse",
    help="backbone curve and the optimum TMD against the impulse size",
    docs="docs/calibration.md",
    settings=settings,
    size=lambda s: s.size,
    size_keys="amplitude.n_impulses/amplitude.stiffness_step",
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=plot_amplitude,
    report=amplitude_blocks,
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
