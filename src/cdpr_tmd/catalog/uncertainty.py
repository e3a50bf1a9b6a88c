"""The uncertainty study (``cdpr-tmd uncertainty``, ``docs/uncertainty.md``): the
configured design under the distributions of ``[uncertainty.distributions]``: Monte
Carlo statistics of the settling time with confidence intervals, their convergence,
and (``uncertainty.sensitivity_samples`` > 0) the Sobol' indices."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, Study
from cdpr_tmd.config.grids import optimize_bounds
from cdpr_tmd.config.keys import DEFAULT_MAX_SIMULATIONS
from cdpr_tmd.config.uncertainty import Distribution, check_samples, distributions
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import drawing, plt  # pyplot, Agg backend
from cdpr_tmd.output.report import fmt_num
from cdpr_tmd.output.text import fmt
from cdpr_tmd.studies.optimize import Problem
from cdpr_tmd.studies.uncertainty import (
    SCHEMA,
    STATISTICS,
    check_design_relative,
    metric_names,
    run_uncertainty_study,
    saltelli_unit,
    settling_statistics,
    to_values,
    uncertainty_key,
    unit_samples,
    wilson_interval,
)


@dataclass(frozen=True)
class UncertaintySettings:
    """The study's inputs: the nominal case, the distributions, the Monte Carlo samples
    (n, d) and the Saltelli samples (N (d + 2), d, empty without sensitivity), in the
    keys' units, the spec (s), the sampler and seed, and the configuration text."""

    case: Case
    dists: tuple[Distribution, ...]
    values: np.ndarray
    sensitivity: np.ndarray
    spec: float
    sampler: str
    seed: int
    toml: str
    #: Our optimum's problem and search budget (``uncertainty.compare_optimum``), or None.
    optimum: tuple[Problem, dict] | None = None
    #: Why our optimum is not compared although asked (``Study.warnings``).
    notes: tuple[str, ...] = ()


def draw(raw, case: Case) -> tuple[tuple[Distribution, ...], np.ndarray, np.ndarray]:
    """The distributions of ``raw["uncertainty"]`` for ``case`` and their Monte Carlo
    and Saltelli samples, every sample checked against its key's range (ConfigError
    naming the key)."""
    u = raw["uncertainty"]
    dists = distributions(u["distributions"], case)
    d = len(dists)
    n_sens = int(u["sensitivity_samples"])
    if n_sens and n_sens & (n_sens - 1):
        raise ConfigError("uncertainty.sensitivity_samples",
                          f"must be 0 or a power of two (Saltelli's Sobol' points), got {n_sens}")  # fmt: skip
    n = int(u["samples"])
    limit = int(raw.get("limits", {}).get("max_simulations", DEFAULT_MAX_SIMULATIONS))
    if n + n_sens * (d + 2) > limit:  # before drawing them (memory)
        raise ConfigError("uncertainty.samples/uncertainty.sensitivity_samples",
                          f"the uncertainty study has {n} + {n_sens} x ({d} + 2) samples; at "
                          f"most limits.max_simulations = {limit} are allowed (raise it with "
                          "--set limits.max_simulations=N or in [limits])")  # fmt: skip
    values = to_values(dists, unit_samples(u["sampler"], n, d, int(u["seed"])))
    sens = (to_values(dists, saltelli_unit(d, n_sens, int(u["seed"]))) if n_sens
            else np.zeros((0, d)))  # fmt: skip
    check_samples(dists, values)
    check_samples(dists, sens)
    return dists, values, sens


def settings(r: Resolved) -> UncertaintySettings:
    """From ``[uncertainty]``: the samples are drawn here (cheap) and checked."""
    dists, values, sens = draw(r.raw, r.case)
    u = r.raw["uncertainty"]
    optimum, notes = None, ()
    if u["compare_optimum"]:
        try:
            optimum = _optimum(r, dists)
        except ConfigError as exc:
            notes = (f"our optimum is not compared ({exc})",)
    return UncertaintySettings(r.case, dists, values, sens, float(u["settling_spec"]),
                               str(u["sampler"]), int(u["seed"]), r.toml, optimum, notes)  # fmt: skip


def _optimum(r: Resolved, dists) -> tuple[Problem, dict]:
    """Our optimum's search: the TMD of least settling time at the configured pose in
    the ``[optimize]`` box, with its budget and metric (``docs/optimize.md``); a
    ConfigError when it cannot be compared (not one TMD, an absolute TMD distribution:
    the settings then say so in a warning and leave it out)."""
    if len(r.case.tmds) != 1:
        raise ConfigError("uncertainty.compare_optimum", "it is one TMD, the configuration "
                          f"has {len(r.case.tmds)}")  # fmt: skip
    check_design_relative(dists, "uncertainty.compare_optimum")
    o = r.raw["optimize"]
    lo, hi = optimize_bounds(r.raw)
    from cdpr_tmd.catalog.frequency import frf_fields

    problem = Problem(r.case, ((r.case.x, r.case.y),), "pose", o["metric"], lo, hi,
                      float(o["max_stroke"]), **frf_fields(r.raw))  # fmt: skip
    names = ("popsize", "generations", "seed", "polish_points", "polish_rounds", "polish_span",
             "candidates")  # fmt: skip
    return problem, {n: o[n] for n in names}


def key(s: UncertaintySettings) -> str:
    return uncertainty_key(s.case, s.values, s.sensitivity, s.spec, s.toml)


def compute(s: UncertaintySettings, backend, progress):
    return run_uncertainty_study(s.case, s.dists, s.values, spec=s.spec, sampler=s.sampler,
                                 seed=s.seed, sensitivity=s.sensitivity if s.sensitivity.size
                                 else None, optimum=s.optimum, config_toml=s.toml,
                                 created=utc_now(),
                                 backend=backend, progress=progress)  # fmt: skip


def _json(v):
    """Floats as JSON numbers, +-inf and NaN as None (nested)."""
    if isinstance(v, dict):
        return {k: _json(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json(x) for x in v]
    if isinstance(v, float):
        return _num(v)
    return v


def summary_of(ds) -> dict:
    """The JSON-ready numbers of an uncertainty results file: ``n``, ``mean``, ``std``,
    ``quantiles`` {p50, p90, p99}, ``p_spec``, ``ci`` (s; None for an infinite value)
    and ``n_unsettled`` (:func:`~cdpr_tmd.studies.uncertainty.settling_statistics`), the
    spec, the nominal settling time, the distributions, the convergence and the Sobol'
    indices (``sensitivity``: key -> S1, ST, S1_conf, ST_conf) when computed."""
    t = np.asarray(ds["settling_time"].values, dtype=float)
    t = np.where(np.isfinite(t), t, np.inf)
    spec = float(ds.attrs["settling_spec"])
    out = _json(settling_statistics(t, spec))
    keys = [str(k) for k in ds["key"].values]
    out.update(
        settling_spec=spec,
        nominal_settling_time=_num(ds.attrs["nominal_settling_time"]),
        sampler=str(ds.attrs["sampler"]),
        seed=int(ds.attrs["seed"]),
        keys=keys,
        distributions=str(ds.attrs["distributions"]).split("; "),
        convergence=[
            {"n": int(m), "mean": _num(a), "p90": _num(b), "p_spec": float(c),
             "p_spec_halfwidth": float(h)}
            for m, a, b, c, h in zip(ds["convergence_n"].values, ds["convergence_mean"].values,
                                     ds["convergence_p90"].values, ds["convergence_p_spec"].values,
                                     ds["convergence_p_spec_halfwidth"].values, strict=True)
        ],
    )  # fmt: skip
    out["designs"] = {"configured": _design(t, ds.attrs["nominal_settling_time"], spec)}
    if "optimum_tmd" in ds:
        to = np.asarray(ds["optimum_settling_time"].values, dtype=float)
        out["designs"]["optimum"] = _design(np.where(np.isfinite(to), to, np.inf),
                                            ds.attrs["optimum_nominal_settling_time"], spec,
                                            ds["optimum_tmd"].values)  # fmt: skip
    if "S1" in ds:
        out["sensitivity"] = {
            k: {n: float(ds[n].values[j]) for n in ("S1", "ST", "S1_conf", "ST_conf")}
            for j, k in enumerate(keys)
        }
        out["sensitivity_samples"] = int(ds.attrs["sensitivity_samples"])
        out["sensitivity_unsettled"] = int(ds.attrs.get("sensitivity_unsettled", 0))
    if ds.attrs.get("metrics"):
        out["metrics"] = metrics_summary(ds)
    return out


def metrics_summary(ds) -> dict:
    """The response metrics of a results file under a load (its ``metrics``
    attribute): name -> ``n`` (defined samples), ``n_undefined``, ``unit``, ``mean``,
    ``std``, ``quantiles`` {p50, p90, p99} and ``ci`` (each [low, high]), SI units, from
    the file's ``metric_statistics`` and ``metric_ci`` (None for NaN)."""
    out = {}
    st, ci = ds["metric_statistics"].values, ds["metric_ci"].values
    n_all = int(ds.sizes["sample"])
    for i, name in enumerate(str(ds.attrs["metrics"]).split()):
        row = dict(zip(STATISTICS, st[i].tolist(), strict=True))
        n = int(ds["metric_defined"].values[i])
        out[name] = _json({
            "n": n, "n_undefined": n_all - n, "unit": str(ds["metric_units"].values[i]),
            "mean": row["mean"], "std": row["std"],
            "quantiles": {q: row[q] for q in ("p50", "p90", "p99")},
            "ci": {k: ci[i, j].tolist() for j, k in enumerate(STATISTICS)},
        })  # fmt: skip
    return out


def _design(t: np.ndarray, nominal, spec: float, tmd=None) -> dict:
    """One design's row: its TMD (our optimum's), nominal settling time, mean, p90 and
    P(T <= spec), P(T <= 2 x nominal) with their Wilson intervals (s; None: infinite)."""
    nominal = float(nominal)
    k2 = int(np.count_nonzero(t <= 2 * nominal)) if math.isfinite(nominal) else 0
    st = settling_statistics(t, spec)
    row = {"nominal": _num(nominal), "mean": _num(st["mean"]), "p90": _num(st["quantiles"]["p90"]),
           "p_spec": st["p_spec"], "p_twice_nominal": k2 / t.size,
           "p_twice_nominal_ci": wilson_interval(k2, t.size)}  # fmt: skip
    if tmd is not None:
        row["tmd"] = {"mass": float(tmd[0]), "stiffness": float(tmd[1]), "damping": float(tmd[2])}
    return row


def summarise(s: UncertaintySettings, ds) -> dict:
    return summary_of(ds)


def _ci(summary: dict, name: str) -> str:
    lo, hi = summary["ci"][name]
    return f"[{fmt(lo, '', 4)}, {fmt(hi, '', 4)}]"


def lines(s: dict) -> list[str]:
    q = s["quantiles"]
    out = [
        f"  {s['n']} samples ({s['sampler']}, seed {s['seed']}): " + "; ".join(s["distributions"]),
        f"  nominal settling time {fmt(s['nominal_settling_time'], ' s', 4)}",
        f"  mean {fmt(s['mean'], ' s', 4)} {_ci(s, 'mean')}, std {fmt(s['std'], ' s', 4)} "
        f"{_ci(s, 'std')}",
        f"  p50 {fmt(q['p50'], ' s', 4)} {_ci(s, 'p50')}, p90 {fmt(q['p90'], ' s', 4)} "
        f"{_ci(s, 'p90')}, p99 {fmt(q['p99'], ' s', 4)} {_ci(s, 'p99')}",
        f"  P(T <= {s['settling_spec']:g} s) = {s['p_spec']:.4f} {_ci(s, 'p_spec')} (95 %)"
        + (f"; {s['n_unsettled']} samples not settled" if s["n_unsettled"] else ""),
    ]
    if "optimum" in s["designs"]:
        for name, d in s["designs"].items():
            out.append(f"  {name:10s}: nominal {fmt(d['nominal'], ' s', 4)}, p90 "
                       f"{fmt(d['p90'], ' s', 4)}, P(T <= 2 x nominal) "
                       f"{d['p_twice_nominal']:.4f}")  # fmt: skip
    for k, v in s.get("metrics", {}).items():
        q, u = v["quantiles"], " " + v["unit"]
        out.append(f"  {k}: mean {fmt(v['mean'], u, 4)}, std {fmt(v['std'], u, 4)}, p50 "
                   f"{fmt(q['p50'], u, 4)}, p90 {fmt(q['p90'], u, 4)}, p99 {fmt(q['p99'], u, 4)}"
                   + (f" ({v['n_undefined']} samples undefined)" if v["n_undefined"] else ""))  # fmt: skip
    for k, v in s.get("sensitivity", {}).items():
        out.append(f"  Sobol' {k}: S1 {v['S1']:.3f} +- {v['S1_conf']:.3f}, "
                   f"ST {v['ST']:.3f} +- {v['ST_conf']:.3f}")  # fmt: skip
    return out


# -- figures and report section ----------------------------------------
def figures(ds) -> dict[str, Figure]:
    """``uncertainty``: histogram of the settling time (left) and its empirical CDF
    with the spec and p90 (right); ``uncertainty_convergence``: the estimates against
    the sample size; ``uncertainty_sobol`` (with sensitivity): the indices per key."""
    figs: dict[str, Figure] = {}
    t = np.asarray(ds["settling_time"].values, dtype=float)
    ok = t[np.isfinite(t)]
    spec = float(ds.attrs["settling_spec"])
    with drawing("uncertainty"):
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        if ok.size:
            ax.hist(ok, bins=min(60, max(5, int(math.sqrt(ok.size)))), color="C0", alpha=0.8)
        ax.axvline(spec, color="C3", ls="--", label=f"spec {spec:g} s")
        nominal = float(ds.attrs["nominal_settling_time"])
        if math.isfinite(nominal):
            ax.axvline(nominal, color="k", ls=":", label=f"nominal {nominal:.3g} s")
        n_bad = int(t.size - ok.size)
        ax.set_xlabel("settling time (s)" + (f"; {n_bad} not settled" if n_bad else ""))
        ax.set_ylabel("samples")
        ax.set_title(f"{t.size} samples ({ds.attrs['sampler']})", fontsize=10)
        ax.legend(fontsize=7)
        xs = np.sort(ok)
        ax2.step(xs, np.arange(1, xs.size + 1) / t.size, where="post", color="C0")
        ax2.axvline(spec, color="C3", ls="--", label=f"spec {spec:g} s")
        ax2.axhline(0.9, color="0.5", lw=0.8, label="0.9")
        ax2.set_xlabel("settling time T (s)")
        ax2.set_ylabel("P(T <= t)")
        ax2.set_title("Empirical CDF", fontsize=10)
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=7)
        fig.tight_layout()
    figs["uncertainty"] = fig
    with drawing("uncertainty_convergence"):
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        n = ds["convergence_n"].values
        for var, label in (("convergence_mean", "mean"), ("convergence_p90", "p90")):
            ax.plot(n, np.where(np.isfinite(ds[var].values), ds[var].values, np.nan), "-o",
                    ms=3, label=label)  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("samples")
        ax.set_ylabel("settling time (s)")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
        p = ds["convergence_p_spec"].values
        h = ds["convergence_p_spec_halfwidth"].values
        ax2.errorbar(n, p, yerr=h, fmt="-o", ms=3, capsize=2)
        ax2.set_xscale("log")
        ax2.set_xlabel("samples")
        ax2.set_ylabel(f"P(T <= {spec:g} s), 95 % Wilson interval")
        ax2.grid(alpha=0.3, which="both")
        fig.tight_layout()
    figs["uncertainty_convergence"] = fig
    if "S1" in ds:
        with drawing("uncertainty_sobol"):
            keys = [str(k) for k in ds["key"].values]
            x = np.arange(len(keys))
            fig, ax = plt.subplots(figsize=(max(5, 1.4 * len(keys)), 4))
            ax.bar(x - 0.2, ds["S1"].values, 0.4, yerr=ds["S1_conf"].values, capsize=3,
                   label="first order S1")  # fmt: skip
            ax.bar(x + 0.2, ds["ST"].values, 0.4, yerr=ds["ST_conf"].values, capsize=3,
                   label="total ST")  # fmt: skip
            ax.set_xticks(x, keys, rotation=20, fontsize=8)
            ax.set_ylabel("Sobol' index of the settling time")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3, axis="y")
            fig.tight_layout()
        figs["uncertainty_sobol"] = fig
    if ds.attrs.get("metrics"):
        figs["uncertainty_metrics"] = _metrics_figure(ds)
    return figs


def _metrics_figure(ds) -> Figure:
    """``uncertainty_metrics``: a histogram of each response metric (one panel each,
    the undefined samples counted in the axis label), the nominal design's value
    marked, and the empirical CDF in the panel's second axis."""
    names = str(ds.attrs["metrics"]).split()
    units = [str(u) for u in ds["metric_units"].values]
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    with drawing("uncertainty_metrics"):
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
        for ax, name, unit in zip(axes.flat, names, units, strict=False):
            x = np.asarray(ds[f"metric_{name}"].values, dtype=float)
            ok = x[np.isfinite(x)]
            if ok.size:
                ax.hist(ok, bins=min(60, max(5, int(math.sqrt(ok.size)))), color="C0", alpha=0.8)
                cdf = ax.twinx()
                xs = np.sort(ok)
                cdf.step(xs, np.arange(1, xs.size + 1) / x.size, where="post", color="C1")
                cdf.set_ylim(0, 1.02)
                cdf.set_ylabel("empirical CDF", fontsize=8, color="C1")
            n_bad = int(x.size - ok.size)
            ax.set_xlabel(f"{name} ({unit})" + (f"; {n_bad} undefined" if n_bad else ""))
            ax.set_ylabel("samples")
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(names) :]:
            ax.set_visible(False)
        fig.suptitle(f"Response metrics under the load, {ds.sizes['sample']} samples",
                     fontsize=10)  # fmt: skip
        fig.tight_layout()
    return fig


def report(summary: dict) -> list[tuple]:
    """The uncertainty study's section, from its summary."""
    q, s = summary["quantiles"], summary
    spec = s["settling_spec"]
    rows = [
        ["mean (s)", fmt_num(s["mean"]), _ci(s, "mean")],
        ["standard deviation (s)", fmt_num(s["std"]), _ci(s, "std")],
        *[[f"{n} (s)", fmt_num(q[n]), _ci(s, n)] for n in ("p50", "p90", "p99")],
        [f"P(T <= {spec:g} s)", fmt_num(s["p_spec"]), _ci(s, "p_spec")],
    ]
    b: list[tuple] = [
        ("h2", "The design under uncertainty"),
        (
            "p",
            f"{s['n']} samples ({s['sampler']}, seed {s['seed']}) of "
            + "; ".join(s["distributions"])
            + f". Nominal settling time {fmt_num(s['nominal_settling_time'])} s. 95 % "
            "intervals: mean and standard deviation by the normal approximation, quantiles "
            "from order statistics (distribution-free), the probability by Wilson's score "
            "interval."
            + (
                f" {s['n_unsettled']} samples did not settle (T = inf)."
                if s["n_unsettled"]
                else ""
            ),
        ),  # fmt: skip
        ("table", ["settling time", "estimate", "95 % interval"], rows),
    ]
    if "metrics" in s:
        b.append(("p", "The response metrics under the configured load (docs/loads.md), over "
                  "the samples where each is defined, with the settling time's estimators and "
                  "95 % intervals; the robust objectives of cdpr-tmd optimize aggregate "
                  "optimize.metric, the settling time by default."))  # fmt: skip
        b.append(("table", ["metric", "unit", "defined", "mean", "std", "p50", "p90", "p99"], [
            [k, v["unit"], f"{v['n']} of {v['n'] + v['n_undefined']}",
             *(f"{fmt_num(x)} [{fmt_num(v['ci'][c][0])}, {fmt_num(v['ci'][c][1])}]"
               for c, x in (("mean", v["mean"]), ("std", v["std"]),
                            *((q, v["quantiles"][q]) for q in ("p50", "p90", "p99"))))]
            for k, v in s["metrics"].items()]))  # fmt: skip
    if "optimum" in s["designs"]:
        t = s["designs"]["optimum"]["tmd"]
        b.append(("p", "The configured TMD and our optimum at the configured pose (m_a = "
                  f"{t['mass']:.4g} kg, k_a = {t['stiffness']:.4g} N/m, b_a = {t['damping']:.4g}"
                  " N s/m: differential evolution in the [optimize] box, docs/optimize.md) on "
                  "the same samples, the TMD tolerances relative to each design's values."))  # fmt: skip
        b.append(("table", ["design", "nominal (s)", "mean (s)", "p90 (s)",
                            f"P(T <= {spec:g} s)", "P(T <= 2 x nominal)"], [
            [name, fmt_num(d["nominal"]), fmt_num(d["mean"]), fmt_num(d["p90"]),
             fmt_num(d["p_spec"]), f"{fmt_num(d['p_twice_nominal'])} "
             f"[{fmt_num(d['p_twice_nominal_ci'][0])}, {fmt_num(d['p_twice_nominal_ci'][1])}]"]
            for name, d in s["designs"].items()]))  # fmt: skip
    if "sensitivity" in s:
        b.append(("p", f"Sobol' indices of the settling time (Saltelli, N = "
                  f"{s['sensitivity_samples']}, SALib; +- its 95 % bootstrap half-width)."))  # fmt: skip
        b.append(("table", ["key", "S1", "ST"], [
            [k, f"{v['S1']:.3f} +- {v['S1_conf']:.3f}", f"{v['ST']:.3f} +- {v['ST_conf']:.3f}"]
            for k, v in s["sensitivity"].items()
        ]))  # fmt: skip
    return b


def size(s: UncertaintySettings) -> int:
    n = 1 + s.values.shape[0] + s.sensitivity.shape[0]
    if metric_names(s.case):  # under a load: each sample's response sampled once more
        n += s.values.shape[0]
    if s.optimum is not None:  # the search (1 pose) and the optimum on the samples
        o = s.optimum[1]
        n_free = int(np.count_nonzero(s.optimum[0].free))
        n += (o["popsize"] * n_free * (o["generations"] + 1) + o["polish_rounds"]
              * o["polish_points"] ** n_free + 2 * o["candidates"] + 1 + s.values.shape[0])  # fmt: skip
    return n


STUDY = Study(
    name="uncertainty",
    title="cdpr-tmd: the design under uncertainty",
    help="Monte Carlo of the configured design under [uncertainty.distributions]: settling "
    "time statistics with confidence intervals, P(T <= spec), Sobol' indices",
    docs="docs/uncertainty.md",
    settings=settings,
    size=size,
    size_keys="uncertainty.samples/uncertainty.sensitivity_samples",
    size_detail=lambda s: (
        f"1 nominal + {s.values.shape[0]} samples + {s.sensitivity.shape[0]} Saltelli samples"
        + (
            f" + {s.values.shape[0]} sampled for the response metrics"
            if metric_names(s.case)
            else ""
        )
    ),  # fmt: skip
    key=key,
    compute=compute,
    summarise=summarise,
    schema=SCHEMA,
    figures=figures,
    report=report,
    lines=lines,
    in_reproduce=True,
    warnings=lambda s: list(s.notes),
    tiny=(
        "uncertainty.samples=16",
        "uncertainty.sensitivity_samples=4",
        "optimize.popsize=4",
        "optimize.generations=1",
        "optimize.polish_rounds=0",
        "optimize.candidates=1",
    ),
)
