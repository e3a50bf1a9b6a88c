"""The uncertainty study (``cdpr-tmd uncertainty``, ``docs/uncertainty.md``): the
configured design under the distributions of ``[uncertainty.distributions]``.

* **Monte Carlo**: ``samples`` points of the unit cube from the sampler (scrambled
  Sobol', Latin hypercube, or NumPy's generator), mapped through each key's inverse CDF
  (:meth:`~cdpr_tmd.config.uncertainty.Distribution.ppf`), one case per sample, all of
  them one batch of the study's :class:`~cdpr_tmd.studies.runner.Backend`.
* **Statistics** (:func:`settling_statistics`): mean, standard deviation, p50 / p90 / p99
  and P(T <= spec), each with a 95 % confidence interval (see that function), and
  their convergence with the sample size (:func:`convergence`).
* **Sensitivity** (:func:`sobol_indices`): Sobol' first-order and total indices with
  SALib (Saltelli's sampling, Sobol' analysis, its bootstrap intervals), every sample
  one batch.

A sample that does not settle has T = +inf: it counts as missing the specification,
sits above every finite quantile, and makes the mean and standard deviation infinite
(None in JSON); the Sobol' indices take ``solver.t_max`` for it (a lower bound of its
settling time), and say how many.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np
import xarray as xr

from cdpr_tmd.config.uncertainty import Distribution, check_samples, sampled_case
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.engine import BatchResult
from cdpr_tmd.numerics.forced import (
    METRICS,
    grid_frequency,
    load_metrics,
    response_metrics_batch,
    sampled_metrics,
)
from cdpr_tmd.studies.optimize import Problem, design_case, optimize_tmd
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, run_cases, study_key
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.sweep import STATUS_ATTRS

#: Confidence level of every interval.
LEVEL = 0.95
#: The quantiles reported, by name.
QUANTILES = {"p50": 0.5, "p90": 0.9, "p99": 0.99}
#: Smallest and largest unit-cube coordinate passed to an inverse CDF (a scrambled
#: Sobol' point is never 0 or 1, but a plain random one may be 0).
_U_EPS = 1e-12

#: What an uncertainty results file holds.
SCHEMA = Schema(
    {
        "values": ("sample", "key"),
        "settling_time": ("sample",),
        "status": ("sample",),
        "key": ("key",),
        "convergence_n": ("convergence",),
        "convergence_mean": ("convergence",),
        "convergence_p90": ("convergence",),
        "convergence_p_spec": ("convergence",),
        "convergence_p_spec_halfwidth": ("convergence",),
    },
    ("n_simulations", "samples", "sampler", "seed", "settling_spec", "nominal_settling_time",
     "distributions", "sensitivity_samples", "compare_optimum"),
    extra=lambda ds: (
        {
            **({n: ("key",) for n in ("S1", "ST", "S1_conf", "ST_conf")}
               if int(ds.attrs.get("sensitivity_samples", 0)) > 0 else {}),
            **({"optimum_settling_time": ("sample",), "optimum_tmd": ("parameter",)}
               if int(ds.attrs.get("compare_optimum", 0)) else {}),
            **_metric_schema(ds),
        },
        ["optimum_nominal_settling_time"] if int(ds.attrs.get("compare_optimum", 0)) else [],
    ),
)  # fmt: skip


#: The statistics of each response metric in the file (``metric_statistics``), with
#: their intervals (``metric_ci``, bound low / high).
STATISTICS = ("mean", "std", "p50", "p90", "p99")


def _metric_schema(ds) -> dict:
    """The response metrics' variables of a file with the attribute ``metrics`` (a load)."""
    names = str(ds.attrs.get("metrics", "")).split()
    if not names:
        return {}
    return {
        **{f"metric_{m}": ("sample",) for m in names},
        "metric": ("metric",), "statistic": ("statistic",), "bound": ("bound",),
        "metric_statistics": ("metric", "statistic"), "metric_ci": ("metric", "statistic", "bound"),
        "metric_defined": ("metric",), "metric_units": ("metric",),
        "convergence_metric_mean": ("metric", "convergence"),
        "convergence_metric_p90": ("metric", "convergence"),
    }  # fmt: skip


def _metric_data(values: dict[str, np.ndarray]) -> dict:
    """The file's variables of the response metrics ``values`` (name -> (n,)): each
    per sample (its unit), their statistics and intervals (:func:`metric_statistics`),
    the count of defined samples and the convergence of the mean and p90."""
    names = list(values)
    st = [metric_statistics(values[m]) for m in names]
    conv = [metric_convergence(values[m]) for m in names]
    units = [metric_unit(m) for m in names]
    each = "each metric's unit (metric_units)"
    return {
        **{f"metric_{m}": ("sample", values[m], {"units": u, "long_name": f"{m} of each sample"
                                                 " (NaN: not defined)"})
           for m, u in zip(names, units, strict=True)},
        "metric_statistics": (("metric", "statistic"), np.array([[s["mean"], s["std"], *s["quantiles"].values()]
                                                         for s in st]),
                              {"units": each, "long_name": "over the defined samples"}),
        "metric_ci": (("metric", "statistic", "bound"),
                      np.array([[s["ci"][k] for k in STATISTICS] for s in st]),
                      {"units": each, "long_name": f"{LEVEL:.0%} confidence intervals"}),
        "metric_defined": ("metric", np.array([s["n"] for s in st], dtype=np.int64),
                           {"long_name": "samples where the metric is defined"}),
        "metric_units": ("metric", units),
        "convergence_metric_mean": (("metric", "convergence"), np.array([c["mean"] for c in conv]),
                                    {"units": each}),
        "convergence_metric_p90": (("metric", "convergence"), np.array([c["p90"] for c in conv]),
                                   {"units": each}),
    }  # fmt: skip


def unit_samples(sampler: str, n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points of the unit cube ``(0, 1)^d``, shape (n, d).

    ``"sobol"``: scrambled Sobol' points (``scipy.stats.qmc.Sobol``), the first ``n`` of
    the next power of two (a power of two keeps the sequence's balance); ``"lhs"``:
    Latin hypercube (``qmc.LatinHypercube``); ``"random"``: ``numpy.random.default_rng``.
    The same ``seed`` gives the same points."""
    from scipy.stats import qmc  # here: importing scipy.stats costs about 0.45 s a process

    rng = np.random.default_rng(seed)
    if sampler == "sobol":
        m = max(0, math.ceil(math.log2(n)))
        u = qmc.Sobol(d, scramble=True, seed=rng).random_base2(m)[:n]
    elif sampler == "lhs":
        u = qmc.LatinHypercube(d, seed=rng).random(n)
    elif sampler == "random":
        u = rng.random((n, d))
    else:
        raise ValueError(f"unknown sampler {sampler!r}")
    return np.clip(u, _U_EPS, 1.0 - _U_EPS)


def to_values(dists: Sequence[Distribution], u: np.ndarray) -> np.ndarray:
    """Unit-cube points ``u`` (n, d) as the keys' values (n, d), each column through its
    distribution's inverse CDF (keys' units)."""
    return np.column_stack([d.ppf(u[:, j]) for j, d in enumerate(dists)])


def saltelli_unit(d: int, n: int, seed: int) -> np.ndarray:
    """Saltelli's sample for the first-order and total Sobol' indices of ``d`` inputs
    with base size ``n`` (a power of two), in the unit cube: shape (n (d + 2), d)
    (``SALib.sample.sobol.sample``, scrambled, seeded)."""
    from SALib.sample import sobol as salib_sobol

    problem = {"num_vars": d, "names": [f"x{j}" for j in range(d)], "bounds": [[0, 1]] * d}
    u = salib_sobol.sample(problem, n, calc_second_order=False, seed=seed)
    return np.clip(u, _U_EPS, 1.0 - _U_EPS)


def sobol_indices(y: np.ndarray, d: int, seed: int) -> dict[str, np.ndarray]:
    """First-order and total Sobol' indices of ``y`` (the outputs at
    :func:`saltelli_unit`'s points, shape (n (d + 2),)), with SALib's bootstrap
    half-widths at :data:`LEVEL`: ``S1``, ``ST``, ``S1_conf``, ``ST_conf`` (each (d,)).
    The indices do not depend on the inputs' marginal distributions being uniform: each
    input is a monotone map of its unit coordinate."""
    from SALib.analyze import sobol as salib_analyze

    problem = {"num_vars": d, "names": [f"x{j}" for j in range(d)], "bounds": [[0, 1]] * d}
    with warnings.catch_warnings():  # a constant output: SALib divides 0 by 0
        warnings.simplefilter("ignore", RuntimeWarning)
        r = salib_analyze.analyze(problem, np.asarray(y, dtype=float), calc_second_order=False,
                                  conf_level=LEVEL, seed=seed)  # fmt: skip
    return {k: np.asarray(r[k], dtype=float) for k in ("S1", "ST", "S1_conf", "ST_conf")}


def _quantile(t: np.ndarray, q: float) -> float:
    """The empirical quantile (inverse of the ECDF; +inf allowed)."""
    return float(np.quantile(t, q, method="inverted_cdf"))


def quantile_interval(t_sorted: np.ndarray, q: float, level: float = LEVEL) -> list[float]:
    """Distribution-free interval of the ``q`` quantile: order statistics ``(l, u)``
    with ``P(X_(l) <= xi_q <= X_(u)) >= level`` from the binomial(n, q) distribution of
    the count below ``xi_q`` (equal tails), ``[t_(l), t_(u)]``."""
    from scipy import stats

    n = t_sorted.size
    a = (1 - level) / 2
    lo = int(stats.binom.ppf(a, n, q))  # P(B < lo) <= a  ->  X_(lo) (1-based) below
    hi = int(stats.binom.ppf(1 - a, n, q)) + 1
    lo, hi = max(lo, 1), min(hi, n)
    return [float(t_sorted[lo - 1]), float(t_sorted[hi - 1])]


def wilson_interval(k: int, n: int, level: float = LEVEL) -> list[float]:
    """Wilson's score interval of a probability from ``k`` successes in ``n`` trials."""
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + level / 2))
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, mid - half)  # the ends are exactly 0 and 1 there
    return [lo, 1.0 if k == n else min(1.0, mid + half)]


def settling_statistics(t: np.ndarray, spec: float, level: float = LEVEL) -> dict:
    """The statistics of settling times ``t`` (s, shape (n,), +inf: not settled).

    Returns
    -------
    dict
        ``n``, ``n_unsettled``, ``mean``, ``std`` (s, ddof 1; inf with an unsettled
        sample), ``quantiles`` {p50, p90, p99} (s, the empirical quantiles, the ECDF's
        inverse), ``p_spec`` (the fraction with T <= spec) and ``ci``: ``mean`` (the
        normal approximation mean +- z s / sqrt(n)), ``std`` (normal approximation of
        the sample variance's variance, (m4 - s^4 (n - 3) / (n - 1)) / n, by the delta
        method), each quantile (distribution-free, from order statistics,
        :func:`quantile_interval`) and ``p_spec`` (Wilson's score interval,
        :func:`wilson_interval`), all at ``level``.  The intervals take the samples as
        independent: for Sobol' and Latin-hypercube samples, whose errors are smaller,
        they are conservative.
    """
    from scipy import stats

    t = np.asarray(t, dtype=float)
    n = t.size
    settled = np.isfinite(t)
    ts = np.sort(t)
    z = float(stats.norm.ppf(0.5 + level / 2))
    k = int(np.count_nonzero(t <= spec))
    out: dict = {"n": n, "n_unsettled": int(n - settled.sum())}
    ci: dict = {}
    if settled.all():
        mean, std = float(t.mean()), float(t.std(ddof=1))
        half = z * std / math.sqrt(n)
        m4 = float(np.mean((t - mean) ** 4))
        var_s2 = max(0.0, (m4 - std**4 * (n - 3) / (n - 1)) / n)
        half_s = z * math.sqrt(var_s2) / (2 * std) if std > 0 else 0.0
        ci["mean"] = [mean - half, mean + half]
        ci["std"] = [max(0.0, std - half_s), std + half_s]
    else:
        mean = std = math.inf
        ci["mean"] = ci["std"] = [math.inf, math.inf]
    out["mean"], out["std"] = mean, std
    out["quantiles"] = {name: _quantile(t, q) for name, q in QUANTILES.items()}
    for name, q in QUANTILES.items():
        ci[name] = quantile_interval(ts, q, level)
    out["p_spec"] = k / n
    ci["p_spec"] = wilson_interval(k, n, level)
    out["ci"] = ci
    return out


def convergence(t: np.ndarray, spec: float) -> dict[str, np.ndarray]:
    """The estimates on the first ``m`` samples, for ``m`` = 16, 32, ... (powers of two)
    and ``n``: ``n``, ``mean`` (s), ``p90`` (s), ``p_spec`` and ``p_spec_halfwidth``
    (half the Wilson interval's width)."""
    t = np.asarray(t, dtype=float)
    n = t.size
    sizes = _sizes(n)
    rows = []
    for m in sizes:
        part = t[:m]
        k = int(np.count_nonzero(part <= spec))
        lo, hi = wilson_interval(k, m)
        mean = float(part.mean()) if np.isfinite(part).all() else math.inf
        rows.append((m, mean, _quantile(part, 0.9), k / m, (hi - lo) / 2))
    cols = np.array(rows, dtype=float).T
    return dict(zip(("n", "mean", "p90", "p_spec", "p_spec_halfwidth"), cols, strict=True))


def _sizes(n: int) -> list[int]:
    """The sample sizes of the convergence: 16, 32, ... (powers of two below ``n``), n."""
    return [int(m) for m in (2 ** np.arange(4, 31)) if m < n] + [n]


def metric_statistics(x: np.ndarray, level: float = LEVEL) -> dict:
    """The statistics of a response metric's samples ``x`` (its unit, shape (n,); NaN:
    not defined for that sample, counted out): ``n`` (the defined samples),
    ``n_undefined``, ``mean``, ``std``, ``quantiles`` {p50, p90, p99} and ``ci`` (mean,
    std, p50, p90, p99) over the defined samples, as :func:`settling_statistics` computes
    them (the same estimators and intervals, no probability); NaN where there are too
    few samples (no defined sample; one sample: no standard deviation)."""
    x = np.asarray(x, dtype=float)
    ok = x[np.isfinite(x)]
    nan = math.nan
    out: dict = {"n": int(ok.size), "n_undefined": int(x.size - ok.size)}
    if ok.size < 2:
        v = float(ok[0]) if ok.size else nan
        out.update(mean=v, std=nan, quantiles={q: v for q in QUANTILES},
                   ci={name: [nan, nan] for name in ("mean", "std", *QUANTILES)})  # fmt: skip
        return out
    st = settling_statistics(ok, math.inf, level)
    st["ci"].pop("p_spec")
    out.update(mean=st["mean"], std=st["std"], quantiles=st["quantiles"], ci=st["ci"])
    return out


def metric_convergence(x: np.ndarray) -> dict[str, np.ndarray]:
    """A metric's mean and p90 on the first ``m`` samples (the sizes of
    :func:`convergence`), over the defined ones among them (NaN: none defined)."""
    x = np.asarray(x, dtype=float)
    mean, p90 = [], []
    for m in _sizes(x.size):
        part = x[:m][np.isfinite(x[:m])]
        mean.append(float(part.mean()) if part.size else math.nan)
        p90.append(_quantile(part, 0.9) if part.size else math.nan)
    return {"mean": np.array(mean), "p90": np.array(p90)}


def metric_names(case: Case) -> tuple[str, ...]:
    """The response metrics the study reports for ``case``'s load
    (:func:`~cdpr_tmd.numerics.forced.load_metrics`), the stroke one name per TMD
    (``stroke`` for one TMD, ``stroke_1``, ``stroke_2``, ... for several); empty under
    the paper's impulse with a fixed frame."""
    names: list[str] = []
    for m in load_metrics(case):
        if m == "stroke" and len(case.tmds) > 1:
            names += [f"stroke_{j}" for j in range(1, len(case.tmds) + 1)]
        else:
            names.append(m)
    return tuple(names)


def metric_unit(name: str) -> str:
    """The SI unit of a metric of :func:`metric_names`."""
    return METRICS["stroke" if name.startswith("stroke") else name][0]


def sample_metrics(cases: Sequence[Case], result, names: Sequence[str],
                   backend: Backend = LOCAL) -> dict[str, np.ndarray]:  # fmt: skip
    """The response metrics ``names`` (:func:`metric_names`) of ``cases`` (the samples),
    each shape (n,), from their engine results ``result`` (a BatchResult: the peaks and
    settling times) and one more batch of the engine that samples the responses
    (:func:`~cdpr_tmd.numerics.forced.sampled_metrics`, on ``backend``'s executor in
    chunks when it has one; the grid's frequency the largest of all the samples', so
    the numbers do not depend on the chunks)."""
    cases = list(cases)
    fn = partial(sampled_metrics, f_hi=grid_frequency(cases))
    sampled = backend.map(fn, cases)
    m = response_metrics_batch(cases, result, sampled=sampled)
    out = {}
    for name in names:
        if name.startswith("stroke"):
            j = int(name.split("_")[1]) - 1 if "_" in name else 0
            out[name] = m["stroke"][:, j]
        else:
            out[name] = m[name]
    return out


def simulate_samples(
    case: Case, dists: Sequence[Distribution], values: np.ndarray, backend: Backend = LOCAL,
    progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Settling times (s, +inf: not settled) and status codes of ``case`` at each row of
    ``values`` (n, d), one batch of ``backend``; every sample a :class:`Case`."""
    t, status, _, _ = _simulate_samples(case, dists, values, backend, progress)
    return t, status


def _simulate_samples(case, dists, values, backend, progress, key: str | None = None) -> tuple:
    """:func:`simulate_samples`, with the cases and the engine's BatchResult; with the
    study ``key`` and a backend that checkpoints (``backend.checkpoint_dir``), in
    checkpointed chunks (:func:`~cdpr_tmd.studies.runner.run_cases`): a killed run
    resumes from the chunks it finished."""
    dists = tuple(dists)
    check_samples(dists, values)
    cases = [sampled_case(case, dists, row) for row in values]
    if key is not None and backend.checkpoint_dir is not None:
        res = BatchResult(backend.checkpointed_run("uncertainty", run_cases, cases, key=key,
                                                   progress=progress))  # fmt: skip
    else:
        res = backend(cases, progress=progress)
    t = np.where(np.isfinite(res.settling_time), res.settling_time, np.inf)
    return t, res.raw[:, 0].astype(np.int32), cases, res  # column O_STATUS


#: The TMD keys a design sets, and their column in a design (m_a, k_a, b_a).
DESIGN_KEYS = {"tmd.mass": 0, "tmd.stiffness": 1, "tmd.damping": 2}


def check_design_relative(dists: Sequence[Distribution], what: str) -> None:
    """Refuse an absolute distribution of a key a design sets (``tmd.mass``,
    ``tmd.stiffness``, ``tmd.damping``): for other designs it must be a tolerance,
    ``relative = true`` (a ConfigError naming the key and ``what`` needs it)."""
    for d in dists:
        if d.key.path in DESIGN_KEYS and d.tmd == 0 and not d.relative:
            raise ConfigError(
                f'uncertainty.distributions."{d.name}"', f"{what}: a TMD key's distribution "
                "is the tolerance on each design's value: give it relative = true",
            )  # fmt: skip


def design_scenarios(
    case: Case, dists: Sequence[Distribution], values: np.ndarray, what: str
) -> tuple[tuple[Case, ...], np.ndarray]:
    """The samples as scenarios for other TMD designs (common random numbers): each a
    case with the sampled values of the keys a design does not set, and the multipliers
    (n, 3) of a design's (m_a, k_a, b_a) from the samples of ``tmd.mass``,
    ``tmd.stiffness``, ``tmd.damping`` (each the tolerance on the design's value, so it
    must be relative: a ConfigError naming the key and ``what`` needs it otherwise)."""
    dists = tuple(dists)
    check_design_relative(dists, what)
    factors = np.ones((values.shape[0], 3))
    rest = []
    for j, d in enumerate(dists):
        if d.key.path in DESIGN_KEYS and d.tmd == 0:
            factors[:, DESIGN_KEYS[d.key.path]] = values[:, j] / getattr(case.tmd, d.key.name)
        else:
            rest.append(j)
    sub = tuple(dists[j] for j in rest)
    check_samples(sub, values[:, rest])
    scen = tuple(sampled_case(case, sub, values[i, rest]) for i in range(values.shape[0]))
    return scen, factors


def uncertainty_key(case: Case, values: np.ndarray, sens: np.ndarray, spec: float,
                    config_toml: str) -> str:  # fmt: skip
    """The study key of an uncertainty study: the case, every sample and the spec (and,
    under a load, the response metrics computed: a file of an earlier version without
    them is not reused)."""
    names = metric_names(case)
    extra = ("metrics", *names) if names else ()
    return study_key("uncertainty", config_toml, case_key(case), values, sens, float(spec),
                     *extra)  # fmt: skip


def run_uncertainty_study(
    case: Case,
    dists: Sequence[Distribution],
    values: np.ndarray,
    *,
    spec: float,
    sampler: str,
    seed: int,
    sensitivity: np.ndarray | None = None,
    optimum: tuple[Problem, dict] | None = None,
    config_toml: str = "",
    created: str = "",
    backend: Backend = LOCAL,
    progress: Callable[[int], None] | None = None,
) -> xr.Dataset:
    """The uncertainty study of ``case`` (study ``"uncertainty"``).

    Parameters
    ----------
    case : Case
        The nominal design.
    dists : sequence of Distribution
        The uncertain keys (d of them).
    values : ndarray, shape (n, d)
        The Monte Carlo samples, keys' units (:func:`unit_samples`, :func:`to_values`).
    spec : float
        ``uncertainty.settling_spec``, s.
    sampler : str
        How ``values`` were drawn (recorded).
    seed : int
        Their seed (recorded; also the Saltelli sample's and the bootstrap's).
    sensitivity : ndarray, shape (N (d + 2), d), optional
        Saltelli's sample in the keys' values (:func:`saltelli_unit`, :func:`to_values`;
        N a power of two), simulated in one batch with the Monte Carlo's; None: no
        Sobol' indices.
    optimum : (Problem, dict), optional
        Also our optimum: :func:`~cdpr_tmd.studies.optimize.optimize_tmd` of the problem
        (the configured pose) with the budget's keyword arguments, then on the same
        samples (:func:`design_scenarios`: its TMD tolerances relative to its values).

    Returns
    -------
    xarray.Dataset
        ``values`` (sample, key), ``settling_time`` (s, NaN: not settled), ``status``
        (sample); the convergence (``convergence_*``); with sensitivity, ``S1``, ``ST``,
        ``S1_conf``, ``ST_conf`` (key).
    """
    dists = tuple(dists)
    d = len(dists)
    n = values.shape[0]
    sens = np.zeros((0, d)) if sensitivity is None else np.asarray(sensitivity, dtype=float)
    sensitivity_samples = sens.shape[0] // (d + 2)
    both = np.vstack([values, sens])
    key = uncertainty_key(case, values, sens, spec, config_toml)
    nominal = float(backend([case]).settling_time[0])
    t_all, status_all, cases, res = _simulate_samples(case, dists, both, backend, progress,
                                                      key)  # fmt: skip
    t, status = t_all[:n], status_all[:n]
    conv = convergence(t, spec)
    names = metric_names(case)
    data = {
        "values": (("sample", "key"), values, {"long_name": "the uncertain keys' values "
                                                "(each key's unit, attribute units)"}),
        "settling_time": ("sample", np.where(np.isfinite(t), t, np.nan), {"units": "s"}),
        "status": ("sample", status, STATUS_ATTRS),
        **{f"convergence_{k}": ("convergence", v) for k, v in conv.items() if k != "n"},
    }  # fmt: skip
    attrs: dict = {}
    coords: dict = {}
    n_opt = 0
    if names:  # under a load: the response metrics of every Monte Carlo sample
        data.update(_metric_data(sample_metrics(cases[:n], BatchResult(res.raw[:n]), names,
                                                backend)))  # fmt: skip
        if progress is not None:
            progress(n)
        coords = {"metric": ("metric", list(names)), "statistic": ("statistic", list(STATISTICS)),
                  "bound": ("bound", ["low", "high"])}  # fmt: skip
        attrs["metrics"] = " ".join(names)
        n_opt += n
    if optimum is not None:
        problem, budget = optimum
        res = optimize_tmd(problem, **budget, progress=progress, backend=backend)
        scen, fac = design_scenarios(case, dists, values, "uncertainty.compare_optimum")
        oc = [design_case(case, res.tmd), *(design_case(c, res.tmd * f)
                                            for c, f in zip(scen, fac, strict=True))]  # fmt: skip
        to = backend(oc, progress=progress).settling_time
        data["optimum_settling_time"] = ("sample", to[1:], {"units": "s"})
        data["optimum_tmd"] = ("parameter", res.tmd, {"long_name": "m_a kg, k_a N/m, b_a N s/m"})
        attrs["optimum_nominal_settling_time"] = float(to[0])
        n_opt = res.n_simulations + len(oc)
    if sensitivity_samples:
        ts = t_all[n:]
        n_cens = int(np.count_nonzero(~np.isfinite(ts)))
        y = np.where(np.isfinite(ts), ts, case.solver.t_max)
        for k, v in sobol_indices(y, d, seed).items():
            data[k] = ("key", v)
        attrs["sensitivity_unsettled"] = n_cens
    return xr.Dataset(
        data,
        coords={
            "key": ("key", [x.name for x in dists]),
            "convergence_n": ("convergence", conv["n"].astype(np.int64)),
            **coords,
        },
        attrs={
            **provenance("uncertainty", key, config_toml, created),
            **attrs,
            "n_simulations": 1 + n + sens.shape[0] + n_opt,
            "compare_optimum": int(optimum is not None),
            "samples": n,
            "sampler": sampler,
            "seed": seed,
            "settling_spec": float(spec),
            "nominal_settling_time": nominal,
            "distributions": "; ".join(x.describe() for x in dists),
            "units": "; ".join(x.key.unit or "-" for x in dists),
            "sensitivity_samples": int(sensitivity_samples),
        },
    )
