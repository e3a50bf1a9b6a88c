"""The table of configuration keys, and everything generated from it.

Each key is declared once, as a :class:`~cdpr_tmd.model.params.Key` (section, name,
kind, unit, allowed range, doc).  The physical parameters are declared next to the
objects that check them (:data:`cdpr_tmd.model.params.PARAMETER_KEYS`: ``model`` may
not import ``config``); the study grids and resource limits, which only the
configuration knows, are declared here (:data:`STUDY_KEYS`).  :data:`KEYS` joins both,
in ``paper.toml`` order, and from it come:

* :data:`cdpr_tmd.config.SCHEMA` (section -> key -> kind) and the checks of
  :func:`cdpr_tmd.config.validate_tree` (type and range, the key and range named);
* the key table in the docstring of :mod:`cdpr_tmd.config` (:func:`key_table_text`);
* the key table in ``docs/parameters.md`` between :data:`DOCS_BEGIN` and
  :data:`DOCS_END` (:func:`key_table_markdown`; ``python -m cdpr_tmd.config
  docs/parameters.md`` rewrites it, and a test checks that doing so changes nothing);
* the comments of ``paper.toml``.  Decision: ``paper.toml`` stays hand-written, so that
  it can explain each choice in prose, but the comment at the end of each key's line
  is exactly :meth:`~cdpr_tmd.model.params.Key.comment` (doc and allowed range), which
  a test checks; the prose goes on comment lines of its own above the key.

Resource limits that cannot be configuration keys (they apply before the file is read)
are constants here: :data:`MAX_CONFIG_BYTES`, :data:`MAX_OVERRIDE_CHARS` and
:data:`MAX_NESTING`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from cdpr_tmd.model.params import (
    BOOL,
    BOUNDS,
    DISTRIBUTIONS,
    INTEGER,
    NUMBER,
    NUMBER_OR_LIST,
    PARAMETER_KEYS,
    STRING,
    Key,
)

#: Largest configuration file accepted, bytes (1 MiB; the built-in one is about 4 kB).
MAX_CONFIG_BYTES = 1 << 20
#: Longest ``--set KEY=VALUE`` argument accepted, characters.
MAX_OVERRIDE_CHARS = 10_000
#: Deepest nesting of tables and lists accepted in a configuration (the deepest legitimate
#: value, a two-point cable law, is 5 levels below the root: root, section, law table,
#: points list, point).
MAX_NESTING = 8
#: Default of ``limits.max_simulations``.
DEFAULT_MAX_SIMULATIONS = 1_000_000
#: The objectives of ``optimize.objective``: the configured pose, or the mean, the worst
#: or the 90th percentile over the ``[optimize]`` pose grid; the mean plus
#: ``optimize.risk`` standard deviations, the ``optimize.quantile`` quantile, and
#: ``chance`` (the lightest TMD with P(T <= uncertainty.settling_spec) >=
#: ``optimize.confidence``) over the same scenarios (with ``optimize.uncertainty``, the
#: ``[uncertainty]`` samples instead of the poses; docs/uncertainty.md).
OPTIMIZE_OBJECTIVES = ("pose", "mean", "worst", "p90", "mean_plus_std", "quantile", "chance")
#: The metrics of ``optimize.metric``: the settling time, the certified time (an
#: upper bound of it, continuous in the parameters), the settling time after the
#: configured load ends, the root mean square of z1 under it (docs/loads.md), or the
#: peak of the nonlinear FRF at ``optimize.frf_level`` (docs/frequency.md).
OPTIMIZE_METRICS = ("settling", "certified", "residual_settling", "rms", "peak_frf")


def _k(section: str, name: str, kind: str, unit: str = "", lo=None, hi=None, **kw) -> Key:
    return Key(section, name, kind, unit, lo, hi, **kw)


#: Values of ``uncertainty.sampler``: scrambled Sobol' points, Latin hypercube (both
#: ``scipy.stats.qmc``) or plain Monte Carlo (NumPy's default generator).
UNCERTAINTY_SAMPLERS = ("sobol", "lhs", "random")

#: Values of ``electromagnetic.tuning``.
EM_TUNINGS = ("den_hartog", "configured")
#: The ``adaptive`` study's rules: the closed-form tunings of ``model/tunings.py``.
ADAPTIVE_RULES = ("den_hartog", "h2", "max_decay")

#: Keys of the study grids and of the resource limits.
STUDY_KEYS: tuple[Key, ...] = (
    _k("sweep", "mass_min", NUMBER, "kg", 1e-6, 1e4, doc="sweep: lightest TMD mass"),
    _k("sweep", "mass_max", NUMBER, "kg", 1e-6, 1e4,
       doc="sweep: heaviest TMD mass (included when on the grid)"),
    _k("sweep", "mass_step", NUMBER, "kg", 0.0, 1e4, lo_open=True, doc="sweep: TMD mass step"),
    _k("sweep", "stiffness_min", NUMBER, "N/m", 0.0, 1e8, doc="sweep: lowest TMD stiffness"),
    _k("sweep", "stiffness_max", NUMBER, "N/m", 0.0, 1e8,
       doc="sweep: highest TMD stiffness of the stated grid"),
    _k("sweep", "stiffness_step", NUMBER, "N/m", 0.0, 1e8, lo_open=True,
       doc="sweep: TMD stiffness step"),
    _k("sweep", "extended_stiffness_max", NUMBER, "N/m", 0.0, 1e8,
       doc="sweep: highest TMD stiffness of reproduce's extended grid (same step)"),
    _k("workspace", "x_min", NUMBER, "m", -1e3, 1e3, doc="pose grid: smallest x"),
    _k("workspace", "x_max", NUMBER, "m", -1e3, 1e3, doc="pose grid: largest x"),
    _k("workspace", "y_min", NUMBER, "m", -1e3, 1e3, doc="pose grid: smallest y"),
    _k("workspace", "y_max", NUMBER, "m", -1e3, 1e3, doc="pose grid: largest y"),
    _k("workspace", "nx", INTEGER, "", 1, 2000, doc="pose grid: number of x values (ends included; 1 only when x_min = x_max)"),
    _k("workspace", "ny", INTEGER, "", 1, 2000, doc="pose grid: number of y values (ends included; 1 only when y_min = y_max)"),
    _k("linear", "mass_ratio_min", NUMBER, "", 1e-4, 1.0,
       doc="linear: smallest TMD mass ratio m_a / m_e of the mass-ratio study"),
    _k("linear", "mass_ratio_max", NUMBER, "", 1e-4, 1.0,
       doc="linear: largest TMD mass ratio m_a / m_e of the mass-ratio study"),
    _k("linear", "n_mass_ratios", INTEGER, "", 1, 200,
       doc="linear: number of mass ratios (evenly spaced, ends included; 1 only when "
       "mass_ratio_min = mass_ratio_max)"),
    _k("linear", "search_points", INTEGER, "", 2, 101,
       doc="linear: points per axis of each (k_a, b_a) grid of the time-domain optimum search"),
    _k("linear", "search_rounds", INTEGER, "", 1, 20,
       doc="linear: grids per mass ratio (the coarse one, then refinements around the best)"),
    _k("linear", "mode", INTEGER, "", 1, 3,
       doc="linear: out-of-plane mode the TMD is tuned for (its modal mass and frequency), "
       "1 = the lowest; model.kind = \"rigid_body\" has 3 (by frequency), the point models 1"),
    _k("pretension", "min", NUMBER, "N", 0.0, 1e6, lo_open=True,
       doc="pretension study: smallest cable pretension (every cable)"),
    _k("pretension", "max", NUMBER, "N", 0.0, 1e6, lo_open=True,
       doc="pretension study: largest cable pretension (every cable)"),
    _k("pretension", "n", INTEGER, "", 1, 200,
       doc="pretension study: number of pretensions (evenly spaced, ends included; 1 only "
       "when min = max)"),
    _k("pretension", "search_points", INTEGER, "", 2, 101,
       doc="pretension study: points per axis of each (k_a, b_a) grid of the re-optimised TMD"),
    _k("pretension", "search_rounds", INTEGER, "", 1, 20,
       doc="pretension study: grids per pretension (the coarse one, then refinements)"),
    _k("calibrate", "air_damping_min", NUMBER, "N s/m", 0.0, 1e6, lo_open=True,
       doc="calibrate: lowest air damping b_r searched"),
    _k("calibrate", "air_damping_max", NUMBER, "N s/m", 0.0, 1e6, lo_open=True,
       doc="calibrate: highest air damping b_r searched"),
    _k("calibrate", "tmd_damping_min", NUMBER, "N s/m", 0.0, 1e6, lo_open=True,
       doc="calibrate: lowest TMD damping b_a searched"),
    _k("calibrate", "tmd_damping_max", NUMBER, "N s/m", 0.0, 1e6, lo_open=True,
       doc="calibrate: highest TMD damping b_a searched"),
    _k("calibrate", "impulse_min", NUMBER, "N s", 1e-9, 1e4,
       doc="calibrate: smallest impulse J searched (also the J profile's first value)"),
    _k("calibrate", "impulse_max", NUMBER, "N s", 1e-9, 1e4,
       doc="calibrate: largest impulse J searched (also the J profile's last value)"),
    _k("calibrate", "band_min", NUMBER, "", 0.0, 1.0, lo_open=True, hi_open=True,
       doc="calibrate: smallest relative settling band searched (fraction of the peak)"),
    _k("calibrate", "band_max", NUMBER, "", 0.0, 1.0, lo_open=True, hi_open=True,
       doc="calibrate: largest relative settling band searched (fraction of the peak)"),
    _k("calibrate", "absolute_band_min", NUMBER, "m", 0.0, 1e3, lo_open=True,
       doc="calibrate: smallest absolute settling band searched"),
    _k("calibrate", "absolute_band_max", NUMBER, "m", 0.0, 1e3, lo_open=True,
       doc="calibrate: largest absolute settling band searched"),
    _k("calibrate", "cable_laws", STRING, doc="calibrate: cable laws tried (both: each "
       "fitted separately)", choices=("both", "paper_two_point", "table_I")),
    _k("calibrate", "band_modes", STRING, doc="calibrate: settling-band modes tried (both: "
       "each fitted separately)", choices=("both", "relative", "absolute")),
    _k("calibrate", "seed", INTEGER, "", 0, 2**31 - 1,
       doc="calibrate: random seed (Sobol scrambling, differential evolution)"),
    _k("calibrate", "global_samples", INTEGER, "", 0, 10**6,
       doc="calibrate: Sobol points over the whole box per variant"),
    _k("calibrate", "population", INTEGER, "", 0, 10**4,
       doc="calibrate: differential-evolution population (started from the best Sobol "
       "points)"),
    _k("calibrate", "generations", INTEGER, "", 0, 10**4,
       doc="calibrate: differential-evolution generations per variant (at most)"),
    _k("calibrate", "refine_samples", INTEGER, "", 0, 10**5,
       doc="calibrate: Sobol points per refinement box (5 shrinking boxes)"),
    _k("calibrate", "profile_points", INTEGER, "", 0, 1000,
       doc="calibrate: impulse values of the profile over J (0: no profile)"),
    _k("calibrate", "profile_samples", INTEGER, "", 0, 10**5,
       doc="calibrate: Sobol points per impulse value of the profile"),
    _k("calibrate", "profile_generations", INTEGER, "", 0, 10**4,
       doc="calibrate: differential-evolution generations per impulse value of the profile"),
    _k("calibrate", "tolerance", NUMBER, "", 0.0, 1.0, lo_open=True, hi_open=True,
       doc="calibrate: relative tolerance of a near fit (every target within it)"),
    _k("calibrate", "fit_tmd_mass", BOOL,
       doc="calibrate --measured: also fit the TMD mass (else tmd.mass is kept)"),
    _k("calibrate", "fit_impulse", BOOL,
       doc="calibrate --measured: also fit the impulse J (else excitation.impulse is kept)"),
    _k("amplitude", "impulse_min", NUMBER, "N s", 1e-9, 1e4,
       doc="amplitude: smallest impulse J of the optimum-TMD study"),
    _k("amplitude", "impulse_max", NUMBER, "N s", 1e-9, 1e4,
       doc="amplitude: largest impulse J (optimum-TMD study and backbone)"),
    _k("amplitude", "n_impulses", INTEGER, "", 1, 1000,
       doc="amplitude: impulse values of the optimum-TMD study (log-spaced, ends included; 1 "
       "only when impulse_min = impulse_max)"),
    _k("amplitude", "backbone_impulse_min", NUMBER, "N s", 1e-9, 1e4,
       doc="amplitude: smallest impulse of the backbone curve"),
    _k("amplitude", "backbone_points", INTEGER, "", 2, 1000,
       doc="amplitude: impulse values of the backbone curve (log-spaced, ends included)"),
    _k("amplitude", "backbone_periods", INTEGER, "", 2, 10**4,
       doc="amplitude: free periods simulated per backbone point"),
    _k("amplitude", "stiffness_min", NUMBER, "N/m", 0.0, 1e8, lo_open=True,
       doc="amplitude: lowest TMD stiffness k_a of the grid"),
    _k("amplitude", "stiffness_max", NUMBER, "N/m", 0.0, 1e8, lo_open=True,
       doc="amplitude: highest TMD stiffness k_a of the grid"),
    _k("amplitude", "stiffness_step", NUMBER, "N/m", 0.0, 1e8, lo_open=True,
       doc="amplitude: TMD stiffness step"),
    _k("amplitude", "damping_min", NUMBER, "N s/m", 0.0, 1e6, lo_open=True,
       doc="amplitude: lowest TMD damping b_a of the grid"),
    _k("amplitude", "damping_max", NUMBER, "N s/m", 0.0, 1e6, lo_open=True,
       doc="amplitude: highest TMD damping b_a of the grid"),
    _k("amplitude", "n_dampings", INTEGER, "", 1, 1000,
       doc="amplitude: TMD damping values of the grid (log-spaced, ends included; 1 only when "
       "damping_min = damping_max; the configured tmd.damping is added)"),
    _k("optimize", "mass", BOUNDS, "kg", 0.0, 1e4, lo_open=True,
       doc="optimize: TMD mass m_a search interval"),
    _k("optimize", "stiffness", BOUNDS, "N/m", 0.0, 1e8, lo_open=True,
       doc="optimize: TMD stiffness k_a search interval"),
    _k("optimize", "damping", BOUNDS, "N s/m", 0.0, 1e6, lo_open=True,
       doc="optimize: TMD damping b_a search interval"),
    _k("optimize", "objective", STRING, choices=OPTIMIZE_OBJECTIVES,
       doc="optimize: what is minimised: the metric at the configured pose, or over the "
       "scenarios (the optimize pose grid, or with optimize.uncertainty the [uncertainty] "
       "samples) its mean, worst, 90th percentile, mean + risk x std, quantile, or (chance) "
       "the TMD mass subject to P(T <= uncertainty.settling_spec) >= confidence"),
    _k("optimize", "uncertainty", BOOL,
       doc="optimize: the objective's scenarios are the [uncertainty] samples at the "
       "configured pose (common random numbers), not the pose grid"),
    _k("optimize", "risk", NUMBER, "", 0.0, 100.0,
       doc="optimize: mean_plus_std objective, the multiple of the standard deviation"),
    _k("optimize", "quantile", NUMBER, "", 0.0, 1.0, lo_open=True, hi_open=True,
       doc="optimize: quantile objective, the quantile of the settling time minimised"),
    _k("optimize", "confidence", NUMBER, "", 0.0, 1.0, lo_open=True, hi_open=True,
       doc="optimize: chance objective, the smallest P(T <= uncertainty.settling_spec)"),
    _k("optimize", "metric", STRING, choices=OPTIMIZE_METRICS,
       doc="optimize: settling time (the paper's), certified time (its continuous upper "
       "bound), residual_settling (the settling time after the configured load ends), rms "
       "(of z1 under the configured load, m; docs/loads.md) or peak_frf (the largest "
       "amplitude of z1 on the nonlinear FRF at optimize.frf_level, m; docs/frequency.md)"),
    _k("optimize", "frf_level", NUMBER, "N", 0.0, 1e6, lo_open=True,
       doc="optimize: peak_frf metric, the force amplitude F of the harmonic force whose "
       "nonlinear FRF's peak is minimised (the curve over the [frequency] range, harmonics, "
       "step and max_points)"),
    _k("optimize", "max_mass_ratio", NUMBER, "", 0.0, 1.0, lo_open=True,
       doc="optimize: largest TMD mass ratio m_a / m_e"),
    _k("optimize", "max_stroke", NUMBER, "m", 0.0, 1e3, lo_open=True,
       doc="optimize: largest TMD stroke max abs(z2 - z1) of the response"),
    _k("optimize", "tmd_count", INTEGER, "", 1, 3,
       doc="optimize: TMDs per design, each searched in the mass, stiffness and damping "
       "intervals, their total mass capped by max_mass_ratio (docs/several_tmds.md)"),
    _k("optimize", "seed", INTEGER, "", 0, 2**32 - 1,
       doc="optimize: random seed (the same seed gives the same result)"),
    _k("optimize", "popsize", INTEGER, "", 4, 1000,
       doc="optimize: differential evolution candidates per generation per free parameter"),
    _k("optimize", "generations", INTEGER, "", 1, 100000,
       doc="optimize: differential evolution generations after the initial population"),
    _k("optimize", "polish_points", INTEGER, "", 2, 21,
       doc="optimize: points per free parameter of each polishing grid"),
    _k("optimize", "polish_rounds", INTEGER, "", 0, 20,
       doc="optimize: polishing grids around the best point (0: no polish)"),
    _k("optimize", "polish_span", NUMBER, "", 0.0, 1.0, lo_open=True,
       doc="optimize: half-width of the first polishing grid, a fraction of each value"),
    _k("optimize", "nx", INTEGER, "", 1, 200,
       doc="optimize: pose grid for mean/worst/p90, number of x values over the workspace "
       "extent (ends included; 1 only when workspace.x_min = workspace.x_max)"),
    _k("optimize", "ny", INTEGER, "", 1, 200,
       doc="optimize: pose grid for mean/worst/p90, number of y values over the workspace "
       "extent (ends included; 1 only when workspace.y_min = workspace.y_max)"),
    _k("optimize", "candidates", INTEGER, "", 1, 1000,
       doc="optimize: best distinct points whose exact stroke is checked at the end"),
    _k("optimize", "pareto_population", INTEGER, "", 4, 100000,
       doc="optimize --pareto: NSGA-II population"),
    _k("optimize", "pareto_generations", INTEGER, "", 1, 100000,
       doc="optimize --pareto: NSGA-II generations after the initial population"),
    _k("tmds", "total_mass", NUMBER, "kg", 1e-6, 1e4,
       doc="tmds study: total TMD mass M of every design (one TMD of M, two of M / 2)"),
    _k("electromagnetic", "load_resistance_min", NUMBER, "ohm", 0.0, 1e9, lo_open=True,
       doc="electromagnetic study: smallest load resistance R_l of the log grid"),
    _k("electromagnetic", "load_resistance_max", NUMBER, "ohm", 0.0, 1e9, lo_open=True,
       doc="electromagnetic study: largest load resistance R_l of the log grid"),
    _k("electromagnetic", "n_load_resistances", INTEGER, "", 1, 10_000,
       doc="electromagnetic study: number of load resistances (log-spaced, ends included; 1 "
       "only when load_resistance_min = load_resistance_max)"),
    _k("electromagnetic", "friction", NUMBER, "N", 0.0, 1e4, lo_open=True,
       doc="electromagnetic study: Coulomb friction F_c of the curves with friction"),
    _k("electromagnetic", "parasitic_damping", NUMBER, "N s/m", 0.0, 1e6,
       doc="electromagnetic study: parasitic mechanical damping b_a of its TMD (in place of "
       "tmd.damping)"),
    _k("electromagnetic", "tuning", STRING,
       doc="electromagnetic study: TMD stiffness k_a, Den Hartog's for tmd.mass or the "
       "configured tmd.stiffness", choices=EM_TUNINGS),
    _k("adaptive", "rule", STRING, choices=ADAPTIVE_RULES,
       doc="adaptive study: the closed-form tuning a controller applies at the local "
       "natural frequency (model/tunings.py)"),
    _k("adaptive", "nx", INTEGER, "", 1, 200,
       doc="adaptive study: pose grid, number of x values over the workspace extent (ends "
       "included; 1 only when workspace.x_min = workspace.x_max)"),
    _k("adaptive", "ny", INTEGER, "", 1, 200,
       doc="adaptive study: pose grid, number of y values over the workspace extent (ends "
       "included; 1 only when workspace.y_min = workspace.y_max)"),
    _k("adaptive", "global_points", INTEGER, "", 0, 41,
       doc="adaptive study: points per value (stiffness, damping; load resistance) of the "
       "per-pose search's first, global grid (0: none, the polish starts at the rule)"),
    _k("adaptive", "starts", INTEGER, "", 1, 20,
       doc="adaptive study: best points of the global grid (the rule's values among them) "
       "each polished"),
    _k("adaptive", "points", INTEGER, "", 2, 21,
       doc="adaptive study: points per value (stiffness, damping; load resistance) of each "
       "per-pose polishing grid"),
    _k("adaptive", "rounds", INTEGER, "", 0, 20,
       doc="adaptive study: polishing grids per start, each one step of the previous grid "
       "around its best point (0: no polish)"),
    _k("adaptive", "stiffness_span", NUMBER, "", 0.0, 10.0, lo_open=True,
       doc="adaptive study: the global grid spans the rule's stiffness times / divided by 1 + "
       "stiffness_span"),
    _k("adaptive", "damping_span", NUMBER, "", 0.0, 100.0, lo_open=True,
       doc="adaptive study: the global grid spans the rule's damping (or load resistance) "
       "times / divided by 1 + damping_span"),
    _k("adaptive", "load_resistance_min", NUMBER, "ohm", 0.0, 1e9, lo_open=True,
       doc="adaptive study: smallest load resistance R_l of the scheduled electromagnetic TMD"),
    _k("adaptive", "load_resistance_max", NUMBER, "ohm", 0.0, 1e9, lo_open=True,
       doc="adaptive study: largest load resistance R_l of the scheduled electromagnetic TMD"),
    _k("friction", "forces", NUMBER_OR_LIST, "N", 0.0, 1e4,
       doc="friction study: Coulomb friction forces F_c on the TMD guide (0: the frictionless "
       "model)", list_doc="one number or a list of them"),
    _k("friction", "impulses", NUMBER_OR_LIST, "N s", 0.0, 1e4, lo_open=True,
       doc="friction study: impulses J", list_doc="one number or a list of them"),
    _k("friction", "stick_stroke", NUMBER, "m", 0.0, 1.0, lo_open=True,
       doc="friction study: the TMD sticks where the half range of z2 - z1 from 2.5 to 5 s "
       "is below this"),
    _k("friction", "friction_velocity", NUMBER, "m/s", 1e-9, 1000.0,
       doc="friction study: regularisation velocity v_eps of the friction (in place of "
       "tmd.friction_velocity; the time step falls as v_eps / F_c)"),
    _k("platform3dof", "nx", INTEGER, "", 1, 200,
       doc="3-DOF study: pose grid, number of x values over the workspace extent (ends "
       "included; 1 only when workspace.x_min = workspace.x_max)"),
    _k("platform3dof", "ny", INTEGER, "", 1, 200,
       doc="3-DOF study: pose grid, number of y values over the workspace extent (ends "
       "included; 1 only when workspace.y_min = workspace.y_max)"),
    _k("platform3dof", "window", NUMBER, "s", 0.0, 1e4, lo_open=True,
       doc="3-DOF study: time from the impulse over which the in-plane motion is sampled"),
    _k("platform3dof", "n_samples", INTEGER, "", 2, 1_000_000,
       doc="3-DOF study: samples of each in-plane response over the window (ends included)"),
    _k("rigidbody", "nx", INTEGER, "", 1, 200,
       doc="rigid-body study: pose grid, number of x values over the workspace extent (ends "
       "included; 1 only when workspace.x_min = workspace.x_max)"),
    _k("rigidbody", "ny", INTEGER, "", 1, 200,
       doc="rigid-body study: pose grid, number of y values over the workspace extent (ends "
       "included; 1 only when workspace.y_min = workspace.y_max)"),
    _k("rigidbody", "t_max", NUMBER, "s", 0.0, 1e7, lo_open=True,
       doc="rigid-body study: simulated time of each of its simulations (in place of "
       "solver.t_max; an undamped tilt keeps a run from certifying its settling, so it runs "
       "to this time)"),
    _k("frequency", "force_levels", NUMBER_OR_LIST, "N", 0.0, 1e6, lo_open=True,
       doc="frequency study: force amplitudes F of the nonlinear FRF, one curve each",
       list_doc="one number or a list of them"),
    _k("frequency", "frequency_start", NUMBER, "Hz", 0.0, 1e4, lo_open=True,
       doc="frequency study: lowest forcing frequency (where the continuation starts)"),
    _k("frequency", "frequency_end", NUMBER, "Hz", 0.0, 1e4, lo_open=True,
       doc="frequency study: highest forcing frequency (> frequency_start)"),
    _k("frequency", "harmonics", INTEGER, "", 1, 50,
       doc="frequency study: harmonics H of the harmonic balance"),
    _k("frequency", "step", NUMBER, "", 0.0, 0.5, lo_open=True,
       doc="frequency study: largest continuation step (arclength in scaled unknowns: the "
       "frequency range and each state's current amplitude are 1)"),
    _k("frequency", "max_points", INTEGER, "", 10, 100000,
       doc="frequency study: point budget of each nonlinear curve"),
    _k("frequency", "linear_points", INTEGER, "", 10, 100000,
       doc="frequency study: frequencies of the linear FRF (evenly spaced, ends included)"),
    _k("loads", "rectangular_force", NUMBER, "N", 0.0, 1e6, lo_open=True,
       doc="loads study: force of the rectangular load (a push out of the plane)"),
    _k("loads", "rectangular_duration", NUMBER, "s", 0.0, 1e4, lo_open=True,
       doc="loads study: duration of the rectangular load (the residual settling time is "
       "measured from its end)"),
    _k("loads", "random_rms", NUMBER, "N", 0.0, 1e6, lo_open=True,
       doc="loads study: root mean square of the band-limited random force"),
    _k("loads", "random_frequency_low", NUMBER, "Hz", 0.0, 1e4, lo_open=True,
       doc="loads study: lower edge of the random force's flat spectrum"),
    _k("loads", "random_frequency_high", NUMBER, "Hz", 0.0, 1e4, lo_open=True,
       doc="loads study: upper edge of the random force's flat spectrum (> "
       "random_frequency_low)"),
    _k("loads", "random_duration", NUMBER, "s", 0.0, 1e4, lo_open=True,
       doc="loads study: length of the random force's record (the rms window; at most "
       "solver.t_max)"),
    _k("loads", "random_seed", INTEGER, "", 0, 2**63 - 1,
       doc="loads study: seed of the random force's record"),
    _k("loads", "frf_levels", NUMBER_OR_LIST, "N", 0.0, 1e6, lo_open=True,
       doc="loads study: force amplitudes F of the nonlinear FRF peaks (over the [frequency] "
       "range, with its harmonics and max_points)", list_doc="one number or a list of them"),
    _k("loads", "frf_step", NUMBER, "", 0.0, 0.5, lo_open=True,
       doc="loads study: largest continuation step of its FRF curves (in place of "
       "frequency.step: half the points of the default 0.05, the peaks within 3e-4)"),
    _k("uncertainty", "samples", INTEGER, "", 2, 10**7,
       doc="uncertainty: Monte Carlo samples (each one simulation; sobol keeps its balance "
       "at a power of two)"),
    _k("uncertainty", "seed", INTEGER, "", 0, 2**32 - 1,
       doc="uncertainty: random seed of the sampler (the same seed gives the same samples)"),
    _k("uncertainty", "sampler", STRING, choices=UNCERTAINTY_SAMPLERS,
       doc="uncertainty: scrambled Sobol' points, Latin hypercube or plain random sampling"),
    _k("uncertainty", "settling_spec", NUMBER, "s", 0.0, 1e7, lo_open=True,
       doc="uncertainty: the settling-time specification of P(T <= spec)"),
    _k("uncertainty", "sensitivity_samples", INTEGER, "", 0, 2**20,
       doc="uncertainty: Saltelli base samples N of the Sobol' indices, a power of two "
       "(N x (uncertain keys + 2) simulations; 0: no sensitivity analysis)"),
    _k("uncertainty", "compare_optimum", BOOL,
       doc="uncertainty: also our optimum at the configured pose (optimize_tmd, the [optimize] "
       "box and budget) under the same samples, its TMD tolerances relative to its values"),
    _k("uncertainty", "distributions", DISTRIBUTIONS,
       doc="uncertainty: the uncertain keys and their distributions, parameters in the key's "
       "unit (relative = true: multiples of its configured value)"),
    _k("limits", "max_simulations", INTEGER, "", 1, 10**12,
       doc="most simulations a study may have: sweep masses x stiffnesses (extended grid), "
       "workspace nx x ny x 2 (with and without TMD), linear 1 + mass ratios x (3 + "
       "search_rounds x search_points^2), pretension n x (3 + search_rounds x "
       "search_points^2), calibrate (at most; docs/calibration.md; checked when it runs), "
       "amplitude backbone_points + n_impulses x (1 + stiffnesses x (n_dampings + 1)) (when it "
       "runs), "
       "optimize the parts it runs (docs/optimize.md), electromagnetic 2 x "
       "n_load_resistances + 3, platform3dof nx x ny x 8 (checked when it runs)"),
)  # fmt: skip

#: Every configuration key, by dotted name, in ``paper.toml`` order.
KEYS: dict[str, Key] = {k.path: k for k in (*PARAMETER_KEYS, *STUDY_KEYS)}

#: Section -> key -> kind (``"number"``, ``"integer"``, ``"bool"``, ``"string"``,
#: ``"points"``, ``"number or list"``, ``"law"``).
SCHEMA: dict[str, dict[str, str]] = {}
for _key in KEYS.values():
    SCHEMA.setdefault(_key.section, {})[_key.name] = _key.kind
del _key

#: Markers around the generated key table in ``docs/parameters.md``.
DOCS_BEGIN = "<!-- keys: generated by `python -m cdpr_tmd.config docs/parameters.md` -->"
DOCS_END = "<!-- end of keys -->"


def key_table_markdown() -> str:
    """The Markdown table of every key: key, meaning, unit, what is allowed."""
    rows = ["| Key | Meaning | Unit | Allowed |", "|---|---|---|---|"]
    for k in KEYS.values():
        allowed = k.allowed().replace("|", "\\|")
        doc = k.doc.replace("|", "\\|")
        rows.append(f"| `{k.path}` | {doc} | {k.unit or '-'} | {allowed} |")
    return "\n".join(rows) + "\n"


def key_table_text() -> str:
    """The key table as reStructuredText lines, for the :mod:`cdpr_tmd.config` docstring."""
    lines = []
    for k in KEYS.values():
        lines.append(f"``{k.path}``")
        lines.append(f"    {k.doc}: {k.allowed()}")
    return "\n".join(lines) + "\n"


def docs_with_key_table(text: str) -> str:
    """``text`` (``docs/parameters.md``) with the part between the markers regenerated.

    Raises
    ------
    ValueError
        If the markers are missing.
    """
    try:
        head, rest = text.split(DOCS_BEGIN, 1)
        _, tail = rest.split(DOCS_END, 1)
    except ValueError:
        raise ValueError(f"the markers {DOCS_BEGIN!r} and {DOCS_END!r} are missing") from None
    return f"{head}{DOCS_BEGIN}\n{key_table_markdown()}{DOCS_END}{tail}"


def main(argv: list[str] | None = None) -> int:
    """Rewrite the key table of each Markdown file given (``docs/parameters.md``)."""
    for name in sys.argv[1:] if argv is None else argv:
        path = Path(name)
        text = path.read_text(encoding="utf-8")
        new = docs_with_key_table(text)
        if new != text:
            path.write_text(new, encoding="utf-8")
            print(f"updated {path}")
    return 0
