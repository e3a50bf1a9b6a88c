"""The ``linear`` study, declared (``STUDY``, at the end) with its workflow: the
linearised platform at the configured pose, its eigenvalues with and without the TMD,
the classic tunings (``docs/linear.md``) and, with an output folder, the
natural-frequency map and the mass-ratio study (closed forms against the time-domain
optimum, ``linear.nc``) with their figures.  It runs itself (``Study.run``): without
``--out`` it simulates nothing and writes nothing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdpr_tmd._util import finite_or_none as _num
from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Resolved, ResultsFile, RunContext, Study, resolve
from cdpr_tmd.config.grids import (
    check_limits,
    check_pose_grid,
    linear_mass_ratios,
    linear_search,
    max_simulations,
    workspace_axes,
)
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import confined, remove_stale_partials, writable_folder
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import LinearTMDSystem, linear_parameters
from cdpr_tmd.model.rigid_platform import out_of_plane_modes
from cdpr_tmd.model.tunings import (
    CLOSED_FORM_OF,
    CLOSED_FORMS,
    CRITERIA,
    Tuning,
    closed_form_tunings,
    criterion_value,
    optimal_tuning,
    refined_max_decay_tuning,
)
from cdpr_tmd.model.validity import mass_ratio_warning
from cdpr_tmd.output.plots import plot_linear, save_figures
from cdpr_tmd.output.text import fmt, modes_lines
from cdpr_tmd.studies.common import note, progress_bar
from cdpr_tmd.studies.distributed import DEFAULT_TIMEOUT, study_executor
from cdpr_tmd.studies.linear import SCHEMA, TUNINGS, linear_key, mass_ratio_study, run_linear_study
from cdpr_tmd.studies.linear import study_size as linear_study_size
from cdpr_tmd.studies.runner import DEFAULT_CHUNK_SIZE
from cdpr_tmd.studies.store import check_existing, write_dataset

#: JSON names of the linear criteria's values at a tuning.
CRITERION_FIELDS = {
    "h_infinity": "peak_receptance",
    "h2": "impulse_h2",
    "max_decay": "slowest_decay_rate",
}


def _pairs(lam: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in lam]


def _tuning_dict(t: Tuning, structure: LinearTMDSystem) -> dict:
    s = t.applied_to(structure)
    d = {
        "stiffness": t.stiffness,
        "damping": t.damping,
        "frequency_ratio": t.frequency_ratio,
        "damping_ratio": t.damping_ratio,
        "criterion": t.criterion,
    }
    d.update({CRITERION_FIELDS[c]: _num(criterion_value(s, c)) for c in CRITERIA})
    return d


#: Why no tuning exists on a platform without linear stiffness (zero pretension).
NO_STIFFNESS = (
    "no tuning: k_e = sum(pt/l0) = 0 N/m (robot.pretension = 0), so the platform has no "
    "out-of-plane natural frequency for a TMD to be tuned to (Den Hartog, H2 and maximum "
    "decay all scale with sqrt(k_e / m_e))"
)


def _eigenvalues(system: LinearTMDSystem) -> np.ndarray:
    """``system.eigenvalues()`` (1/s) with those below 1e-10 of the largest in modulus,
    rounding errors of a zero eigenvalue (the rigid-body mode when k_e = 0), set to 0."""
    lam = system.eigenvalues()
    mag = np.abs(lam)
    return np.where(mag <= 1e-10 * mag.max(), 0.0, lam)


def _damping_ratios(system: LinearTMDSystem) -> list[float | None]:
    """``-Re(lambda) / |lambda|`` per eigenvalue; None for a zero eigenvalue (a rigid-body
    mode, k_e = 0), which has none."""
    lam = _eigenvalues(system)
    mag = np.abs(lam)
    return [None if m == 0.0 else float(-z.real / m) for z, m in zip(lam, mag, strict=True)]


def linear_mode(cfg: dict) -> int:
    """``linear.mode`` (1 = the lowest out-of-plane mode), checked."""
    return KEYS["linear.mode"].check(cfg["linear"]["mode"])


@dataclass(frozen=True)
class LinearSettings:
    """The ``linear`` study's inputs, resolved and checked once (:func:`linear_settings`).

    Attributes
    ----------
    case : Case
        The configured case (its pose is where the platform is linearised).
    mode : int
        ``linear.mode``: the out-of-plane mode tuned for (1 = the lowest).
    xs, ys : ndarray, shape (nx,), (ny,)
        The ``[workspace]`` grid of the natural-frequency map (m).
    mass_ratios : ndarray, shape (n,)
        The mass ratios m_a / m_e of the mass-ratio study (``[linear]``).
    search_points, search_rounds : int
        The time-domain optimum's grid search per mass ratio (points per axis, rounds).
    max_simulations : int
        ``limits.max_simulations`` (the frequency map's poses are counted against it).
    toml : str
        The configuration as TOML (the results file's provenance and key).
    """

    case: Case
    mode: int
    xs: np.ndarray
    ys: np.ndarray
    mass_ratios: np.ndarray
    search_points: int
    search_rounds: int
    max_simulations: int
    toml: str


def linear_settings(r: Resolved, *, check_size: bool = True) -> LinearSettings:
    """The :class:`LinearSettings` of a resolved configuration: its grids, search and
    (unless not ``check_size``) the mass-ratio study's size checked (``linear.*``,
    ``[workspace]``, ``limits``; a ConfigError names the key), before any work."""
    cfg = dict(r.raw)
    xs, ys = workspace_axes(cfg)
    mus = linear_mass_ratios(cfg)
    points, rounds = linear_search(cfg)
    if check_size:
        check_limits(cfg)
    return LinearSettings(r.case, linear_mode(cfg), xs, ys, mus, points, rounds,
                          max_simulations(cfg), r.toml)  # fmt: skip


def _settings_of(cfg: dict | LinearSettings, check_size: bool = True) -> LinearSettings:
    """``cfg`` as settings (a ``load_config`` tree is resolved and checked here)."""
    if isinstance(cfg, LinearSettings):
        return cfg
    return linear_settings(resolve(cfg), check_size=check_size)


def linear_summary(case: Case, mode: int = 1, *, numerical_optima: bool = True) -> dict:
    """The linearised platform at ``case``'s pose (no simulation), JSON-ready, SI, for
    the out-of-plane mode ``mode`` (``linear.mode``, 1 = the lowest).

    Returns
    -------
    dict
        ``pose`` [x, y] (m); ``platform_mass`` (kg), ``linear_stiffness`` (k_e =
        sum(pt/l0), N/m), ``air_damping`` (b_e = b_r, N s/m); ``natural_frequency``
        {``rad_s``, ``hz``} of the platform alone; ``tmd`` {mass, stiffness, damping}
        (the configured TMD's values, used even if ``tmd.enabled`` is false);
        ``mass_ratio``; ``eigenvalues`` and ``damping_ratios`` {``without_tmd``,
        ``with_tmd``} (eigenvalues as [re, im] pairs in 1/s, slowest decay first;
        ratios ``-Re(lambda) / |lambda|``); ``tunings`` {``den_hartog``, ``h2``,
        ``max_decay``}: the closed forms for the TMD mass (``stiffness`` N/m,
        ``damping`` N s/m, ``frequency_ratio``, ``damping_ratio``, ``criterion``, and
        the three criteria at that tuning with this ``b_e``: ``peak_receptance`` m/N,
        ``impulse_h2`` m^2 s, ``slowest_decay_rate`` 1/s); ``numerical_optima``
        {``h_infinity``, ``h2``, ``max_decay``}: the same fields for the numerical
        optimum of each criterion with this ``b_e``; ``tunings`` also holds
        ``max_decay_refined``: the maximum-decay tuning refined for this ``b_e``
        (:func:`~cdpr_tmd.model.tunings.refined_max_decay_tuning`), beside the
        closed form ``max_decay`` (exact for ``b_e = 0`` only).  ``tunings_unavailable``:
        None, or why no tuning exists (zero pretension: ``k_e = 0``, no natural frequency;
        ``tunings`` and ``numerical_optima`` are then empty, and a damping ratio of a
        zero eigenvalue is None).  ``warnings``: a list of lines, one if the TMD's mass
        ratio is outside :data:`~cdpr_tmd.model.validity.TMD_MASS_RATIO_RANGE`.
        The structure is the model's
        (:func:`~cdpr_tmd.model.linear.linear_parameters`): with ``model.kind =
        "translational_3dof"`` its equilibrium tensions; with ``"rigid_body"`` the
        out-of-plane mode ``mode`` at the TMD's point (``platform_mass`` is then its
        modal mass, kg, ``natural_frequency`` its frequency; ``mode`` says which), and ``out_of_plane_modes`` lists every out-of-plane mode of
        the platform alone (:func:`~cdpr_tmd.model.rigid_platform.out_of_plane_modes`:
        ``frequency_rad_s``, ``heave`` m, ``roll``, ``pitch`` rad), lowest first.
        With ``numerical_optima=False`` (the explorer's live readouts, about 1 s
        faster) ``numerical_optima`` is empty and ``max_decay_refined`` left out.

    Raises
    ------
    ConfigError
        Key ``tmd.mass`` if the TMD mass is 0 (no tuning to compute).
    """
    t = case.tmd
    if t.mass <= 0.0:
        raise ConfigError("tmd.mass", "must be > 0 kg for the linear analysis (its tunings)")
    structure = linear_parameters(case, mode).without_tmd()
    with_tmd = structure.with_tmd(t.mass, t.stiffness, t.damping)
    w = structure.natural_frequency()
    me, ke = structure.m_e, structure.k_e
    tunings: dict[str, Tuning] = {}
    optima: dict[str, Tuning] = {}
    if ke > 0.0:
        tunings = dict(closed_form_tunings(me, ke, t.mass))
        if numerical_optima:
            tunings["max_decay_refined"] = refined_max_decay_tuning(with_tmd)
            starts = {**{c: tunings[CLOSED_FORM_OF[c]] for c in CRITERIA},
                      "max_decay": tunings["max_decay_refined"]}  # fmt: skip
            optima = {c: optimal_tuning(with_tmd, c, start=starts[c]) for c in CRITERIA}
    return {
        "pose": [case.x, case.y],
        "model": case.model,
        "mode": mode,
        "platform_mass": me,
        "linear_stiffness": ke,
        "air_damping": structure.b_e,
        "natural_frequency": {"rad_s": w, "hz": w / (2.0 * math.pi)},
        "tmd": {"mass": t.mass, "stiffness": t.stiffness, "damping": t.damping},
        "mass_ratio": t.mass / me,
        "eigenvalues": {
            "without_tmd": _pairs(_eigenvalues(structure)),
            "with_tmd": _pairs(_eigenvalues(with_tmd)),
        },
        "damping_ratios": {
            "without_tmd": _damping_ratios(structure),
            "with_tmd": _damping_ratios(with_tmd),
        },
        "tunings": {name: _tuning_dict(tu, structure) for name, tu in tunings.items()},
        "numerical_optima": {c: _tuning_dict(o, structure) for c, o in optima.items()},
        "tunings_unavailable": None if ke > 0.0 else NO_STIFFNESS,
        "warnings": [w for w in (mass_ratio_warning("tmd.mass", t.mass, me),) if w],
        **({"out_of_plane_modes": out_of_plane_modes(case)} if case.system.n_modes > 1 else {}),
    }


def mass_ratio_rows(study: dict) -> list[dict]:
    """The mass-ratio study (:func:`~cdpr_tmd.studies.linear.mass_ratio_study` or the
    same arrays read from a results file) as one JSON-ready dict per mass ratio:
    ``mass_ratio``, ``mass`` (kg), ``optimum_at_edge`` and ``tunings`` {name:
    {``stiffness`` N/m, ``damping`` N s/m, ``settling_time`` s or None}} for each of
    :data:`~cdpr_tmd.studies.linear.TUNINGS`."""
    rows = []
    for i, mu in enumerate(np.asarray(study["mass_ratio"]).tolist()):
        rows.append(
            {
                "mass_ratio": mu,
                "mass": float(study["mass"][i]),
                "optimum_at_edge": bool(study["at_edge"][i]),
                "tunings": {
                    name: {
                        "stiffness": _num(study["stiffness"][i][j]),
                        "damping": _num(study["damping"][i][j]),
                        "settling_time": _num(study["settling_time"][i][j]),
                    }
                    for j, name in enumerate(TUNINGS)
                },
            }
        )
    return rows


def tunings_comparison(
    cfg: dict | LinearSettings,
    case: Case | None = None,
    *,
    executor=None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
) -> dict | None:
    """The report's comparison: :func:`linear_summary` and the mass-ratio study at the
    configured TMD's mass ratio only (``1 + 4 + search_rounds x search_points^2``
    simulations: 248 with the built-in keys).

    Returns
    -------
    dict or None
        None if no tuning exists (``k_e = 0``: zero pretension); otherwise
        ``linear_summary(case)`` with ``time_domain`` (one row of
        :func:`mass_ratio_rows`; each tuning also has its ``frequency_ratio``,
        ``damping_ratio`` and linear ``slowest_decay_rate`` (1/s) with this ``b_e``),
        ``best_closed_form`` (the name of the closed form that settles first, or None),
        ``optimum_gain_percent`` (how much faster the time-domain optimum settles than
        it, or None), ``settling_time_no_tmd`` (s or None), ``n_simulations``,
        ``search_points`` and ``search_rounds``.  ``executor`` and ``chunk_size``: see
        :func:`~cdpr_tmd.studies.linear.mass_ratio_study`.
    """
    st = _settings_of(cfg, check_size=False)  # it runs one mass ratio, not the study
    case = st.case if case is None else case
    mode = st.mode
    out = linear_summary(case, mode)
    if out["tunings_unavailable"] is not None:
        return None
    points, rounds = st.search_points, st.search_rounds
    study = mass_ratio_study(case, [out["mass_ratio"]], points=points, rounds=rounds,
                             executor=executor, chunk_size=chunk_size, mode=mode)  # fmt: skip
    row = mass_ratio_rows(study)[0]
    structure = linear_parameters(case, mode).without_tmd()
    m_a = row["mass"]
    for t in row["tunings"].values():
        k, b = t["stiffness"], t["damping"]
        ok = k is not None and b is not None and k > 0
        t["frequency_ratio"] = math.sqrt(k / m_a) / structure.natural_frequency() if ok else None
        t["damping_ratio"] = b / (2.0 * math.sqrt(k * m_a)) if ok else None
        t["slowest_decay_rate"] = (
            structure.with_tmd(m_a, k, b).slowest_decay_rate() if ok else None
        )
    settled = {n: t["settling_time"] for n, t in row["tunings"].items()
               if n in CLOSED_FORMS and t["settling_time"] is not None}  # fmt: skip
    best = min(settled, key=settled.get) if settled else None
    t_opt = row["tunings"]["time_domain_optimum"]["settling_time"]
    out["time_domain"] = row
    out["best_closed_form"] = best
    out["optimum_gain_percent"] = (
        100.0 * (1.0 - t_opt / settled[best]) if best is not None and t_opt is not None else None
    )
    out["settling_time_no_tmd"] = _num(study["settling_time_no_tmd"])
    out["n_simulations"] = study["n_simulations"]
    out["search_points"], out["search_rounds"] = points, rounds
    return out


def _study_from_dataset(ds) -> dict:
    return {
        "mass_ratio": ds["mass_ratio"].values,
        "mass": ds["tmd_mass"].values,
        "stiffness": ds["tmd_stiffness"].values,
        "damping": ds["tmd_damping"].values,
        "settling_time": ds["settling_time"].values,
        "at_edge": ds["at_edge"].values,
    }


def linear_study(
    cfg: dict | LinearSettings,
    out_dir: str | Path | None = None,
    *,
    quiet: bool = False,
    executor=None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    scheduler: str | None = None,
    security=None,
    scheduler_timeout: float = DEFAULT_TIMEOUT,
) -> dict:
    """``cdpr-tmd linear``: :func:`linear_summary` of the configured case; with
    ``out_dir``, also the natural-frequency map over the ``[workspace]`` grid and the
    mass-ratio study over ``[linear]``, written to ``<out_dir>/linear.nc`` (reused when
    made from the same inputs and intact) with their figures.

    ``executor`` / ``scheduler``, ``security``, ``scheduler_timeout`` and
    ``chunk_size`` are those of :func:`~cdpr_tmd.workflows.paper.sweep_study`: the
    mass-ratio study's simulations run there (only with ``out_dir``: without it there
    is no simulation, and a ``scheduler`` is refused).

    Returns
    -------
    dict
        :func:`linear_summary`; with ``out_dir`` also ``file``, ``figures``,
        ``n_simulations``, ``n_computed``, ``elapsed_s``, ``settling_time_no_tmd`` (s)
        and ``mass_ratio_study`` (:func:`mass_ratio_rows`).
    """
    st = _settings_of(cfg)
    case = st.case
    summary = linear_summary(case, st.mode)
    if out_dir is None:
        if scheduler is not None:
            raise ConfigError("--scheduler", "linear simulates only with --out DIR")
        return summary
    if summary["tunings_unavailable"] is not None:
        raise ConfigError(
            "robot.pretension",
            "must be > 0 N for the mass-ratio study of linear --out (its tunings need "
            "k_e = sum(pt/l0) > 0; without --out the linear analysis reports what exists)",
        )
    out_dir = Path(out_dir)
    xs, ys = st.xs, st.ys
    check_pose_grid(st.max_simulations, xs.size * ys.size,
                    "the linear study's natural-frequency map")  # fmt: skip
    for x in (xs[0], xs[-1]):
        for y in (ys[0], ys[-1]):
            case.at_pose(x, y)  # refuses a grid that leaves the workspace, before any work
    mus = st.mass_ratios
    points, rounds = st.search_points, st.search_rounds
    toml = st.toml
    key = linear_key(case, xs, ys, mus, (points, rounds), toml)
    path = confined(out_dir, "linear.nc")
    t0 = time.perf_counter()
    total = linear_study_size(mus.size, points, rounds)
    if out_dir.is_dir():
        remove_stale_partials(out_dir)
    computed = 0
    with study_executor(executor, scheduler, security=security, timeout=scheduler_timeout) as ex:
        ds, why = check_existing(path, key, study="linear", schema_for=_schemas)
        if ds is None:
            if why is not None:
                note(why)
            writable_folder(out_dir)
            with progress_bar(total, "linear", quiet) as update:
                ds = run_linear_study(case, xs, ys, mus, points=points, rounds=rounds,
                                      config_toml=toml, created=utc_now(), progress=update,
                                      executor=ex, chunk_size=chunk_size,
                                      mode=summary["mode"])  # fmt: skip
            write_dataset(ds, path)
            computed = int(ds.attrs["n_simulations"])
    summary.update(
        {
            "file": str(path),
            "n_simulations": int(ds.attrs["n_simulations"]),
            "n_computed": computed,
            "elapsed_s": time.perf_counter() - t0,
            "settling_time_no_tmd": _num(ds["settling_time_no_tmd"].values),
            "frequency_map": {
                "hz_min": float(np.nanmin(ds["natural_frequency"].values) / (2 * math.pi)),
                "hz_max": float(np.nanmax(ds["natural_frequency"].values) / (2 * math.pi)),
            },
            "mass_ratio_study": mass_ratio_rows(_study_from_dataset(ds)),
        }
    )
    summary["figures"] = [str(p) for p in save_figures(plot_linear(ds), out_dir)]
    return summary


# -- the declaration -------------------------------------------------------------------
def _schemas(name: str):
    """The schema of ``linear.nc`` (the only file this module reads back)."""
    return SCHEMA if name == "linear" else None


def _run(st: LinearSettings, ctx: RunContext) -> dict:
    c = ctx.cluster
    s = linear_study(st, ctx.out_dir, quiet=ctx.quiet, executor=c.executor,
                     chunk_size=c.chunk_size, scheduler=c.scheduler, security=c.security,
                     scheduler_timeout=c.timeout)  # fmt: skip
    for w in s["warnings"]:
        note(f"warning: {w}")
    return s


def _eig_text(pairs: list) -> str:
    return ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in pairs)


def _lines(s: dict) -> list[str]:
    """What ``cdpr-tmd linear`` prints: the eigenvalues, the tunings, the modes; with
    ``--out`` the mass-ratio study."""
    w = s["natural_frequency"]
    lines = [
        f"pose ({s['pose'][0]:g}, {s['pose'][1]:g}) m: k_e = {s['linear_stiffness']:.5g} N/m, "
        f"natural frequency {w['rad_s']:.5g} rad/s ({w['hz']:.5g} Hz)",
        "eigenvalues without TMD (1/s): " + _eig_text(s["eigenvalues"]["without_tmd"]),
        f"eigenvalues with TMD (m_a {s['tmd']['mass']:g} kg, k_a {s['tmd']['stiffness']:g} N/m, "
        f"b_a {s['tmd']['damping']:g} N s/m): " + _eig_text(s["eigenvalues"]["with_tmd"]),
        f"tunings for m_a = {s['tmd']['mass']:g} kg (mass ratio {s['mass_ratio']:.4g}):",
    ]
    if s["tunings_unavailable"] is not None:
        lines.append("  " + s["tunings_unavailable"])
    for name, t in s["tunings"].items():
        decay = (f", slowest decay rate {t['slowest_decay_rate']:.5g} 1/s"
                 if t["criterion"] == "max_decay" else "")  # fmt: skip
        lines.append(
            f"  {name:17s} k_a = {t['stiffness']:.5g} N/m, b_a = {t['damping']:.5g} N s/m "
            f"(f = {t['frequency_ratio']:.5g}, zeta_a = {t['damping_ratio']:.5g}{decay})"
        )
    lines += modes_lines(s.get("out_of_plane_modes", []), s["mode"])
    if "file" in s:
        lines.append(f"linear: {s['n_simulations']} simulations ({s['n_computed']} computed) in "
                     f"{s['elapsed_s']:.2f} s -> {s['file']}")  # fmt: skip
        for row in s["mass_ratio_study"]:
            parts = [f"{n} {fmt(t['settling_time'], ' s', 4)}" for n, t in row["tunings"].items()]
            lines.append(f"  mu {row['mass_ratio']:.4g}: " + ", ".join(parts))
    return lines


def _report(s: dict) -> list[tuple]:
    """The tunings at the configured mass, and the mass-ratio study with ``--out``."""
    w = s["natural_frequency"]
    blocks: list[tuple] = [
        ("h2", "Linear analysis and classic tunings"),
        (
            "p",
            f"At the pose ({s['pose'][0]:g}, {s['pose'][1]:g}) m the linearised platform "
            f"has k_e = {s['linear_stiffness']:.5g} N/m and a natural frequency of "
            f"{w['hz']:.5g} Hz; tunings for m_a = {s['tmd']['mass']:g} kg (mass ratio "
            f"{s['mass_ratio']:.4g}, mode {s['mode']}).",
        ),  # fmt: skip
    ]
    rows = [[name, f"{t['stiffness']:.5g}", f"{t['damping']:.5g}",
             f"{t['frequency_ratio']:.5g}", f"{t['damping_ratio']:.5g}"]
            for name, t in s["tunings"].items()]  # fmt: skip
    if rows:
        blocks.append(("table", ["Tuning", "k_a (N/m)", "b_a (N s/m)", "f", "zeta_a"], rows))
    elif s["tunings_unavailable"] is not None:
        blocks.append(("p", s["tunings_unavailable"]))
    if "mass_ratio_study" in s and s["mass_ratio_study"]:
        names = list(s["mass_ratio_study"][0]["tunings"])
        blocks.append((
            "table", ["mass ratio", *(f"{n} (s)" for n in names)],
            [[f"{row['mass_ratio']:.4g}", *(fmt(row["tunings"][n]["settling_time"], "", 4)
                                           for n in names)]
             for row in s["mass_ratio_study"]],
        ))  # fmt: skip
    return blocks


STUDY = Study(
    name="linear",
    title="cdpr-tmd linear: the linearised platform and the classic TMD tunings",
    help="linearised platform: eigenvalues, classic TMD tunings; with --out, the "
    "frequency map and closed forms vs the time-domain optimum over mass ratios",
    docs="docs/linear.md",
    report=_report,
    lines=_lines,
    settings=linear_settings,
    run=_run,
    files=(ResultsFile("linear", SCHEMA, plot_linear),),
    out_optional=True,
    in_reproduce=False,
    tiny=(
        "linear.n_mass_ratios=2",
        "linear.search_points=3",
        "linear.search_rounds=1",
        "workspace.nx=3",
        "workspace.ny=3",
    ),  # fmt: skip
)
