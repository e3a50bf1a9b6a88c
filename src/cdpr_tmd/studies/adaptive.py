"""Pose-scheduled TMDs over the workspace (``cdpr-tmd adaptive``, ``docs/adaptive.md``).

The platform's natural frequency changes over the workspace, so a TMD tuned at one
pose is detuned at another; the robot knows its pose, so a TMD whose stiffness and
damping (or an electromagnetic TMD's load resistance) follow it can stay tuned.  At a
fixed TMD mass ``m_a`` (``tmd.mass``), over the study's pose grid (``adaptive.nx`` x
``adaptive.ny`` over the ``[workspace]`` extent):

``scheduled_optimum``
    At each pose, the (k_a, b_a) of least settling time: a global grid in
    ``(ln k_a, ln b_a)`` around the rule's values (``adaptive.global_points`` per
    value), then its ``adaptive.starts`` best points polished (``adaptive.points`` per
    value, ``adaptive.rounds`` grids, each spanning one step of the previous one around
    the best point so far; :func:`pose_search`), every round of every pose in one
    batch; the centre-tuned and robust
    designs compete at every pose (so the schedule is never worse than either, pose by
    pose).
``scheduled_rule``
    What a controller can evaluate: the closed-form tuning ``adaptive.rule``
    (:data:`~cdpr_tmd.model.tunings.CLOSED_FORMS`) for the linearised platform at the
    pose (its local stiffness ``k_e = sum(T_i / l0_i)``).
``scheduled_em``
    The electromagnetic TMD (the configured ``force_constant``, ``coil_resistance``,
    ``inductance``, ``friction``), its spring fixed at the centre-tuned stiffness, only
    its load resistance R_l scheduled: a 1-D search of the same kind in ``ln R_l``
    within ``[load_resistance_min, load_resistance_max]``, from the R_l whose coil
    damping ``K^2 / (R_c + R_l)`` is the rule's damping.  Its parasitic mechanical
    damping is ``tmd.damping`` when the configured TMD is electromagnetic, else 0.
``centre_tuned``
    The passive TMD of least settling time at the configured pose (the
    ``scheduled_optimum`` search there), everywhere.
``workspace_robust``
    The passive TMD of least worst settling time over the ``[optimize]`` pose grid
    (:func:`~cdpr_tmd.studies.optimize.optimize_tmd`, mass fixed, seeded with the
    centre-tuned design and every pose's optimum), everywhere.

Every design and no TMD are then simulated at every pose of the grid (the values of a
schedule at a pose are exactly those a schedule file gives there,
:mod:`cdpr_tmd.model.schedule`).

The comparison (``docs/semi_active.md``): the centre-tuned TMD's spring with a
semi-active damper (the configured ``tmd.damping_min``, ``damping_max``, ``control``,
``gain``) and with an ideal actuator besides its damper (``tmd.gain``,
``tmd.force_limit``), over the same grid; the average power each needs at the
configured pose and at its worst pose: the active one ``int |F v| dt`` over the run
divided by the settling time (W), the semi-active one the power its damper dissipates
(it needs only its valve's control power, not modelled); every simulation, these power
runs too, is a batch of the study's backend.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.schedule import schedule_csv
from cdpr_tmd.model.tunings import CLOSED_FORMS
from cdpr_tmd.numerics.status import Status
from cdpr_tmd.studies.optimize import Problem, optimize_tmd
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance

DESIGNS = ("centre_tuned", "workspace_robust", "scheduled_optimum", "scheduled_rule",
           "scheduled_em")  # fmt: skip
#: The schedules written as CSV files (``docs/adaptive.md``): design -> file name.
SCHEDULE_FILES = {
    "scheduled_optimum": "adaptive_schedule.csv",
    "scheduled_rule": "adaptive_schedule_rule.csv",
    "scheduled_em": "adaptive_schedule_em.csv",
}

#: The controlled TMDs compared with the passive and scheduled ones (issue 18, part 4).
CONTROLLED = ("semi_active", "active")
#: The state of the controlled models holding their device's energy account (``e_device``,
#: ``e_actuator``: the fifth, after z1, v1, z2, v2), J.
ENERGY_STATE = 4

#: What an adaptive results file holds (checked on every open).
SCHEMA = Schema(
    {
        "settling_time": ("design", "y", "x"),
        "reduction_percent": ("design", "y", "x"),
        "stiffness": ("design", "y", "x"),
        "damping": ("design", "y", "x"),
        "load_resistance": ("y", "x"),
        "settling_time_no_tmd": ("y", "x"),
        "controlled_settling_time": ("controlled", "y", "x"),
        "controlled_power": ("controlled", "where"),
    },
    ("mass", "pose_x", "pose_y", "rule", "force_constant", "coil_resistance",
     "em_parasitic_damping", "n_simulations"),
)  # fmt: skip


def adaptive_key(case: Case, xs, ys, settings: dict, toml: str) -> str:
    """The study key: the configuration, the case, the grid and the settings (the
    keyword arguments of :func:`run_adaptive_study`)."""
    return study_key("adaptive", toml, case_key(case), np.asarray(xs), np.asarray(ys),
                     repr(sorted(settings.items())))  # fmt: skip


def rule_design(case: Case, rule: str) -> tuple[float, float]:
    """``(k_a N/m, b_a N s/m)`` of the closed-form tuning ``rule`` for ``case``'s TMD
    mass at ``case``'s pose (the linearised platform there)."""
    lp = linear_parameters(case.without_tmd())
    t = CLOSED_FORMS[rule](lp.m_e, lp.k_e, case.tmd.mass)
    return float(t.stiffness), float(t.damping)


def mechanical_base(case: Case) -> Case:
    """``case`` with a mechanical TMD of its mass and no schedule (the passive and the
    scheduled mechanical designs)."""
    return case.replace(tmd=dataclasses.replace(case.tmd, kind="mechanical", schedule=""))


def em_base(case: Case, stiffness: float) -> Case:
    """``case`` with the electromagnetic TMD of the scheduled_em design (module
    docstring): the configured electromagnetic values, ``stiffness`` (N/m), its
    parasitic damping, no schedule."""
    t = case.tmd
    parasitic = t.damping if t.kind == "electromagnetic" else 0.0
    return case.replace(tmd=dataclasses.replace(t, kind="electromagnetic", schedule="",
                                                stiffness=stiffness, damping=parasitic))  # fmt: skip


def _settling(res, penalty: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(res.settling_time, dtype=float)
    return t, np.where(np.isfinite(t), t, penalty)


def pose_search(
    make: Callable[[int, np.ndarray], Case],
    start: np.ndarray,
    half: np.ndarray,
    log_bounds: tuple[np.ndarray, np.ndarray],
    points: int,
    rounds: int,
    penalty: float,
    backend: Backend,
    progress: Callable[[int], None] | None = None,
    *,
    global_points: int = 0,
    starts: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """At each of ``n`` poses independently, the values of least settling time.

    The start is evaluated first; then (``global_points`` > 0) a global grid of
    ``global_points`` per value over ``ln start +- half``; then ``rounds`` polishing
    grids of ``points`` per value around each of the ``starts`` best points so far (the
    global grid's best distinct points, the start among them), each spanning one step
    of the previous grid on each side of that start's best point (the first: one step
    of the global grid, or ``+- half`` without one). Every round of every pose is one
    batch of ``backend``. With ``global_points = 0`` and ``starts = 1`` it is the plain
    refinement of the start.

    Parameters
    ----------
    make : callable
        ``make(p, values)``: the case at pose ``p`` with the ``d`` searched values.
    start : ndarray, shape (n, d)
        Where each pose's search starts (evaluated first), > 0.
    half : ndarray, shape (d,)
        Half-width of the first grid in ``ln`` of each value.
    log_bounds : (ndarray, ndarray), each shape (d,)
        The bounds of ``ln`` of each value (``-inf``, ``inf`` allowed).
    points, rounds : int
        Polishing grid points per value (>= 2), polishing grids.
    penalty : float
        The value of a response that does not settle (``solver.t_max``), s.
    backend : Backend
    global_points : int
        Points per value of the global grid (0: none).
    starts : int
        Polished points per pose (>= 1).

    Returns
    -------
    best : ndarray, shape (n, d)
        Each pose's best values.
    best_time : ndarray, shape (n,)
        Their settling time, s (NaN: not settled).
    start_time : ndarray, shape (n,)
        The start's settling time, s (NaN: not settled).
    n_simulations : int
    """
    n, d = start.shape
    lo_u, hi_u = log_bounds
    res = backend([make(p, start[p]) for p in range(n)], progress=progress)
    start_time, start_f = _settling(res, penalty)
    n_sim = n
    # The candidates of each pose: (n, S, d) in ln, their times and objective values.
    cand_u, cand_v = np.log(start)[:, None, :], start[:, None, :].astype(float)
    cand_t, cand_f = start_time[:, None], start_f[:, None]
    h = np.tile(np.asarray(half, dtype=float), (n, 1))
    if global_points > 0:
        c0 = np.log(start)
        lo, hi = np.maximum(c0 - h, lo_u), np.minimum(c0 + h, hi_u)
        u, v, t, f = _grid_round(make, lo, hi, global_points, penalty, backend, progress)
        n_sim += u.shape[0] * u.shape[1]
        cand_u = np.concatenate([cand_u, u], axis=1)
        cand_v = np.concatenate([cand_v, v], axis=1)
        cand_t = np.concatenate([cand_t, t], axis=1)
        cand_f = np.concatenate([cand_f, f], axis=1)
        h = (hi - lo) / (global_points - 1)
    # The starts: the best candidates (a stable sort: the rule's values first on a tie).
    order = np.argsort(cand_f, axis=1, kind="stable")[:, : max(1, min(starts, cand_f.shape[1]))]
    rows = np.arange(n)[:, None]
    centre = cand_u[rows, order]  # (n, S, d)
    best_v = cand_v[rows, order]  # the values simulated (exactly)
    best_f = cand_f[rows, order]  # (n, S)
    best_t = cand_t[rows, order]
    ns = centre.shape[1]
    h = np.repeat(h[:, None, :], ns, axis=1)
    for _ in range(rounds):
        lo = np.maximum(centre - h, lo_u).reshape(n * ns, d)
        hi = np.minimum(centre + h, hi_u).reshape(n * ns, d)
        u, v, t, f = _grid_round(lambda q, x: make(q // ns, x), lo, hi, points, penalty,
                                 backend, progress)  # fmt: skip
        n_sim += u.shape[0] * u.shape[1]
        j = np.argmin(f, axis=1)
        k = np.arange(n * ns)
        fj, tj = f[k, j].reshape(n, ns), t[k, j].reshape(n, ns)
        uj, vj = u[k, j].reshape(n, ns, d), v[k, j].reshape(n, ns, d)
        better = fj < best_f
        centre[better], best_t[better], best_f[better] = uj[better], tj[better], fj[better]
        best_v[better] = vj[better]
        h = ((hi - lo) / (points - 1)).reshape(n, ns, d)
    s = np.argmin(best_f, axis=1)  # the first start on a tie
    return best_v[np.arange(n), s], best_t[np.arange(n), s], start_time, n_sim


def _grid_round(make, lo, hi, points, penalty, backend, progress):
    """One batch: a grid of ``points`` per value spanning ``[lo, hi]`` (m, d) in ``ln``
    for each of ``m`` searches (``make(q, values)`` the case of search ``q``); returns
    the grid ``u`` (m, G, d) in ``ln``, its values ``exp(u)`` as simulated, and their
    times and objective values (m, G)."""
    m, d = lo.shape
    axes = np.meshgrid(*([np.linspace(0.0, 1.0, points)] * d), indexing="ij")
    frac = np.stack([a.ravel() for a in axes], axis=1)  # (G, d)
    u = lo[:, None, :] + (hi - lo)[:, None, :] * frac[None]
    v = np.exp(u)
    res = backend([make(q, v[q, g]) for q in range(m) for g in range(frac.shape[0])],
                  progress=progress)  # fmt: skip
    t, f = _settling(res, penalty)
    return u, v, t.reshape(m, -1), f.reshape(m, -1)


def run_adaptive_study(
    case: Case,
    xs: np.ndarray,
    ys: np.ndarray,
    *,
    rule: str,
    points: int,
    rounds: int,
    global_points: int = 0,
    starts: int = 1,
    stiffness_span: float,
    damping_span: float,
    load_resistance: tuple[float, float],
    robust: dict,
    key: str = "",
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """The study (``"adaptive"``): the five designs of the module docstring over the
    grid ``xs`` x ``ys`` (m).

    Parameters
    ----------
    case : Case
        The configured case (its pose: the centre-tuned design's; its TMD mass, kg).
    xs, ys : ndarray
        The pose grid, m.
    rule : str
        One of :data:`~cdpr_tmd.model.tunings.CLOSED_FORMS`.
    points, rounds : int
        The per-pose search's polishing grids (:func:`pose_search`).
    global_points, starts : int
        Its global grid and polished starts (:func:`pose_search`).
    stiffness_span, damping_span : float
        The first grid spans each value times / divided by ``1 + span``.
    load_resistance : (lo, hi)
        R_l bounds of the electromagnetic schedule, ohm.
    robust : dict
        The workspace-robust search: ``poses`` (tuple of (x, y), m), ``stiffness`` and
        ``damping`` (intervals, N/m and N s/m), ``max_stroke`` (m), ``metric`` and
        ``budget`` (:func:`~cdpr_tmd.studies.optimize.optimize_tmd`'s keywords).
    key : str
        The study key (:func:`adaptive_key`).
    progress : callable, optional
        ``progress(n)`` after each batch of ``n`` simulations.
    backend : Backend
        Where the simulations run.
    """
    mech = mechanical_base(case)
    m = float(mech.tmd.mass)
    penalty = float(case.solver.t_max)
    poses = [(float(x), float(y)) for y in ys for x in xs] + [(case.x, case.y)]
    at = [mech.at_pose(x, y) for x, y in poses]
    rules = np.array([rule_design(c, rule) for c in at])  # (n + 1, 2)
    half = np.log1p([stiffness_span, damping_span])
    inf = np.full(2, np.inf)
    best, best_t, rule_t, n_sim = pose_search(
        lambda p, v: at[p].with_tmd(m, float(v[0]), float(v[1])), rules, half,
        (-inf, inf), points, rounds, penalty, backend, progress,
        global_points=global_points, starts=starts)  # fmt: skip
    centre = np.array([m, *best[-1]])
    # The workspace-robust passive design (the centre-tuned one a seed).
    lo = np.array([m, robust["stiffness"][0], robust["damping"][0]])
    hi = np.array([m, robust["stiffness"][1], robust["damping"][1]])
    problem = Problem(mech, tuple(robust["poses"]), "worst", robust["metric"], lo, hi,
                      robust["max_stroke"], **robust.get("frf", {}))  # fmt: skip
    # Seeds: the centre-tuned design first, then every pose's optimum (the robust design
    # is a compromise between them).
    seeds = np.unique(np.column_stack([np.full(len(best), m), best]), axis=0)
    seeds = np.concatenate([centre[None, :], seeds[~np.all(seeds == centre, axis=1)]])
    r = optimize_tmd(problem, progress=progress, seeds=seeds, backend=backend,
                     **robust["budget"])  # fmt: skip
    n_sim += r.n_simulations
    grid = at[:-1]
    ng = len(grid)
    passive = np.array([centre, r.tmd])
    res = backend([c.with_tmd(*map(float, t)) for t in passive for c in grid], progress=progress)
    n_sim += 2 * ng
    t_passive, f_passive = _settling(res, penalty)
    t_passive, f_passive = t_passive.reshape(2, ng), f_passive.reshape(2, ng)
    # The electromagnetic TMD with R_l scheduled.
    em = em_base(case, float(centre[1]))
    t_em = em.tmd
    lo_r, hi_r = load_resistance
    r_rule = t_em.force_constant**2 / np.maximum(rules[:-1, 1] - t_em.damping, 1e-300)
    r_start = np.clip(r_rule - t_em.coil_resistance, lo_r, hi_r)[:, None]
    em_at = [em.at_pose(c.x, c.y) for c in grid]
    rl, em_time, _, n_em = pose_search(
        lambda p, v: em_at[p].replace(tmd=dataclasses.replace(t_em, load_resistance=float(v[0]))),
        r_start, half[1:], (np.log([lo_r]), np.log([hi_r])), points, rounds, penalty,
        backend, progress, global_points=global_points, starts=starts)  # fmt: skip
    n_sim += n_em
    coil = t_em.force_constant**2 / (t_em.coil_resistance + rl[:, 0])
    # Its values as a passive mechanical TMD at each pose: one more candidate.
    em_equiv = np.stack([np.full(ng, t_em.stiffness), t_em.damping + coil], axis=1)
    res = backend([c.with_tmd(m, float(k), float(b)) for c, (k, b) in zip(grid, em_equiv, strict=True)],
                  progress=progress)  # fmt: skip
    n_sim += ng
    t_equiv, f_equiv = _settling(res, penalty)
    # The schedule: the search's best, unless another design's values are better at the pose
    # (the passive ones, the electromagnetic schedule's as a mechanical TMD).
    sched = best[:-1].copy()
    sched_t = best_t[:-1].copy()
    sched_f = np.where(np.isfinite(sched_t), sched_t, penalty)
    values = [np.tile(passive[0, 1:], (ng, 1)), np.tile(passive[1, 1:], (ng, 1)), em_equiv]
    for v, t, f in zip(values, [*t_passive, t_equiv], [*f_passive, f_equiv], strict=True):
        better = f < sched_f
        sched[better] = v[better]
        sched_t[better] = t[better]
        sched_f[better] = f[better]
    none = backend([c.without_tmd() for c in grid], progress=progress)
    n_sim += ng
    ctl_t, ctl_p, n_ctl = controlled_designs(case, centre, grid, penalty, backend, progress)
    n_sim += n_ctl
    shape = (len(ys), len(xs))
    t0 = np.asarray(none.settling_time, dtype=float).reshape(shape)
    times = np.stack([t_passive[0], t_passive[1], sched_t, rule_t[:-1], em_time]).reshape(
        len(DESIGNS), *shape)  # fmt: skip
    ones = np.ones(ng)
    stiff = np.stack([centre[1] * ones, r.tmd[1] * ones, sched[:, 0], rules[:-1, 0],
                      t_em.stiffness * ones]).reshape(len(DESIGNS), *shape)  # fmt: skip
    damp = np.stack([centre[2] * ones, r.tmd[2] * ones, sched[:, 1], rules[:-1, 1],
                     t_em.damping + coil]).reshape(len(DESIGNS), *shape)  # fmt: skip
    dims = ("design", "y", "x")
    data = {
        "settling_time": (dims, times, {"units": "s", "long_name": "settling time (NaN: not settled)"}),
        "reduction_percent": (dims, 100.0 * (1.0 - times / t0[None]),
                              {"units": "%", "long_name": "settling time reduction against no TMD"}),
        "stiffness": (dims, stiff, {"units": "N/m", "long_name": "TMD stiffness k_a at the pose"}),
        "damping": (dims, damp, {"units": "N s/m", "long_name": "TMD damping at the pose (scheduled_em: "
                                 "parasitic + coil K^2 / (R_c + R_l))"}),
        "load_resistance": (("y", "x"), rl[:, 0].reshape(shape),
                            {"units": "ohm", "long_name": "scheduled_em: load resistance R_l"}),
        "settling_time_no_tmd": (("y", "x"), t0, {"units": "s"}),
        "controlled_settling_time": (("controlled", "y", "x"), ctl_t.reshape(len(CONTROLLED), *shape),
                                     {"units": "s", "long_name": "the centre-tuned TMD with a semi-active damper / an actuator"}),
        "controlled_power": (("controlled", "where"), ctl_p,
                             {"units": "W", "long_name": "average power: active int |F v| dt / settling time; semi-active: dissipated"}),
        "robust_objective": ((), float(r.objective), {"units": "s", "long_name": "workspace_robust: worst settling time over the [optimize] pose grid"}),
        "robust_stroke": ((), float(r.stroke), {"units": "m"}),
    }  # fmt: skip
    coords = {
        "design": list(DESIGNS),
        "controlled": list(CONTROLLED),
        "where": ["pose", "worst"],
        "x": ("x", np.asarray(xs, dtype=float), {"units": "m"}),
        "y": ("y", np.asarray(ys, dtype=float), {"units": "m"}),
    }
    attrs = {
        **provenance("adaptive", key, config_toml, created),
        "mass": m,
        "pose_x": case.x,
        "pose_y": case.y,
        "rule": rule,
        "force_constant": float(t_em.force_constant),
        "coil_resistance": float(t_em.coil_resistance),
        "em_parasitic_damping": float(t_em.damping),
        "n_simulations": int(n_sim),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def controlled_case(case: Case, centre: np.ndarray, kind: str) -> Case:
    """``case`` with the centre-tuned TMD ``centre`` ((m_a, k_a, b_a)) made ``kind``
    (``"semi_active"``: its damper replaced by the configured controlled one;
    ``"active"``: an actuator added), the configured control values kept."""
    t = dataclasses.replace(case.tmd, kind=kind, schedule="", mass=float(centre[0]),
                            stiffness=float(centre[1]), damping=float(centre[2]))  # fmt: skip
    return case.replace(tmd=t)


def controlled_designs(case, centre, grid, penalty, backend, progress):
    """The comparison's controlled TMDs (:data:`CONTROLLED`) over the grid's cases:
    settling times (2, n) s, average powers (2, 2) W at the configured pose and at each
    one's worst pose (the energy account at the end of those four runs, one more batch
    of ``backend``), and the simulation count."""
    bases = [controlled_case(case, centre, k) for k in CONTROLLED]
    res = backend([b.at_pose(c.x, c.y) for b in bases for c in grid], progress=progress)
    t, f = _settling(res, penalty)
    t, f = t.reshape(len(CONTROLLED), -1), f.reshape(len(CONTROLLED), -1)
    runs = []
    for q, b in enumerate(bases):
        worst = grid[int(np.argmax(f[q]))]
        runs += [b, b.at_pose(worst.x, worst.y)]
    r = backend(runs, progress=progress)
    ok = (np.asarray(r.status) == Status.SETTLED.value) & (r.settling_time > 0.0)
    energy = r.final_state[:, ENERGY_STATE]
    power = np.where(ok, energy / np.where(ok, r.settling_time, 1.0), np.nan)
    return t, power.reshape(len(CONTROLLED), 2), t.size + len(runs)


def schedule_table(ds: xr.Dataset, design: str) -> str:
    """The CSV schedule (:mod:`cdpr_tmd.model.schedule`) of a scheduled design of an
    adaptive results file: ``stiffness_N_per_m``, ``damping_N_s_per_m`` at each pose;
    for ``scheduled_em`` its fixed stiffness and parasitic damping and the scheduled
    ``load_resistance_ohm`` (apply it to an electromagnetic TMD with the study's
    ``force_constant`` and ``coil_resistance``)."""
    d = ds["design"].values.tolist().index(design)
    k = ds["stiffness"].values[d]
    if design == "scheduled_em":
        cols = {"stiffness_N_per_m": k,
                "damping_N_s_per_m": np.full_like(k, ds.attrs["em_parasitic_damping"]),
                "load_resistance_ohm": ds["load_resistance"].values}  # fmt: skip
        what = (f"electromagnetic TMD: tmd.kind = \"electromagnetic\", tmd.mass = "
                f"{ds.attrs['mass']!r}, tmd.force_constant = {ds.attrs['force_constant']!r}, "
                f"tmd.coil_resistance = {ds.attrs['coil_resistance']!r}")  # fmt: skip
    else:
        cols = {"stiffness_N_per_m": k, "damping_N_s_per_m": ds["damping"].values[d]}
        what = f"mechanical TMD: tmd.mass = {ds.attrs['mass']!r}"
    comment = (f"cdpr-tmd adaptive: the {design} schedule ({what}); tmd.schedule = this file "
               "(docs/adaptive.md)")  # fmt: skip
    return schedule_csv(ds["x"].values, ds["y"].values, cols, comment)


def design_statistics(ds: xr.Dataset) -> list[dict]:
    """Per design: ``name``, ``worst`` (s; None if a pose did not settle),
    ``pose_of_worst`` ([x, y] m), ``mean`` (s, over the settled poses), ``at_pose`` (s,
    at the grid pose nearest the configured one), ``mean_reduction_percent``,
    ``not_settled``; JSON-ready."""
    from cdpr_tmd.studies.workspace import map_statistics

    xs, ys = ds["x"].values, ds["y"].values
    pose = (ds.attrs["pose_x"], ds.attrs["pose_y"])
    out = []
    for d, name in enumerate(ds["design"].values.tolist()):
        s = map_statistics(ds["settling_time"].values[d], xs, ys, pose, pose)
        red = ds["reduction_percent"].values[d]
        out.append({
            "name": str(name),
            "worst": s["worst"],
            "mean": s["mean"],
            "pose_of_worst": s["worst_at"],
            "at_pose": s["at_pose"],
            "mean_reduction_percent": (float(np.nanmean(red)) if np.isfinite(red).any()
                                       else None),
            "not_settled": s["not_settled"],
        })  # fmt: skip
    return out


__all__ = [
    "CONTROLLED",
    "DESIGNS",
    "controlled_case",
    "controlled_designs",
    "SCHEDULE_FILES",
    "SCHEMA",
    "adaptive_key",
    "design_statistics",
    "em_base",
    "mechanical_base",
    "pose_search",
    "rule_design",
    "run_adaptive_study",
    "schedule_table",
]
