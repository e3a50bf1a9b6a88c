"""Study grids built from ``[sweep]``, ``[workspace]``, ``[linear]``, ``[optimize]`` and
``[electromagnetic]``
configuration keys, and the ``[limits]`` check on their size."""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from cdpr_tmd.config.keys import DEFAULT_MAX_SIMULATIONS, KEYS
from cdpr_tmd.errors import ConfigError, ConfigTypeError
from cdpr_tmd.model.params import PARAMETERS, interval_text

#: Most points one grid axis may have.
MAX_AXIS_POINTS = 100_000


#: Bytes one simulation of a study holds in memory at once (an estimate, a lower
#: bound): the runner's table of its 13 float64 outputs (104 B), the results variables
#: copied out of it (about 28 B), and headroom for checksumming and writing them.
BYTES_PER_SIMULATION = 256


def memory_bytes() -> int | None:
    """This machine's physical memory, bytes (None if the system does not say)."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(keys: str, what: str, n: int) -> None:
    """Refuse a study of ``n`` simulations whose results would not fit in this
    machine's physical memory (``n x`` :data:`BYTES_PER_SIMULATION` bytes), before any
    of it is allocated, instead of a ``MemoryError`` midway.

    Raises
    ------
    ConfigError
        Naming ``keys`` (the grid keys that set ``n``), ``what`` (the study's count, as
        ``"the sweep grid (99999 masses x 99999 stiffnesses)"``), the bytes needed
        and the memory there is.
    """
    mem = memory_bytes()
    need = n * BYTES_PER_SIMULATION
    if mem is not None and need > mem:
        raise ConfigError(
            keys,
            f"{what}: {n} simulations, whose results need about {need / 1e9:.3g} GB of "
            f"memory ({BYTES_PER_SIMULATION} bytes each), more than this machine's "
            f"{mem / 1e9:.3g} GB: use a coarser grid",
        )


def grid_values(name: str, values: object, what: str) -> np.ndarray:
    """A study grid given as an array (the Python API's ``run_sweep(case, masses,
    stiffnesses)``, ...), checked: a float array of shape (n,), n >= 1, every value
    finite.  Else a ConfigError naming the argument ``name``; ``what`` says what the
    values are, with their unit (e.g. ``"TMD masses, kg"``)."""
    allowed = f"a non-empty 1-D array of finite {what}"
    try:
        v = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ConfigTypeError(name, f"must be {allowed}, got {values!r:.80}") from None
    if v.ndim != 1:
        raise ConfigError(name, f"must be {allowed}, got an array of shape {v.shape}")
    if v.size == 0:
        raise ConfigError(name, f"must be {allowed}, got an empty grid")
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise ConfigError(name, f"must be {allowed}; {name}[{bad[0]}] is {v[bad[0]]}")
    return v


def axis_size(name: str, lo: float, hi: float, step: float) -> int:
    """Number of values of :func:`axis` (checked, without building the axis).

    ``name`` is the configuration prefix, e.g. ``"sweep.mass"``; the bounds and the step
    are checked against the declarations of ``name_min``, ``name_max``, ``name_step``
    (except ``hi``, which may come from ``sweep.extended_stiffness_max``).
    """
    lo = KEYS[f"{name}_min"].check(lo)
    hi = KEYS[f"{name}_max"].check(hi)
    step = KEYS[f"{name}_step"].check(step)
    if hi < lo:
        raise ConfigError(f"{name}_max", f"must be >= {name}_min ({lo:g}), got {hi:g}")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if n > MAX_AXIS_POINTS:
        raise ConfigError(
            f"{name}_step", f"gives {n} grid points; at most {MAX_AXIS_POINTS} allowed"
        )
    return n


def axis(name: str, lo: float, hi: float, step: float, unit: str = "") -> np.ndarray:
    """Values ``lo, lo + step, ...`` up to ``hi`` (included when on the grid).

    ``name`` is the configuration prefix, e.g. ``"sweep.mass"`` (keys ``_min``,
    ``_max``, ``_step``, whose declared ranges and units apply; ``unit`` is kept for
    compatibility and ignored).  Values are rounded to 12 decimals so that, e.g.,
    22.6 N/m is exactly representable as the same float on every grid that holds it.
    """
    n = axis_size(name, lo, hi, step)
    return np.round(float(lo) + float(step) * np.arange(n), 12)


def _stiffness_max(s: dict, extended: bool) -> float:
    k_max = s["stiffness_max"]
    if extended:
        k_max = max(k_max, s.get("extended_stiffness_max", k_max))
    return k_max


def sweep_axes(cfg: dict, *, extended: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """TMD masses (kg) and stiffnesses (N/m) of the sweep.

    With ``extended=True`` the stiffness axis runs to
    ``max(stiffness_max, extended_stiffness_max)`` on the same step (reproduce's
    second grid, which contains the paper's reported k_a = 22.6 N/m).
    """
    s = cfg["sweep"]
    masses = axis("sweep.mass", s["mass_min"], s["mass_max"], s["mass_step"])
    k_max = _stiffness_max(s, extended)
    stiff = axis("sweep.stiffness", s["stiffness_min"], k_max, s["stiffness_step"])
    return masses, stiff


def workspace_axes(cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """Pose grid x (m, shape (nx,)) and y (m, shape (ny,)), end points included."""
    w = cfg["workspace"]
    out = []
    for a in ("x", "y"):
        lo = KEYS[f"workspace.{a}_min"].check(w[f"{a}_min"])
        hi = KEYS[f"workspace.{a}_max"].check(w[f"{a}_max"])
        n = KEYS[f"workspace.n{a}"].check(w[f"n{a}"])
        if hi < lo:
            raise ConfigError(f"workspace.{a}_max", f"must be >= workspace.{a}_min ({lo:g})")
        if n == 1 and hi != lo:
            raise ConfigError(f"workspace.n{a}", "must be >= 2 when the extent is not a point")
        out.append(np.round(np.linspace(lo, hi, n), 12))
    return out[0], out[1]


def study_pose_axes(cfg: dict, section: str) -> tuple[np.ndarray, np.ndarray]:
    """A study's own pose grid: ``<section>.nx`` x ``<section>.ny`` poses over the
    ``[workspace]`` extent, ends included, as x (m, shape (nx,)) and y (m, shape (ny,));
    a count of 1 over an extent that is not a point is refused naming its key."""
    w, own = cfg["workspace"], cfg[section]
    counts = {}
    for a in ("x", "y"):
        n = KEYS[f"{section}.n{a}"].check(own[f"n{a}"])
        if n == 1 and w[f"{a}_max"] != w[f"{a}_min"]:
            raise ConfigError(f"{section}.n{a}", "must be >= 2 when the extent is not a point")
        counts[f"n{a}"] = n
    return workspace_axes({"workspace": {**w, **counts}})


def linear_mass_ratios(cfg: dict) -> np.ndarray:
    """The mass ratios m_a / m_e of the linear study (dimensionless, shape
    (linear.n_mass_ratios,)), evenly spaced, end points included."""
    s = cfg["linear"]
    lo = KEYS["linear.mass_ratio_min"].check(s["mass_ratio_min"])
    hi = KEYS["linear.mass_ratio_max"].check(s["mass_ratio_max"])
    n = KEYS["linear.n_mass_ratios"].check(s["n_mass_ratios"])
    if hi < lo:
        raise ConfigError("linear.mass_ratio_max", f"must be >= linear.mass_ratio_min ({lo:g})")
    if n == 1 and hi != lo:
        raise ConfigError(
            "linear.n_mass_ratios", "must be >= 2 when mass_ratio_min < mass_ratio_max"
        )
    return np.round(np.linspace(lo, hi, n), 12)


def linear_search(cfg: dict) -> tuple[int, int]:
    """``(linear.search_points, linear.search_rounds)``, checked."""
    s = cfg["linear"]
    return (
        KEYS["linear.search_points"].check(s["search_points"]),
        KEYS["linear.search_rounds"].check(s["search_rounds"]),
    )


#: Tunings the linear study simulates at each mass ratio before its search: the three
#: closed forms and the refined maximum-decay tuning (``studies.linear.FORMULAS``).
N_FORMULAS = 4


def linear_study_size(cfg: dict) -> int:
    """Simulations of the linear study: 1 (no TMD) + mass ratios x (the closed forms and
    the refined maximum-decay tuning + search_rounds x search_points^2)."""
    points, rounds = linear_search(cfg)
    return 1 + linear_mass_ratios(cfg).size * (N_FORMULAS + rounds * points * points)


def pretension_values(cfg: dict) -> np.ndarray:
    """The cable pretensions of the pretension study (N, shape (pretension.n,)), evenly
    spaced, end points included."""
    s = cfg["pretension"]
    lo = KEYS["pretension.min"].check(s["min"])
    hi = KEYS["pretension.max"].check(s["max"])
    n = KEYS["pretension.n"].check(s["n"])
    if hi < lo:
        raise ConfigError("pretension.max", f"must be >= pretension.min ({lo:g})")
    if n == 1 and hi != lo:
        raise ConfigError("pretension.n", "must be >= 2 when pretension.min < pretension.max")
    return np.round(np.linspace(lo, hi, n), 9)


def pretension_search(cfg: dict) -> tuple[int, int]:
    """``(pretension.search_points, pretension.search_rounds)``, checked."""
    s = cfg["pretension"]
    return (
        KEYS["pretension.search_points"].check(s["search_points"]),
        KEYS["pretension.search_rounds"].check(s["search_rounds"]),
    )


def pretension_study_size(cfg: dict) -> int:
    """Simulations of the pretension study: n x (no TMD, the configured TMD, the best
    re-optimised one + search_rounds x search_points^2)."""
    points, rounds = pretension_search(cfg)
    return pretension_values(cfg).size * (3 + rounds * points * points)


#: Refinement boxes of the calibration (``cdpr_tmd.studies.calibration.REFINE_SPANS``).
N_REFINE_BOXES = 5
#: Simulations per calibration point (no TMD, the paper's TMD and its 8 neighbours).
CALIBRATION_SIMS_PER_POINT = 10


def _ordered(cfg: dict, section: str, name: str) -> tuple[float, float]:
    lo = KEYS[f"{section}.{name}_min"].check(cfg[section][f"{name}_min"])
    hi = KEYS[f"{section}.{name}_max"].check(cfg[section][f"{name}_max"])
    if hi < lo:
        raise ConfigError(f"{section}.{name}_max", f"must be >= {section}.{name}_min ({lo:g})")
    return lo, hi


def calibrate_settings(cfg: dict) -> dict:
    """The ``[calibrate]`` section, checked: the search box (``air_damping``,
    ``tmd_damping``, ``impulse``, ``band``, ``absolute_band``: (lo, hi) pairs, SI), the
    discrete choices (``cable_laws``, ``band_modes``: tuples of names), ``seed``,
    ``tolerance`` and the budget's integers."""
    c = cfg["calibrate"]
    out: dict = {
        n: _ordered(cfg, "calibrate", n)
        for n in ("air_damping", "tmd_damping", "impulse", "band", "absolute_band")
    }
    laws = KEYS["calibrate.cable_laws"]
    modes = KEYS["calibrate.band_modes"]
    out["cable_laws"] = (
        ("paper_two_point", "table_I") if c["cable_laws"] == "both" else (c["cable_laws"],)
    )
    out["band_modes"] = (
        ("relative", "absolute") if c["band_modes"] == "both" else (c["band_modes"],)
    )
    for key, v in ((laws, c["cable_laws"]), (modes, c["band_modes"])):
        if v not in key.options():
            raise ConfigError(key.path, f"must be {key.allowed()}, got {v!r}")
    for n in ("seed", "global_samples", "population", "generations", "refine_samples",
              "profile_points", "profile_samples", "profile_generations"):  # fmt: skip
        out[n] = KEYS[f"calibrate.{n}"].check(c[n])
    out["tolerance"] = KEYS["calibrate.tolerance"].check(c["tolerance"])
    return out


def calibrate_study_size(cfg: dict) -> int:
    """Most simulations of ``cdpr-tmd calibrate``: 10 per point, and per variant
    ``global_samples + population x (generations + 1) + 5 x refine_samples`` points, plus
    the profile's ``profile_points x (profile_samples + min(population, profile_samples)
    x profile_generations + 5 x refine_samples)``."""
    s = calibrate_settings(cfg)
    n_var = len(s["cable_laws"]) * len(s["band_modes"])
    per_variant = (
        s["global_samples"] + s["population"] * (s["generations"] + 1)
        + N_REFINE_BOXES * s["refine_samples"]
    )  # fmt: skip
    profile = s["profile_points"] * (
        s["profile_samples"]
        + min(s["population"], s["profile_samples"]) * s["profile_generations"]
        + N_REFINE_BOXES * s["refine_samples"]
    )
    return CALIBRATION_SIMS_PER_POINT * (n_var * per_variant + profile)


def amplitude_axes(cfg: dict) -> dict:
    """The ``[amplitude]`` grids, checked: ``impulses`` (N s), ``backbone_impulses``
    (N s), ``stiffness`` (N/m), ``damping`` (N s/m, log-spaced, without the configured
    one), ``periods``."""
    a = cfg["amplitude"]
    j_lo, j_hi = _ordered(cfg, "amplitude", "impulse")
    n_j = KEYS["amplitude.n_impulses"].check(a["n_impulses"])
    if n_j == 1 and j_hi != j_lo:
        raise ConfigError("amplitude.n_impulses", "must be >= 2 when impulse_min < impulse_max")
    b_lo = KEYS["amplitude.backbone_impulse_min"].check(a["backbone_impulse_min"])
    if b_lo > j_hi:
        raise ConfigError(
            "amplitude.backbone_impulse_min", f"must be <= amplitude.impulse_max ({j_hi:g})"
        )
    n_bb = KEYS["amplitude.backbone_points"].check(a["backbone_points"])
    k_lo, k_hi = _ordered(cfg, "amplitude", "stiffness")
    k_step = KEYS["amplitude.stiffness_step"].check(a["stiffness_step"])
    n_k = int(math.floor((k_hi - k_lo) / k_step + 1e-9)) + 1
    if n_k > MAX_AXIS_POINTS:
        raise ConfigError(
            "amplitude.stiffness_step", f"gives {n_k} grid points; at most {MAX_AXIS_POINTS}"
        )
    d_lo, d_hi = _ordered(cfg, "amplitude", "damping")
    n_d = KEYS["amplitude.n_dampings"].check(a["n_dampings"])
    if n_d == 1 and d_hi != d_lo:
        raise ConfigError("amplitude.n_dampings", "must be >= 2 when damping_min < damping_max")
    return {
        "impulses": np.geomspace(j_lo, j_hi, n_j),
        "backbone_impulses": np.geomspace(b_lo, j_hi, n_bb),
        "stiffness": np.round(k_lo + k_step * np.arange(n_k), 12),
        "damping": np.geomspace(d_lo, d_hi, n_d),
        "periods": KEYS["amplitude.backbone_periods"].check(a["backbone_periods"]),
    }


def amplitude_study_size(cfg: dict) -> int:
    """Simulations of ``cdpr-tmd amplitude``: the backbone points, and per impulse one
    without TMD and stiffnesses x (n_dampings + 1) with it."""
    ax = amplitude_axes(cfg)
    per_j = 1 + ax["stiffness"].size * (ax["damping"].size + 1)
    return ax["backbone_impulses"].size + ax["impulses"].size * per_j


#: Relative errors of a built TMD's mass and stiffness the optimize study's detuning table
#: applies (each combination of one mass and one stiffness error).
DETUNING_FACTORS = (-0.10, -0.05, 0.0, 0.05, 0.10)
#: The designs and the comparison of the optimize study (docs/optimize.md).
N_COMPARED = 6  # the optimum, the paper's TMD, the sweep optimum, three closed forms
#: The optimize parameters, in order.
OPTIMIZE_PARAMETERS = ("mass", "stiffness", "damping")


def optimize_bounds(cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """The optimize search box ``(lo, hi)``, each shape (3,) for (m_a kg, k_a N/m, b_a
    N s/m), from ``optimize.mass``, ``.stiffness``, ``.damping`` (a fixed value gives
    ``lo == hi``), the mass capped at ``optimize.max_mass_ratio x robot.platform_mass``.

    Raises
    ------
    ConfigError
        Naming ``optimize.mass`` when its lower end exceeds the mass-ratio cap, or the
        key of a bound that is not a TMD the model takes (:func:`check_design_box`).
    """
    o = cfg["optimize"]
    lo, hi = np.empty(3), np.empty(3)
    for i, name in enumerate(OPTIMIZE_PARAMETERS):
        v = o[name]
        a, b = (v, v) if not isinstance(v, list) else v
        lo[i] = KEYS[f"optimize.{name}"].check(a)
        hi[i] = KEYS[f"optimize.{name}"].check(b)
        if hi[i] < lo[i]:
            raise ConfigError(f"optimize.{name}", f"must be [lo, hi] with lo <= hi, got {v!r}")
    cap = KEYS["optimize.max_mass_ratio"].check(o["max_mass_ratio"]) * float(
        cfg["robot"]["platform_mass"]
    )
    if lo[0] > cap:
        raise ConfigError(
            "optimize.mass",
            f"its lower end {lo[0]:g} kg exceeds optimize.max_mass_ratio x robot.platform_mass "
            f"= {cap:g} kg",
        )
    hi[0] = min(hi[0], cap)
    check_design_box(lo, hi)
    return lo, hi


def check_design_box(lo: np.ndarray, hi: np.ndarray) -> None:
    """Refuse a search box whose designs are not TMDs the model takes: every bound of
    (m_a kg, k_a N/m, b_a N s/m), shape (3,) each, must lie in the range of
    ``tmd.mass`` / ``tmd.stiffness`` / ``tmd.damping`` (e.g. m_a >= 1e-6 kg) and be a
    normal positive float (the search runs in ln of each value).

    Raises
    ------
    ConfigError
        Naming ``optimize.mass`` (``.stiffness``, ``.damping``) and the allowed range.
    """
    for i, name in enumerate(OPTIMIZE_PARAMETERS):
        k = PARAMETERS[f"tmd.{name}"]
        for end, v in (("lower", float(lo[i])), ("upper", float(hi[i]))):
            if k.out_of_range(v) or v < sys.float_info.min:
                rng = k.range_text() if k.lo else interval_text(0.0, k.hi, True, False, k.unit)
                raise ConfigError(
                    f"optimize.{name}",
                    f"its {end} end {v:g} {k.unit} is not a TMD {name} the model takes "
                    f"(tmd.{name}): the search box must lie in {rng}",
                )


def optimize_poses(cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """The optimize pose grid (mean, worst, p90 objectives): ``optimize.nx`` x
    ``optimize.ny`` poses over the ``[workspace]`` extent, ends included, as x (m, shape
    (nx,)) and y (m, shape (ny,)); same conventions as :func:`workspace_axes`."""
    o, w = cfg["optimize"], cfg["workspace"]
    out = []
    for a in ("x", "y"):
        lo = KEYS[f"workspace.{a}_min"].check(w[f"{a}_min"])
        hi = KEYS[f"workspace.{a}_max"].check(w[f"{a}_max"])
        n = KEYS[f"optimize.n{a}"].check(o[f"n{a}"])
        if hi < lo:
            raise ConfigError(f"workspace.{a}_max", f"must be >= workspace.{a}_min ({lo:g})")
        if n == 1 and hi != lo:
            raise ConfigError(f"optimize.n{a}", "must be >= 2 when the extent is not a point")
        out.append(np.round(np.linspace(lo, hi, n), 12))
    return out[0], out[1]


def search_size(cfg: dict, n_poses: int) -> int:
    """Simulations of one optimize search over ``n_poses`` poses: the initial population
    and ``generations`` generations of ``popsize x free parameters`` candidates, then
    ``polish_rounds`` grids of ``polish_points ^ free parameters`` per TMD
    (``optimize.tmd_count``; one TMD's free values at a time), each at every pose
    (one simulation when nothing is free), plus the exact-stroke check of the
    ``candidates`` best points (one trajectory per pose)."""
    lo, hi = optimize_bounds(cfg)
    n_tmds = KEYS["optimize.tmd_count"].check(cfg["optimize"]["tmd_count"])
    return n_poses * _search_evaluations(cfg, n_tmds, int(np.count_nonzero(hi > lo)))


def _search_evaluations(cfg: dict, n_tmds: int, n_block: int) -> int:
    """Designs one search evaluates at each pose (the ``[optimize]`` budget) with
    ``n_tmds`` TMDs of ``n_block`` free values each, plus its exact-stroke checks."""
    o = cfg["optimize"]
    n_free = n_tmds * n_block
    pop = KEYS["optimize.popsize"].check(o["popsize"]) * n_free
    gens = KEYS["optimize.generations"].check(o["generations"])
    pts = KEYS["optimize.polish_points"].check(o["polish_points"])
    rounds = KEYS["optimize.polish_rounds"].check(o["polish_rounds"])
    cand = KEYS["optimize.candidates"].check(o["candidates"])
    evals = pop * (gens + 1) + rounds * n_tmds * pts**n_block if n_free else 1
    return evals + cand


def robust_search_size(cfg: dict) -> int:
    """Simulations of one workspace-robust search of one TMD of fixed mass over the
    ``[optimize]`` pose grid with one seed (``adaptive``), at most."""
    nx, ny = (a.size for a in optimize_poses(cfg))
    lo, hi = optimize_bounds(cfg)
    n_block = int(np.count_nonzero(hi[1:] > lo[1:]))
    return nx * ny * (1 + _search_evaluations(cfg, 1, n_block))


def optimize_study_size(cfg: dict) -> dict[str, int]:
    """Simulations of ``cdpr-tmd optimize`` by part: ``search`` (the configured objective),
    ``comparison`` (the extended sweep for its optimum, then the six compared designs at
    the configured pose and at the objective's poses), ``robust`` (with ``--out``: the
    centre-optimal and workspace-robust searches, both designs over the ``[workspace]``
    grid and the detuning table), ``pareto`` (with ``--pareto``: NSGA-II's population x
    (generations + 1) at the objective's poses and the front's strokes) and ``total``
    (all of them: an upper bound, since a reused search is not run twice)."""
    o = cfg["optimize"]
    nx, ny = (a.size for a in optimize_poses(cfg))
    n_grid = nx * ny
    n_obj = 1 if o["objective"] == "pose" else n_grid
    n_nominal = 0  # optimize.uncertainty: the samples, and the nominal search first
    if o.get("uncertainty"):
        n_obj = KEYS["uncertainty.samples"].check(cfg["uncertainty"]["samples"])
        n_nominal = search_size(cfg, 1) + 2 * n_obj
    n_m, n_k, wx, wy = _grid_counts(cfg)
    parts = {
        "search": search_size(cfg, n_obj) + n_nominal,
        "comparison": 1 + n_m * n_k + N_COMPARED * (1 + n_obj),
        "robust": search_size(cfg, 1) + search_size(cfg, n_grid) + 2 * wx * wy
        + 2 * len(DETUNING_FACTORS) ** 2 * (1 + n_grid),
        "pareto": n_obj * KEYS["optimize.pareto_population"].check(o["pareto_population"])
        * (KEYS["optimize.pareto_generations"].check(o["pareto_generations"]) + 3),
    }  # fmt: skip
    parts["total"] = sum(parts.values())
    return parts


def em_load_resistances(cfg: dict) -> np.ndarray:
    """The load resistances R_l of the electromagnetic study (ohm, shape
    (electromagnetic.n_load_resistances,)), log-spaced, end points included."""
    s = cfg["electromagnetic"]
    lo = KEYS["electromagnetic.load_resistance_min"].check(s["load_resistance_min"])
    hi = KEYS["electromagnetic.load_resistance_max"].check(s["load_resistance_max"])
    n = KEYS["electromagnetic.n_load_resistances"].check(s["n_load_resistances"])
    if hi < lo:
        raise ConfigError(
            "electromagnetic.load_resistance_max",
            f"must be >= electromagnetic.load_resistance_min ({lo:g})",
        )
    if n == 1 and hi != lo:
        raise ConfigError(
            "electromagnetic.n_load_resistances",
            "must be >= 2 when load_resistance_min < load_resistance_max",
        )
    return np.geomspace(lo, hi, n) if n > 1 else np.array([lo])


#: Simulations of the 3-DOF study per pose: the 3-DOF model, the 1-DOF model and the
#: 1-DOF model at the equilibrium tensions, each without and with the TMD, and the two
#: sampled in-plane responses.
PLATFORM3DOF_PER_POSE = 8


def platform3dof_sampling(cfg: dict) -> tuple[float, int]:
    """``(platform3dof.window, platform3dof.n_samples)`` (s, count), checked."""
    s = cfg["platform3dof"]
    return (
        KEYS["platform3dof.window"].check(s["window"]),
        KEYS["platform3dof.n_samples"].check(s["n_samples"]),
    )


def platform3dof_study_size(cfg: dict) -> int:
    """Simulations of the 3-DOF study: ``PLATFORM3DOF_PER_POSE`` per pose of its grid
    (``platform3dof.nx`` x ``platform3dof.ny``); checked when the study runs (its
    declaration's size)."""
    s = cfg["platform3dof"]
    nx = KEYS["platform3dof.nx"].check(s["nx"])
    ny = KEYS["platform3dof.ny"].check(s["ny"])
    return PLATFORM3DOF_PER_POSE * nx * ny


def _grid_counts(cfg: dict) -> tuple[int, int, int, int]:
    """Sweep masses, sweep stiffnesses (extended grid), workspace nx, ny."""
    s, w = cfg["sweep"], cfg["workspace"]
    n_m = axis_size("sweep.mass", s["mass_min"], s["mass_max"], s["mass_step"])
    n_k = axis_size(
        "sweep.stiffness", s["stiffness_min"], _stiffness_max(s, True), s["stiffness_step"]
    )
    return n_m, n_k, KEYS["workspace.nx"].check(w["nx"]), KEYS["workspace.ny"].check(w["ny"])


def max_simulations(cfg: dict) -> int:
    """``limits.max_simulations``, checked (the built-in default when absent)."""
    return KEYS["limits.max_simulations"].check(
        cfg.get("limits", {}).get("max_simulations", DEFAULT_MAX_SIMULATIONS)
    )


def check_limits(cfg: dict) -> None:
    """Refuse, at load, a linear study (``cdpr-tmd linear --out``) of more simulations
    than ``limits.max_simulations``, or whose results would not fit in memory
    (:func:`check_memory`).  The declared studies (:mod:`cdpr_tmd.catalog`) are
    counted by their declarations when they run (and by ``reproduce`` before its first
    study); ``calibrate`` and ``optimize`` when they start
    (:func:`check_calibrate_limits`, :func:`check_optimize_limits`): a large grid of
    one study never refuses another command.

    Raises
    ------
    ConfigError
        Naming the grid keys, the total and the limit (raise it with
        ``--set limits.max_simulations=N`` or in a ``[limits]`` table), or the memory.
    """
    limit = max_simulations(cfg)
    n = linear_study_size(cfg)
    if n > limit:
        raise ConfigError(
            "linear.n_mass_ratios/linear.search_points",
            f"the linear study has {linear_mass_ratios(cfg).size} mass ratios x (3 closed forms "
            f"+ search_rounds x search_points^2) + 1 = {n} simulations; at most "
            f"limits.max_simulations = {limit} are allowed (raise it with --set "
            "limits.max_simulations=N or in [limits])",
        )
    check_memory(
        "linear.n_mass_ratios/linear.search_points",
        f"the linear study ({linear_mass_ratios(cfg).size} mass ratios x (3 closed forms "
        "+ search_rounds x search_points^2) + 1)",
        n,
    )


def check_pose_grid(limit: int, n: int, what: str) -> None:
    """Refuse a pose grid of ``n`` poses (the ``[workspace]`` grid, for ``what``: e.g.
    the linear study's frequency map, one linearisation per pose) above ``limit``
    (``limits.max_simulations``: a pose costs about what a simulation does), naming
    ``workspace.nx/workspace.ny``."""
    if n > limit:
        raise ConfigError(
            "workspace.nx/workspace.ny",
            f"{what} has {n} poses; at most limits.max_simulations = {limit} are allowed "
            "(raise it with --set limits.max_simulations=N or in [limits])",
        )


def check_calibrate_limits(cfg: dict) -> int:
    """Refuse a calibration of more simulations than ``limits.max_simulations``
    (:func:`calibrate_study_size`, at most).  Checked when ``calibrate`` starts, not at
    load: its budget (about 2e5 simulations by default) must not refuse another command
    run with a small limit.  Returns the count.

    Raises
    ------
    ConfigError
        Naming ``calibrate.global_samples/calibrate.generations``, the count and the limit.
    """
    limit = max_simulations(cfg)
    n = calibrate_study_size(cfg)
    if n > limit:
        raise ConfigError(
            "calibrate.global_samples/calibrate.generations",
            f"the calibration runs at most {n} simulations (10 per point: variants x "
            "(global_samples + population x (generations + 1) + 5 x refine_samples) + the J "
            f"profile); at most limits.max_simulations = {limit} are allowed (raise it with "
            "--set limits.max_simulations=N or in [limits])",
        )
    check_memory("calibrate.global_samples/calibrate.generations", "the study", n)
    return n


def check_optimize_limits(cfg: dict, *, robust: bool, pareto: bool) -> int:
    """Refuse an optimize run of more simulations than ``limits.max_simulations``: the
    parts of :func:`optimize_study_size` it runs (search and comparison always, the
    robust study and the front when asked).  Checked before any work when ``optimize``
    (or ``reproduce``, its search and comparison) starts, not at load, so that its keys
    cannot refuse another command.  Returns the count.

    Raises
    ------
    ConfigError
        Naming ``optimize.popsize/optimize.generations``, the parts and the limit.
    """
    return check_optimize_size(optimize_study_size(cfg), max_simulations(cfg), robust=robust,
                               pareto=pareto)  # fmt: skip


def check_optimize_size(parts: dict[str, int], limit: int, *, robust: bool, pareto: bool) -> int:
    """:func:`check_optimize_limits` on the parts of :func:`optimize_study_size` and
    the limit already read (an optimize run's typed settings hold them)."""
    n = parts["search"] + parts["comparison"]
    n += parts["robust"] if robust else 0
    n += parts["pareto"] if pareto else 0
    if n > limit:
        raise ConfigError(
            "optimize.popsize/optimize.generations",
            f"this optimize run has up to {n} simulations (search {parts['search']}, "
            f"comparison {parts['comparison']}"
            + (f", robust study {parts['robust']}" if robust else "")
            + (f", Pareto front {parts['pareto']}" if pareto else "")
            + f"); at most limits.max_simulations = {limit} are allowed (raise it with "
            "--set limits.max_simulations=N or in [limits])",
        )
    check_memory("optimize.popsize/optimize.generations", "the study", n)
    return n


def several_tmds_study_size(cfg: dict) -> int:
    """Simulations of ``cdpr-tmd tmds`` (an upper bound): the two robust searches over
    the ``[optimize]`` pose grid (one TMD, two TMDs; their masses fixed, so 2 and 4 free
    values when both intervals are open), each with its Den Hartog seed, and the four
    designs and no TMD over the ``[workspace]`` grid."""
    nx, ny = (a.size for a in optimize_poses(cfg))
    lo, hi = optimize_bounds(cfg)
    n_block = int(np.count_nonzero(hi[1:] > lo[1:]))
    n = sum(nx * ny * (1 + _search_evaluations(cfg, k, n_block)) for k in (1, 2))
    _, _, wx, wy = _grid_counts(cfg)
    return n + 5 * wx * wy
