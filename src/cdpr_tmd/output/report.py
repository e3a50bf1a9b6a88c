"""The reproduction report: ``report.md`` and a self-contained ``report.html``.

Built from the summary that :func:`cdpr_tmd.workflows.paper.reproduce` returns and
the figures it wrote; no simulation and no analysis happen here (the linearised
platform and Den Hartog's tunings come in ``summary["linear_analysis"]``), the report
only formats.  Both files come from the same
list of blocks (headings, paragraphs, tables, images).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from cdpr_tmd.fileio import atomic_write_text, confined
from cdpr_tmd.model.validity import (
    PEAK_FRACTION_OF_REST_LENGTH,
    tmd_strokes,
    validity_warnings,
)
from cdpr_tmd.reference import (
    PAPER_MASS_RATIO,
    PAPER_NO_TMD,
    PAPER_OPT_MASS,
    PAPER_OPT_SETTLING,
    PAPER_OPT_STIFFNESS,
    PAPER_REDUCTION,
)


def fmt_num(v, nd: int = 4) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, str):
        return v
    if isinstance(v, list):  # one value per TMD of a several-TMD design
        return " + ".join(fmt_num(x, nd) for x in v)
    return f"{v:.{nd}g}"


def figure_blocks(files) -> list[tuple]:
    """An image block for each PNG of ``files`` that exists (caption: its stem); the
    Markdown links it by name (it sits beside the report), the HTML embeds it."""
    out = []
    for f in files or []:
        p = Path(f)
        if p.suffix == ".png" and p.exists():
            out.append(("img", p, p.stem.replace("_", " ")))
    return out


def _diff(ours, paper) -> str:
    if ours is None or paper is None or isinstance(ours, str) or isinstance(paper, str):
        return "n/a"
    d = ours - paper
    rel = f" ({100 * d / paper:+.1f} %)" if paper else ""
    return f"{d:+.4g}{rel}"


def comparison_rows(summary: dict) -> list[list[str]]:
    """The first table: each number the paper reports beside ours."""
    sw = summary["sweep"]
    st = sw["stated_grid"]
    pt = summary["paper_tmd_at_centre"]
    ws = summary["workspace"]
    t0 = sw["no_tmd_settling_time"]
    red_paper_tmd = pt.get("reduction_percent")
    rows = [
        ("Settling time without TMD, centre (s)", PAPER_NO_TMD, t0),
        ("Optimum m_a, stated grid k_a <= 15 N/m (kg)", PAPER_OPT_MASS, st["optimum_mass"]),
        ("Optimum k_a, stated grid (N/m)", PAPER_OPT_STIFFNESS, st["optimum_stiffness"]),
        ("Settling time at optimum, stated grid (s)", PAPER_OPT_SETTLING, st["optimum_settling_time"]),
        ("Reduction at optimum, stated grid (%)", PAPER_REDUCTION, st["reduction_percent"]),
        ("Optimum m_a, grid extended to k_a <= "
         f"{sw['grid_stiffnesses'][1]:g} N/m (kg)", PAPER_OPT_MASS, sw["optimum_mass"]),
        ("Optimum k_a, extended grid (N/m)", PAPER_OPT_STIFFNESS, sw["optimum_stiffness"]),
        ("Settling time at optimum, extended grid (s)", PAPER_OPT_SETTLING, sw["optimum_settling_time"]),
        ("Reduction at optimum, extended grid (%)", PAPER_REDUCTION, sw["reduction_percent"]),
        ("Mass ratio m_a / m_e at optimum, extended grid", PAPER_MASS_RATIO, sw["mass_ratio"]),
        ("Settling time with the paper's TMD (0.057 kg, 22.6 N/m) (s)", PAPER_OPT_SETTLING,
         pt["settling_time"]),
        ("Reduction with the paper's TMD (%)", PAPER_REDUCTION, red_paper_tmd),
    ]  # fmt: skip
    # The paper's numbers exactly as printed; ours to 5 significant digits; the
    # calibrated preset's where it was re-simulated (its targets).
    preset = {t["name"]: t["model"] for t in (summary.get("calibrated_preset") or {})
              .get("targets", [])}  # fmt: skip
    of_preset = {0: "settling_time_no_tmd", 10: "settling_time_tmd", 11: "reduction"}
    out = [[name, f"{p:g}", fmt_num(preset.get(of_preset.get(i, "")), 5)
            if of_preset.get(i) in preset else "",
            fmt_num(o, 5), _diff(o, p)] for i, (name, p, o) in enumerate(rows)]  # fmt: skip
    corner, rest = ws["reduction_mean_corner_percent"], ws["reduction_mean_rest_percent"]
    homog = "n/a"
    if corner is not None and rest is not None:
        homog = (
            f"mean {rest:.2f} % (std {ws['reduction_std_rest_percent']:.2f}) away from the corner, "
            f"{corner:.2f} % in the corner; minimum {ws['reduction_min_percent']:.2f} % at "
            f"{ws['reduction_min_at']}"
        )
    out.append(["Workspace reduction", "homogeneous except the corners", "", homog, "see text"])
    return out


def preset_caveat(summary: dict) -> str | None:
    """The calibrated preset's caveats in one line, with its measured amplitude."""
    pr = summary.get("calibrated_preset")
    if not pr:
        return None
    peak, length = pr.get("peak_no_tmd"), pr.get("cable_length")
    amp = ""
    if peak is not None and length:
        amp = (f"; it sits at a large amplitude: peak {peak:.2g} m without the TMD at J = "
               f"{pr['parameters']['impulse']:.2g} N s, {peak / length:.2f} of the shortest "
               "cable's rest length")  # fmt: skip
    return (
        "Calibrated preset (src/cdpr_tmd/data/calibrated.toml, re-simulated by this "
        "run; blank where it was not): its fit is not unique (docs/calibration.md)"
        f"{amp}."
    )


def excitation_text(ex: dict, base: dict | None = None) -> str:
    """What excites the response, in words with its numbers (SI units), from the
    ``[excitation]`` table (``dataclasses.asdict`` of an
    :class:`~cdpr_tmd.model.params.Excitation`) and, when the frame moves, ``[base]``'s
    (``docs/loads.md``)."""
    kind = ex["kind"]
    until = f"for {ex['duration']:g} s" if ex.get("duration") else "until solver.t_max"
    if kind == "impulse":
        text = f"impulse, J = {ex['impulse']:g} N s"
    elif kind in ("half_sine", "rectangular"):
        text = f"{kind.replace('_', '-')} pulse, {ex['peak_force']:g} N for {ex['duration']:g} s"
    elif kind == "harmonic":
        text = f"harmonic force, {ex['amplitude']:g} N at {ex['frequency']:g} Hz, {until}"
    elif kind == "sweep":
        text = (f"{ex['chirp']} sweep, {ex['amplitude']:g} N from {ex['frequency_start']:g} "
                f"to {ex['frequency_end']:g} Hz over {ex['duration']:g} s")  # fmt: skip
    elif kind == "random":
        text = (f"random force, rms {ex['rms']:g} N, {ex['frequency_low']:g}-"
                f"{ex['frequency_high']:g} Hz, for {ex['duration']:g} s (seed {ex['seed']})")  # fmt: skip
    elif kind == "record":
        text = f"force record {Path(ex['file']).name}"
    else:
        text = "no force"
    if base and base.get("kind", "none") != "none":
        b = base["kind"]
        b_until = f"for {base['duration']:g} s" if base.get("duration") else "until solver.t_max"
        if b == "harmonic":
            move = f"harmonic, {base['amplitude']:g} m at {base['frequency']:g} Hz, {b_until}"
        elif b == "random":
            move = (f"random, rms {base['rms']:g} m, {base['frequency_low']:g}-"
                    f"{base['frequency_high']:g} Hz, for {base['duration']:g} s (seed {base['seed']})")  # fmt: skip
        else:
            move = f"record {Path(base['file']).name}"
        text += f"; the frame moving out of the plane: {move}"
    return text


def choices_rows(summary: dict) -> list[list[str]]:
    """What the paper leaves out, the value this run used, and why.

    The reasons are those of the built-in choices (``docs/parameters.md``); where this
    run's configuration differs from the built-in value, the row says so instead.
    """
    from cdpr_tmd.config import default_config

    p = summary["parameters"]
    ws = summary["workspace"]
    d = default_config()
    band = p["settling"]
    cable_default = p["cable"]["stiffness_law"]["name"].startswith("two-point (0.05 m, 30000)")
    rows = [
        ("air damping b_r", f"{p['robot']['air_damping']:g} N s/m",
         p["robot"]["air_damping"] == d["robot"]["air_damping"],
         "calibrated to the paper's 162.66 s (stated, not hidden): a lightly damped linear "
         "oscillator leaves a 2 % envelope band after 2 m_e ln(50) / b_r = 7.824 s / b_r "
         "(m_e = 1 kg), so b_r = 7.824 / 162.66 = 0.048 N s/m; the cable damping, "
         "quadratic in z, adds little (docs/parameters.md)", f"{d['robot']['air_damping']:g} N s/m"),
        ("TMD damping b_a", f"{p['tmd']['damping']:g} N s/m",
         p["tmd"]["damping"] == d["tmd"]["damping"],
         "of the order of Den Hartog's optimum, 0.272 N s/m for m_a = 0.057 kg at the "
         "linearised centre pose; fixed over the sweep, as in the paper",
         f"{d['tmd']['damping']:g} N s/m"),
        ("excitation", excitation_text(p["excitation"], p.get("base")),
         p["excitation"]["kind"] == "impulse" and "base" not in p
         and p["excitation"]["impulse"] == d["excitation"]["impulse"],
         "impulse of 1 N s: initial platform velocity 1 m/s, peak |z1| ~ 5 cm, so the "
         "geometric nonlinearity (Figs. 6-7) is exercised", "impulse 1 N s"),
        ("settling band", f"{100 * band['band']:g} % of the peak |z1|"
         if band["mode"] == "relative" else f"{band['band']:g} m",
         band["mode"] == d["settling"]["mode"] and band["band"] == d["settling"]["band"],
         "the common 2 % criterion; settling time = last re-entry into the band",
         "2 % of the peak"),
        ("cable laws", p["cable"]["stiffness_law"]["name"] + "; " + p["cable"]["damping_law"]["name"],
         cable_default,
         "the two-point laws of Section III; Table I's constants disagree with them (ERRATA), "
         "see the Table I sentence above", "the two-point laws"),
        ("workspace extent", f"x in {ws['extent']['x']} m, y in {ws['extent']['y']} m",
         ws["extent"]["x"] == [d["workspace"]["x_min"], d["workspace"]["x_max"]]
         and ws["extent"]["y"] == [d["workspace"]["y_min"], d["workspace"]["y_max"]],
         "not reported; stops short of 0.3915 m where the longest cable's stiffness law "
         "turns negative (and of 0.45 m where a cable length reaches zero)",
         f"x in [{d['workspace']['x_min']:g}, {d['workspace']['x_max']:g}] m"),
        ("solver", f"Dormand-Prince 5(4), rtol {p['solver']['rtol']:g}, atol "
         f"{p['solver']['atol']:g}",
         p["solver"]["rtol"] == d["solver"]["rtol"] and p["solver"]["atol"] == d["solver"]["atol"],
         "settling times within 1e-4 s of rtol 1e-11 at the paper's case (docs/numerics.md)",
         f"rtol {d['solver']['rtol']:g}, atol {d['solver']['atol']:g}"),
        ("in-plane balance", "equal pretension in every cable at every pose", True,
         "the paper's model; the in-plane statics of the pretension are not solved", ""),
    ]  # fmt: skip
    return [
        [name, value, why if is_default else f"set in this run's configuration "
         f"(built-in choice: {default}; see docs/parameters.md)"]
        for name, value, is_default, why, default in rows
    ]  # fmt: skip


ERRATA_HANDLING = [
    "Eq. (2) `b = c4 l + c4` is read as `b_cn = c3 l_on + c4`.",
    "Eqs. (8) and (10) `dz/dx` are read as the velocity `dz/dt`.",
    "Eq. (8) `l_n` becomes `l_on` through (9): damper force `b z^2 / (l_on^2 + z^2) dz/dt`.",
    "Eq. (14) 'spring force (10)' is the damper force (10).",
    "Eq. (18) is completed with `= 0`.",
    "Eq. (3) with (5)-(6): `sin(atan(z / l_on)) = z / L_n`; cable potential "
    "`k (L - l0)^2 / 2 + pt (L - l0)`.",
    "Table I vs the two-point laws: the two-point laws are the default; Table I's constants are "
    "the preset `table_I` (`--set cable.stiffness=table_I --set cable.damping=table_I`).",
    "The stated k_a range 1..15 N/m does not contain the reported optimum 22.6 N/m: the sweep "
    "runs the stated grid extended on the same 0.4 N/m step, and the table reports the optimum "
    "on the stated grid and on the extended grid separately.",
    "The mass grid (0.05 kg + 3 g steps) does not contain 0.057 kg: the paper's TMD "
    "(0.057 kg, 22.6 N/m) is also simulated directly.",
    "Fig. 10's caption says 'stiffness and damping'; the sweep is over mass and stiffness.",
    "'pt 50 N' is the pretension of each cable.",
]


def response_warnings(ds, cases: dict) -> dict[str, list[str]]:
    """:func:`~cdpr_tmd.model.validity.validity_warnings` for each labelled response of a
    ``responses`` dataset (peak |z1| and TMD stroke max |z2 - z1| from its samples)."""
    out = {}
    for label, case in cases.items():
        stroke = None
        if case.tmd.enabled:
            stroke = tmd_strokes(case, {z: ds[f"{z}_{label}"].values for z in ("z1", "z2")})
        out[label] = validity_warnings(case, float(ds[f"peak_{label}"].values), stroke)
    return out


RESPONSE_NAMES = {
    "no_tmd": "response without TMD",
    "tmd": "response with the TMD",
    "paper_tmd": "response with the paper's TMD",
}


def collect_warnings(summary: dict) -> list[str]:
    """Every model-domain warning of a ``reproduce`` summary, one line each: the
    centre responses', then the sweep's and the workspace's counts."""
    out = []
    responses = summary.get("figures", {}).get("warnings", {}) or {}
    for label, ws in responses.items():
        out += [f"{RESPONSE_NAMES.get(label, label)} at the centre: {w}" for w in ws]
    for part in ("sweep", "workspace"):
        out += list((summary.get(part) or {}).get("warnings", []) or [])
    return out


def _domain_block(summary: dict) -> tuple:
    warnings = collect_warnings(summary)
    counts = [
        f"{name}: {summary[part]['n_outside_domain']} of {summary[part]['n_simulations']}"
        for part, name in (("sweep", "sweep"), ("workspace", "workspace"))
        if isinstance(summary.get(part), dict) and "n_outside_domain" in summary[part]
    ]
    where = f" (simulations outside it: {'; '.join(counts)})" if counts else ""
    if not warnings:
        return (
            "p",
            "Every response of this run stays inside the model's domain (docs/model_domain.md):"
            f" peak |z1| at most {PEAK_FRACTION_OF_REST_LENGTH:g} x the shortest cable rest "
            f"length at its pose, and the centre responses' TMD stroke within half the "
            f"frame{where}.",
        )
    return ("ul", [f"Warning: {w}" for w in warnings])


def _why_different(summary: dict) -> str | None:
    """A paragraph relating both optima to the linearised platform and Den Hartog, from
    ``summary["linear_analysis"]`` (None without it)."""
    la = summary.get("linear_analysis")
    if not la:
        return None
    paper = la["paper_tmd"]
    text = (
        f"Why the optima differ: at the sweep pose the platform's linearised frequency is "
        f"{la['frequency_rad_s']:.2f} rad/s ({la['frequency_hz']:.2f} Hz; k_e = sum(pt/l0) = "
        f"{la['linear_stiffness']:.1f} N/m). "
        f"Den Hartog's tuning for m_a = {paper['mass']} kg is k_a = "
        f"{paper['den_hartog_stiffness']:.1f} N/m; the paper's {paper['stiffness']:g} N/m tunes "
        f"the TMD {paper['frequency_above_platform_percent']:.0f} % above the "
        "platform's frequency."
    )
    ours = la.get("optimum_tmd")
    if ours is not None:
        text += (
            f" Our optimum, {ours['mass']:.3g} kg and {ours['stiffness']:.3g} N/m, sits "
            f"{ours['stiffness_from_den_hartog_percent']:+.0f} % from Den Hartog's "
            f"{ours['den_hartog_stiffness']:.1f} N/m "
            "for that mass. The paper's optimum depends on its unreported b_a, impulse and "
            "settling band; with ours it is detuned."
        )
    return text


TUNING_NAMES = {
    "den_hartog": "Den Hartog (H-infinity, harmonic force)",
    "h2": "H2 (impulse / white-noise force)",
    "max_decay": "maximum slowest decay rate (coalescing eigenvalues)",
    "max_decay_refined": "maximum slowest decay rate, refined for the platform's damping",
    "time_domain_optimum": "time-domain optimum (shortest settling time)",
}


def tunings_rows(lt: dict) -> list[list[str]]:
    """The linear-tunings table from ``summary["linear_tunings"]``: each closed form and
    the time-domain optimum, with k_a, b_a, f, zeta_a, the linear slowest decay rate and
    the settling time in the simulated model."""
    rows = []
    for name, t in lt["time_domain"]["tunings"].items():
        ts = t["settling_time"]
        rows.append([
            TUNING_NAMES.get(name, name), fmt_num(t["stiffness"], 5), fmt_num(t["damping"], 4),
            fmt_num(t["frequency_ratio"], 4), fmt_num(t["damping_ratio"], 4),
            fmt_num(t["slowest_decay_rate"], 4), "not settled" if ts is None else fmt_num(ts, 4),
        ])  # fmt: skip
    return rows


def _tunings_blocks(lt: dict) -> list[tuple]:
    """The report's section on the classic linear tunings (``docs/linear.md``)."""
    w = lt["natural_frequency"]
    td = lt["time_domain"]
    b_e, m_e, k_e = lt["air_damping"], lt["platform_mass"], lt["linear_stiffness"]
    zeta_e = b_e / (2.0 * (k_e * m_e) ** 0.5)
    text = (
        f"At the sweep pose the linearised platform (eqs. 15-16) has k_e = {k_e:.2f} N/m, "
        f"natural frequency {w['rad_s']:.3f} rad/s ({w['hz']:.3f} Hz) and damping ratio "
        f"{zeta_e:.2e} (b_e = b_r). For the configured TMD mass m_a = {td['mass']:g} kg "
        f"(mu = {td['mass_ratio']:.4g}) the classic closed forms, exact for an undamped "
        f"primary, give the tunings below (f = w_a / w_e, zeta_a = b_a / (2 m_a w_a)), with "
        f"the maximum-decay tuning also refined for this b_e (its eigenvalues coalesce); "
        f"each is simulated in the {lt['model']} model, beside the time-domain optimum found "
        f"by a grid search over (k_a, b_a) ({lt['search_rounds']} rounds of "
        f"{lt['search_points']} x {lt['search_points']}, {lt['n_simulations']} simulations)."
    )
    out: list[tuple] = [
        ("h2", "Classic linear tunings vs the time-domain optimum"),
        ("p", text),
        ("table", ["Tuning", "k_a (N/m)", "b_a (N s/m)", "f", "zeta_a",
                   "slowest decay rate (1/s)", "settling time (s)"], tunings_rows(lt)),
    ]  # fmt: skip
    best, gain = lt.get("best_closed_form"), lt.get("optimum_gain_percent")
    if best is not None and gain is not None:
        edge = " (on the edge of its search box)" if td.get("optimum_at_edge") else ""
        out.append((
            "p",
            f"The time-domain optimum{edge} settles {gain:.1f} % sooner than the best closed "
            f"form ({TUNING_NAMES.get(best, best)}). The linear criteria do not minimise the "
            "settling time of the nonlinear free response; `cdpr-tmd linear --out DIR` runs "
            "the comparison over mass ratios (docs/linear.md).",
        ))  # fmt: skip
    return out


COMPARED_NAMES = {
    "optimum": "optimum (differential evolution + polish)",
    "paper_tmd": "the paper's TMD (0.057 kg, 22.6 N/m, configured b_a)",
    "sweep_optimum": "sweep optimum (extended grid, configured b_a)",
    "den_hartog": "Den Hartog at the optimum's mass",
    "h2": "H2 at the optimum's mass",
    "max_decay": "maximum decay at the optimum's mass",
}
DESIGN_NAMES = {
    "pose_optimal": "optimal at the configured pose",
    "workspace_robust": "workspace-robust (objective worst)",
}


def fmt_opt(v, nd: int = 4) -> str:
    return "not settled" if v is None else fmt_num(v, nd)


def optimize_comparison_rows(opt: dict) -> list[list[str]]:
    """The comparison table of an optimize summary: each design's m_a, k_a, b_a, mass
    ratio, settling and certified time at the configured pose, objective, stroke."""
    return [
        [COMPARED_NAMES.get(n, n), fmt_num(c["mass"], 4), fmt_num(c["stiffness"], 5),
         fmt_num(c["damping"], 4), fmt_num(c["mass_ratio"], 4), fmt_opt(c["settling_time"]),
         fmt_opt(c["certified_time"]), fmt_opt(c["objective"]), fmt_num(c["stroke"], 3)]
        for n, c in opt["comparison"].items()
    ]  # fmt: skip


#: How the optimize report names each ``optimize.metric``.
METRIC_WORDS = {
    "settling": "settling time",
    "certified": "certified time",
    "residual_settling": "settling time after the load ends",
    "rms": "rms of z1 under the load (m)",
    "peak_frf": "peak of the nonlinear FRF's amplitude of z1 (m)",
}


def _optimize_head(opt: dict) -> list[tuple]:
    t = opt["tmd"]
    unit = "m" if opt["metric"] in ("rms", "peak_frf") else "s"
    head = ["Design", "m_a (kg)", "k_a (N/m)", "b_a (N s/m)", "mass ratio",
            "settling time (s)", "certified time (s)", f"objective '{opt['objective']}' ({unit})",
            "stroke (m)"]  # fmt: skip
    what = METRIC_WORDS.get(opt["metric"], f"{opt['metric']} time")
    text = (
        f"Differential evolution over (m_a, k_a, b_a) in log scale, each population one batch "
        f"of the compiled engine, then a grid polish (docs/optimize.md); objective "
        f"'{opt['objective']}' of the {what} over {opt['n_objective_poses']} "
        f"pose(s), mass ratio <= {opt['max_mass_ratio']:g}, stroke <= {opt['max_stroke']:g} m, "
        + (f"excitation: {opt['excitation']}, " if opt.get("excitation") else "")
        + f"seed {opt['seed']}"
        + (
            f", {opt['tmd_count']} TMDs per design (their total mass capped; values joined "
            "by + are each TMD's)"
            if opt.get("tmd_count", 1) > 1
            else ""
        )
        + f"; {opt['n_evaluations']} TMDs evaluated, {opt['n_simulations']} "
        f"simulations. Optimum: m_a = {t['mass']!r} kg, k_a = {t['stiffness']!r} N/m, "
        f"b_a = {t['damping']!r} N s/m (exact values, for `cdpr-tmd simulate --set`): "
        f"settling time {fmt_opt(opt['settling_time'])} s at the configured pose, stroke "
        f"{fmt_num(opt['stroke'], 3)} m"
        + ("" if opt["stroke_ok"] else " (ABOVE the limit: no checked candidate met it)")
        + "."
    )
    return [("p", text), ("table", head, optimize_comparison_rows(opt))]


def robust_rows(rob: dict) -> list[list[str]]:
    """Per robust design: its TMD and its settling time over the workspace grid."""
    rows = []
    for n, d in rob["designs"].items():
        t = d["tmd"]
        rows.append([
            DESIGN_NAMES.get(n, n),
            f"{fmt_num(t['mass'])}, {fmt_num(t['stiffness'])}, {fmt_num(t['damping'], 3)}",
            fmt_opt(d["at_pose"]), fmt_opt(d["at_corner"]),
            "not settled somewhere" if d["workspace_worst"] is None else
            f"{d['workspace_worst']:.4g} at ({d['workspace_worst_at'][0]:g}, "
            f"{d['workspace_worst_at'][1]:g})",
            fmt_opt(d["workspace_mean"]),
        ])  # fmt: skip
    return rows


def detuning_rows(rob: dict) -> list[list[str]]:
    """Per robust design and detuning level: the worst settling time at the configured
    pose and over the optimize pose grid, and the increase over the tuned design."""
    rows = []
    for n, d in rob["designs"].items():
        for r in d["detuning"]:
            lvl = "as designed" if r["error_percent"] == 0 else f"+/- {r['error_percent']:g} %"
            rows.append([
                DESIGN_NAMES.get(n, n), lvl,
                fmt_opt(r["pose_time_worst"]), fmt_num(r["pose_time_increase_percent"], 3),
                fmt_opt(r["grid_worst"]), fmt_num(r["grid_worst_increase_percent"], 3),
            ])  # fmt: skip
    return rows


def _robust_blocks(rob: dict) -> list[tuple]:
    nx, ny = rob["workspace_grid"]
    return [
        ("h2", "Workspace-robust design vs the design optimal at the configured pose"),
        ("p", f"Both designs over the whole [workspace] grid ({nx} x {ny} poses); the corner "
              f"is ({rob['corner'][0]:g}, {rob['corner'][1]:g}) m."),
        ("table", ["Design", "m_a (kg), k_a (N/m), b_a (N s/m)", "at the pose (s)",
                   "at the corner (s)", "worst (s), where", "mean (s)"], robust_rows(rob)),
        ("h2", "Detuning: a built TMD's mass and stiffness are never exact"),
        ("p", "Each design with its mass and stiffness off by every combination of -10, -5, "
              "0, +5 and +10 % (the damping as designed); each row is the worst over the "
              "combinations within the level, at the configured pose and over the optimize "
              "pose grid (the robust design's objective)."),
        ("table", ["Design", "mass and stiffness error", "worst at the pose (s)",
                   "increase (%)", "worst over the pose grid (s)", "increase (%)"],
         detuning_rows(rob)),
    ]  # fmt: skip


def pareto_rows(front: list[dict]) -> list[list[str]]:
    """The Pareto front: one row per point, by mass ratio."""
    return [[fmt_num(p["mass_ratio"], 4), fmt_num(p["stiffness"], 4), fmt_num(p["damping"], 4),
             fmt_opt(p["objective"]), fmt_num(p["stroke"], 3)] for p in front]  # fmt: skip


def optimize_blocks(opt: dict, figures: list[str] | None = None) -> list[tuple]:
    """The blocks of ``optimize.md`` from an optimize summary."""
    b: list[tuple] = [("h1", "cdpr-tmd optimize: the TMD of least settling time")]
    b += _optimize_head(opt)
    if opt.get("uncertainty"):
        u = opt["uncertainty"]
        b += [
            ("h2", "Nominal and robust optimum under the same uncertainty"),
            ("p", f"Both designs on the same {u['samples']} [uncertainty] samples (common "
             f"random numbers; docs/uncertainty.md); objective '{opt['objective']}'."),
            ("table", ["Design", "m_a (kg)", "k_a (N/m)", "b_a (N s/m)", "objective",
                       "mean (s)", "p90 (s)", f"P(T <= {u['settling_spec']:g} s)"],
             [[name, fmt_num(d["mass"], 4), fmt_num(d["stiffness"], 4),
               fmt_num(d["damping"], 4), fmt_num(d["objective"]), fmt_num(d["mean"]),
               fmt_num(d["p90"]), fmt_num(d["p_spec"])] for name, d in u["designs"].items()]),
        ]  # fmt: skip
    if opt.get("robust"):
        b += _robust_blocks(opt["robust"])
    if opt.get("pareto") is not None:
        b += [
            ("h2", "Pareto front: objective against mass ratio (NSGA-II)"),
            ("table", ["mass ratio", "k_a (N/m)", "b_a (N s/m)",
                       f"objective '{opt['objective']}' (s)", "stroke (m)"],
             pareto_rows(opt["pareto"])),
        ]  # fmt: skip
    b.append(("h2", "Figures"))
    return b + figure_blocks(figures)


def write_optimize_report(summary: dict, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``optimize.md`` and ``optimize.html`` into ``out_dir`` from an optimize
    summary (:func:`cdpr_tmd.workflows.optimize.optimize_study`); return their paths."""
    out_dir = Path(out_dir)
    blocks = optimize_blocks(summary, summary.get("figures"))
    md = atomic_write_text(confined(out_dir, "optimize.md"), _md(blocks))
    ht = atomic_write_text(confined(out_dir, "optimize.html"), _html(blocks))
    return md, ht


def _reproduce_optimize_blocks(opt: dict) -> list[tuple]:
    """The reproduce report's short section: the optimum at the configured pose and the
    comparison; the robust design and detuning are in ``cdpr-tmd optimize --out``."""
    out = [("h2", "Global optimisation of (m_a, k_a, b_a)")]
    out += _optimize_head(opt)
    best = opt["comparison"].get("sweep_optimum")
    if best is not None and best["settling_time"] and opt["settling_time"]:
        out.append(("p", f"With b_a free the optimum settles "
                         f"{100 * (1 - opt['settling_time'] / best['settling_time']):.1f} % sooner "
                         "than the sweep's grid optimum. The workspace-robust design and the "
                         "detuning table: `cdpr-tmd optimize --out DIR` (optimize.md, "
                         "docs/optimize.md)."))  # fmt: skip
    return out


#: Seconds of numba compilation from which the report's (and the CLI's) timing names it.
COMPILE_NOTED_S = 0.05


def timing_sentence(summary: dict) -> str:
    """The report's wall time of the whole study, saying how much of it numba spent
    compiling kernels that were not in its cache (``summary["compile_s"]``, s)."""
    text = f"Whole study: {summary['elapsed_s']:.1f} s on this machine"
    c = summary.get("compile_s")
    if c is None:
        return text + "."
    if c >= COMPILE_NOTED_S:
        return (text + f", including {c:.1f} s of compiling the numba kernels (their first "
                "use on this machine; a run with them cached skips that).")  # fmt: skip
    return text + " (the numba kernels loaded from their cache: no compilation)."


def other_configuration_blocks(summary: dict) -> list[tuple]:
    """The results files of another configuration found in the output folder
    (``summary["other_configuration"]``, from
    :func:`~cdpr_tmd.workflows.paper.other_configuration_files`), with the files made
    from them: none of them is part of this report, and none was removed."""
    others = summary.get("other_configuration") or []
    if not others:
        return []
    items = [
        f"`{o['file']}` ({o['study']} study, configuration {o['config_hash']})"
        + (": also " + ", ".join(f"`{c}`" for c in o["companions"]) if o["companions"] else "")
        for o in others
    ]
    return [
        ("h2", "Files of another configuration in this folder"),
        ("p", "These files were made from another configuration than this run's "
              f"(configuration {summary.get('config_hash', 'n/a')}: the hash of the "
              "config_toml that each results file carries): nothing in this report comes "
              "from them, and they were left in place (a new output folder holds one "
              "configuration only)."),
        ("ul", items),
    ]  # fmt: skip


def _blocks(summary: dict, out_dir: Path) -> list[tuple]:
    sw = summary["sweep"]
    ws = summary["workspace"]
    b: list[tuple] = [
        (
            "h1",
            "cdpr-tmd: reproduction of 'On the Use of Tuned Mass Dampers for Reducing the "
            "Nonlinear Vibrations of Planar Parallel Cable Robots'",
        ),  # fmt: skip
        (
            "p",
            "Every number below was computed by this run, from the parameters stated in "
            "the paper and the documented choices for what it leaves out. The paper's "
            "numbers depend on four unreported parameters (b_r, b_a, the impulse, the "
            "settling band), so agreement is not expected beyond what those choices fix; "
            "the differences are reported, not tuned away.",
        ),  # fmt: skip
        ("h2", "Paper vs. this run"),
        (
            "table",
            [
                "Quantity",
                "Paper",
                "Calibrated preset",
                "Ours (documented defaults)",
                "Ours - paper",
            ],
            comparison_rows(summary),
        ),
        (
            "p",
            f"Sweep at the centre with b_a = {sw['tmd_damping']:g} N s/m: "
            f"{sw['n_simulations']} simulations; workspace: {ws['n_simulations']} "
            f"simulations. {timing_sentence(summary)}",
        ),
    ]
    caveat = preset_caveat(summary)
    if caveat is not None:
        b.insert(4, ("p", caveat))  # below the table
    b[2:2] = other_configuration_blocks(summary)  # before "Paper vs. this run"
    why = _why_different(summary)
    if why is not None:
        b.append(("p", why))
    if "table_I" in summary:
        t = summary["table_I"]
        b.append(("p", "With Table I's constant cable laws instead (12840 N/m, 0.7148 N s/m): "
                       f"settling time without TMD {fmt_num(t['no_tmd'])} s, with our optimum TMD "
                       f"{fmt_num(t['tmd'])} s."))  # fmt: skip
    if summary.get("linear_tunings"):
        b += _tunings_blocks(summary["linear_tunings"])
    b += summary.get("amplitude_blocks", [])  # the amplitude study's section
    b.append(calibration_pointer())
    if summary.get("calibrated_preset"):
        b += preset_blocks(summary["calibrated_preset"])
    if summary.get("optimize"):
        b += _reproduce_optimize_blocks(summary["optimize"])
    b += [
        ("h2", "Model domain"),
        _domain_block(summary),
        ("h2", "Parameters the paper does not report"),
        ("table", ["Parameter", "Value used", "Why"], choices_rows(summary)),
        ("h2", "How the paper's inconsistencies were handled (ERRATA.md)"),
        ("ul", ERRATA_HANDLING),
        ("h2", "Figures"),
        *figure_blocks(summary.get("figure_files")),
    ]
    b += summary.get("beyond_blocks", [])
    return b


def markdown(blocks) -> str:
    """Markdown of report blocks (``("h1", text)``, ``("p", text)``, ``("table", head,
    rows)``, ``("ul", items)``, ``("img", path)``, ...)."""
    return _md(blocks)


def _md(blocks) -> str:
    out = []
    for blk in blocks:
        kind = blk[0]
        if kind == "h1":
            out.append(f"# {blk[1]}\n")
        elif kind == "h2":
            out.append(f"## {blk[1]}\n")
        elif kind == "h3":
            out.append(f"### {blk[1]}\n")
        elif kind == "p":
            out.append(blk[1] + "\n")
        elif kind == "ul":
            out.append("\n".join(f"- {x}" for x in blk[1]) + "\n")
        elif kind == "table":
            head, rows = blk[1], blk[2]
            lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            lines += [
                "| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows
            ]
            out.append("\n".join(lines) + "\n")
        elif kind == "img":
            out.append(f"![{blk[2]}]({blk[1].name})\n")
    return "\n".join(out)


def _html(blocks) -> str:
    e = html.escape
    body = []
    for blk in blocks:
        kind = blk[0]
        if kind in ("h1", "h2", "h3"):
            body.append(f"<{kind}>{e(blk[1])}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{e(blk[1])}</p>")
        elif kind == "ul":
            body.append("<ul>" + "".join(f"<li>{e(x)}</li>" for x in blk[1]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{e(h)}</th>" for h in blk[1])
            rows = "".join(
                "<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in r) + "</tr>" for r in blk[2]
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            data = base64.b64encode(blk[1].read_bytes()).decode("ascii")
            body.append(
                f'<figure><img alt="{e(blk[2])}" src="data:image/png;base64,{data}">'
                f"<figcaption>{e(blk[2])}</figcaption></figure>"
            )
    style = (
        "body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
        "table{border-collapse:collapse}td,th{border:1px solid #aaa;padding:.3em .6em}"
        "img{max-width:100%}figure{margin:1em 0}"
    )
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>cdpr-tmd report</title>"
        f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n"
    )


def write_report(summary: dict, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``out_dir``; return their paths."""
    out_dir = Path(out_dir)
    blocks = _blocks(summary, out_dir)
    md = atomic_write_text(confined(out_dir, "report.md"), _md(blocks))
    ht = atomic_write_text(confined(out_dir, "report.html"), _html(blocks))
    return md, ht


# -- calibration and amplitude (formatting only: the numbers come from workflows) --------
TARGET_NAMES = {
    "settling_time_no_tmd": "Settling time without TMD, centre (s)",
    "settling_time_tmd": "Settling time with the paper's TMD 0.057 kg, 22.6 N/m (s)",
    "best_neighbour_ratio": "Best neighbour (+-3 g, +-0.4 N/m) / paper's TMD settling time "
    "(paper: >= 1, its TMD is the best)",
    "reduction": "Reduction (%), follows from the two times (not fitted)",
}


def fmt_exp(v) -> str:
    return "n/a" if v is None else f"{v:+.2e}"


def calibration_markdown(s: dict) -> str:
    """``calibration.md`` from the summary of
    :func:`cdpr_tmd.workflows.calibration.calibrate_study` (formats only)."""
    tol = s["tolerance"]
    lines = [
        "# Calibration of the unreported parameters to the paper's numbers",
        "",
        f"Method: {s['method']} (docs/calibration.md); {s['n_simulations']} simulations, "
        f"seed {s['seed']}. Best variant: **{s['variant']}** (cable laws / band mode).",
        "",
        "## Fitted parameters (replay with `--set KEY=VALUE`, or `reproduce calibrated.toml`)",
        "",
        "| Key | Value |",
        "|---|---|",
    ]
    lines += [f"| `{k}` | {v:.6g} |" if isinstance(v, float) else f"| `{k}` | {str(v).lower() if isinstance(v, bool) else v} |"
              for k, v in s["parameters"].items()]  # fmt: skip
    lines += ["", "## Residuals", "", "| Target | Paper | Model | Relative error |",
              "|---|---|---|---|"]  # fmt: skip
    for t in s["targets"]:
        lines.append(f"| {TARGET_NAMES.get(t['name'], t['name'])} | {t['paper']:g} | "
                     f"{t['model']:.6g} | {fmt_exp(t['relative_error'])} |")  # fmt: skip
    verdict = (
        f"Every fitted target is met within {100 * tol:g} %."
        if s["meets_every_target"]
        else f"No evaluated parameter set meets every target within {100 * tol:g} %."
    )
    lines += ["", verdict, "", "## Every variant", "",
              "| Variant | b_r (N s/m) | b_a (N s/m) | J (N s) | band | objective | errors "
              "(T0, T1, neighbour) | points within tolerance |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for v in s["variants"]:
        p, r = v["parameters"], v["relative_error"]
        lines.append(
            f"| {v['variant']} | {p['air_damping']:.4g} | {p['tmd_damping']:.4g} | "
            f"{p['impulse']:.4g} | {p['band']:.4g} | {v['objective']:.2e} | "
            f"{fmt_exp(r['settling_time_no_tmd'])}, {fmt_exp(r['settling_time_tmd'])}, "
            f"{fmt_exp(r['best_neighbour_ratio'])} | {v['n_near']} |"
        )
    lines += ["", "Ranges of the points within tolerance, per variant (how unique the fit "
              "is inside the variant's basin):", ""]  # fmt: skip
    for v in s["variants"]:
        if v["n_near"]:
            rng = ", ".join(f"{k} [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in v["near_range"].items())
            lines.append(f"- {v['variant']}: {rng}")
        else:
            lines.append(f"- {v['variant']}: none")
    if s["profile"]:
        lines += ["", f"## Profile over the impulse J ({s['variant']})", "",
                  "| J (N s) | b_r | b_a | band | objective | errors (T0, T1, neighbour) | "
                  "within tolerance |", "|---|---|---|---|---|---|---|"]  # fmt: skip
        for row in s["profile"]:
            p, r = row["parameters"], row["relative_error"]
            lines.append(
                f"| {row['impulse']:.4g} | {p['air_damping']:.4g} | {p['tmd_damping']:.4g} | "
                f"{p['band']:.4g} | {row['objective']:.2e} | {fmt_exp(r['settling_time_no_tmd'])}, "
                f"{fmt_exp(r['settling_time_tmd'])}, {fmt_exp(r['best_neighbour_ratio'])} | "
                f"{'yes' if row['near_fit'] else 'no'} |"
            )
    lines += ["", "## Which targets can be met together", "",
              "Smallest largest |relative error| over every evaluated point of the best "
              "variant, for each subset of the fitted targets:", "",
              "| Targets | best worst-case relative error |", "|---|---|"]  # fmt: skip
    for a in s["joint_attainability"]:
        lines.append(f"| {', '.join(a['targets'])} | {fmt_exp(a['best_worst_relative_error'])} |")
    lines += ["", "## Figures", ""]
    for f in s.get("figures", []):
        if f.endswith(".png"):
            name = Path(f).name
            lines.append(f"![{Path(f).stem}]({name})")
    return "\n".join(lines) + "\n"


def calibration_pointer() -> tuple:
    """The report's pointer to the calibration, which ``reproduce`` does not run."""
    return (
        "p",
        "Calibration: `cdpr-tmd calibrate --out DIR` fits b_r, b_a, the impulse and the "
        "band (and chooses the cable laws and band mode) to the paper's 162.66 s, 5.699 s "
        "and the optimality of its TMD on its grid steps, and writes DIR/calibration.md "
        "with the fitted values, residuals and a profile over the impulse; it takes a few "
        "minutes, so reproduce does not run it. The shipped preset "
        "src/cdpr_tmd/data/calibrated.toml is its result (`cdpr-tmd reproduce "
        "src/cdpr_tmd/data/calibrated.toml`); docs/calibration.md reports the measured "
        "residuals.",
    )


def preset_blocks(preset: dict) -> list[tuple]:
    """The calibrated preset's residual on each of the paper's numbers, re-simulated by
    this run (``summary["calibrated_preset"]``)."""
    p = preset["parameters"]
    rows = [
        [TARGET_NAMES.get(t["name"], t["name"]), fmt_num(t["paper"], 6), fmt_num(t["model"], 6),
         fmt_exp(t["relative_error"])]
        for t in preset["targets"]
    ]  # fmt: skip
    return [
        (
            "p",
            f"The shipped calibrated preset (b_r {p['air_damping']:.5g} N s/m, b_a "
            f"{p['tmd_damping']:.5g} N s/m, J {p['impulse']:.5g} N s, {p['band_mode']} band "
            f"{p['band']:.5g}, {p['cable_law']} cables), re-simulated by this run:",
        ),  # fmt: skip
        ("table", ["Target", "Paper", "Model", "Relative error"], rows),
    ]
