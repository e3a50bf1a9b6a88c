"""The contract every registered model (``cdpr_tmd.model.systems``) must keep.

Parametrized over :func:`~cdpr_tmd.model.systems.systems`, so a new model file is
checked without touching this file:

* its declaration is consistent (states, units, parameters and their ranges, pack);
* the engine's trajectory agrees with SciPy's DOP853 at tight tolerances on the
  model's own independent NumPy right-hand side (``System.rhs_numpy``);
* a passive model's energy (``System.energy_numpy``) never increases after t = 0,
  and is conserved when every damping is off;
* its kernel gives bit-identical results at every lane width;
* its kernel module in the tree is current (``numerics/generated/<kind>.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cdpr_tmd import Case, Excitation, LinearLaw, Settling, Solver
from cdpr_tmd.model.systems import systems
from cdpr_tmd.numerics.codegen import LANE_WIDTHS, kernel_module, source_hash, table_variants
from cdpr_tmd.numerics.engine import SETTLED, pack, run_packed, simulate
from cdpr_tmd.numerics.status import O_STATUS

SYSTEMS = systems()
KINDS = sorted(SYSTEMS)

#: Engine tolerances for the comparisons (``atol`` is scaled by J / m_e = 1 m/s here).
TIGHT = dict(rtol=1e-11, atol=1e-13)


def tight(case: Case, t_max: float) -> Case:
    return case.replace(solver=Solver(t_max=t_max, max_steps=10_000_000, **TIGHT))


#: The default case's model: its kernel is the one the fast tests share.  Every other
#: model's kernel is an extra compilation (tens of seconds cold), so the tests that run
#: a kernel are ``slow`` for the other models (``pytest -m "not slow"``).
DEFAULT_KIND = Case.paper().system_kind


@pytest.fixture(params=KINDS)
def kind(request) -> str:
    """Every registered model (tests that run no kernel)."""
    return request.param


@pytest.fixture(
    params=[k if k == DEFAULT_KIND else pytest.param(k, marks=pytest.mark.slow) for k in KINDS]
)
def kernel_kind(request) -> str:
    """Every registered model, for tests that run its kernel: ``slow`` but the default's."""
    return request.param


def test_the_built_in_models_are_registered():
    assert {"nonlinear", "linear"} <= set(KINDS)


# -- a. the declaration -----------------------------------------------------------------


def test_declaration_is_consistent(kind):
    s = SYSTEMS[kind]
    assert s.kind == kind
    assert s.n_states >= 1
    assert len(s.states) == len(s.state_units)
    assert len(set(s.states)) == len(s.states), "state names must be unique"
    assert all(isinstance(u, str) for u in s.state_units)
    assert 0 <= s.watched < s.n_states
    names = [p.name for p in s.params]
    assert len(set(names)) == len(names), f"parameter names must be unique: {names}"
    for p in s.params:
        assert p.name.isidentifier(), p.name
        assert p.lo <= p.hi, p
    assert isinstance(s.passive, bool)
    for f in ("rhs", "energy", "band_energy", "pack", "pad_table", "rhs_numpy", "energy_numpy"):
        assert callable(getattr(s, f)), f


@pytest.mark.parametrize(
    "variant",
    ["paper", "no_tmd_off_centre", "other_tmd", "unequal_pretension"],
)
def test_pack_gives_the_declared_layout(kind, variant):
    s = SYSTEMS[kind]
    case = Case.paper().replace(model=kind)
    case = {
        "paper": case,
        "no_tmd_off_centre": case.without_tmd().at_pose(0.2, -0.15),
        "other_tmd": case.with_tmd(mass=0.1, stiffness=12.0, damping=0.5).at_pose(-0.1, 0.25),
        "unequal_pretension": case.replace(pretension=(30.0, 45.0, 60.0, 80.0)),
    }[variant]
    pk = s.pack(case)
    assert len(pk.y0) == s.n_states
    assert all(np.isfinite(v) for v in pk.y0)
    assert len(pk.params) == s.n_params
    s.check(pk.params)  # raises naming the parameter outside its [lo, hi]
    table = np.asarray(pk.table)
    assert table.ndim == 1
    assert table.dtype == np.float64
    assert np.all(np.isfinite(table))
    padded = s.pad_table([table, table])
    assert padded.ndim == 2 and padded.shape[0] == 2
    assert np.array_equal(padded[0], padded[1])
    # The batch packer gives the same numbers.
    batch = pack([case])
    assert np.array_equal(batch.y0[0], np.asarray(pk.y0, dtype=float))
    assert np.array_equal(batch.params[0], np.asarray(pk.params, dtype=float))


def test_check_names_the_parameter_out_of_range(kind):
    s = SYSTEMS[kind]
    params = list(s.pack(Case.paper().replace(model=kind)).params)
    p = s.params[0]
    params[0] = p.hi * 2 + 1 if np.isfinite(p.hi) else p.lo - 1
    with pytest.raises(ValueError, match=p.name):
        s.check(params)


# -- b. agreement with SciPy --------------------------------------------------------------

SCIPY_CASES = {
    "centre_tmd": lambda c: c,
    "off_centre_no_tmd": lambda c: c.without_tmd().at_pose(0.2, -0.15),
    "other_tmd": lambda c: c.with_tmd(mass=0.1, stiffness=12.0, damping=0.5).at_pose(-0.1, 0.25),
}
T_SCIPY = 3.0
#: max |y_engine - y_scipy| per state, relative to max |y_scipy| of that state (measured: 2e-11 to 8e-10).
SCIPY_REL = 1e-8


@pytest.mark.slow  # tight tolerances: seconds per case, the default model's too
@pytest.mark.parametrize("label", list(SCIPY_CASES))
def test_trajectory_agrees_with_scipy_dop853(kind, label):
    s = SYSTEMS[kind]
    case = tight(SCIPY_CASES[label](Case.paper().replace(model=kind)), T_SCIPY)
    assert case.excitation.kind == "impulse"  # no applied force after t = 0
    t = np.linspace(0.0, T_SCIPY, 601)
    traj = simulate(case, t_eval=t).trajectory
    assert traj.y.shape == (t.size, s.n_states)
    assert np.all(np.isfinite(traj.y))
    for j, name in enumerate(s.states):
        assert np.array_equal(getattr(traj, name), traj.y[:, j])

    f = s.rhs_numpy(case)
    y0 = np.asarray(s.pack(case).y0, dtype=float)
    ref = solve_ivp(
        lambda tt, y: f(tt, y), (0.0, T_SCIPY), y0, method="DOP853", rtol=1e-12, atol=1e-14,
        t_eval=t,
    )  # fmt: skip
    assert ref.success, ref.message
    ys = ref.y.T
    for j, name in enumerate(s.states):
        scale = float(np.max(np.abs(ys[:, j])))
        err = float(np.max(np.abs(traj.y[:, j] - ys[:, j])))
        assert err <= SCIPY_REL * scale + 1e-13, (
            f"{kind}/{label}: state {name}: max |engine - scipy| = {err:.3g} "
            f"{s.state_units[j]}, {err / scale if scale else np.inf:.3g} of max |{name}| "
            f"= {scale:.3g}"
        )
    # The watched state moves (the comparison is not of two zeros).
    assert np.max(np.abs(ys[:, s.watched])) > 1e-3


# -- c. energy ------------------------------------------------------------------------------


def energies(case: Case, t: np.ndarray) -> tuple[np.ndarray, object]:
    s = SYSTEMS[case.model]
    result = simulate(case, t_eval=t)
    traj = result.trajectory
    assert np.all(np.isfinite(traj.y)), "the trajectory stopped early"
    e = s.energy_numpy(case)
    return np.array([e(y) for y in traj.y]), result


@pytest.mark.slow  # tight tolerances: seconds per case, the default model's too
@pytest.mark.parametrize("tmd", [True, False], ids=["tmd", "no_tmd"])
def test_energy_never_increases_with_damping(kind, tmd):
    s = SYSTEMS[kind]
    if not s.passive:
        pytest.skip(f"{kind} is not passive")
    case = Case.paper().replace(model=kind)
    case = tight(case if tmd else case.without_tmd(), 10.0)
    t = np.linspace(0.0, 10.0, 20001)
    e, result = energies(case, t)
    e0 = e[0]
    assert e0 > 0
    # The compiled energy (reported by the engine) is the NumPy one.
    assert result.energy_initial == pytest.approx(e0, rel=1e-12)
    rise = np.diff(e)
    worst = int(np.argmax(rise))
    assert rise[worst] <= 1e-9 * e0, (
        f"{kind}: energy rises by {rise[worst] / e0:.3g} E0 between t = {t[worst]:.4f} s "
        f"and {t[worst + 1]:.4f} s"
    )
    assert e[-1] < 0.9 * e0  # damping does dissipate


@pytest.mark.slow  # tight tolerances: seconds per case, the default model's too
@pytest.mark.parametrize("tmd", [True, False], ids=["tmd", "no_tmd"])
def test_energy_is_conserved_without_damping(kind, tmd):
    s = SYSTEMS[kind]
    if not s.passive:
        pytest.skip(f"{kind} is not passive")
    case = Case.paper().replace(model=kind, air_damping=0.0, damping=LinearLaw.constant(0.0))
    case = case.with_tmd(damping=0.0) if tmd else case.without_tmd()
    case = tight(case.at_pose(0.1, -0.2), 20.0)
    t = np.linspace(0.0, 20.0, 4001)
    e, result = energies(case, t)
    assert result.status_code != SETTLED and result.status != "SETTLED"
    drift = float(np.max(np.abs(e - e[0])) / e[0])
    assert drift <= 1e-7, f"{kind}: undamped energy drifts by {drift:.3g} E0 over 20 s"


# -- d. lane widths -------------------------------------------------------------------------


def varied_cases(kind: str) -> list[Case]:
    """Poses, TMD on and off, masses, stiffnesses, impulses, a half-sine pulse and an
    absolute band, all of model ``kind``."""
    rng = np.random.default_rng(11)
    base = Case.paper().replace(model=kind)
    cases = []
    for j in range(6):
        x, y = rng.uniform(-0.3, 0.3, size=2)
        c = (
            base.without_tmd().replace(air_damping=rng.uniform(0.5, 1.5))
            if j % 3 == 0
            else base.with_tmd(
                mass=rng.uniform(0.03, 0.15),
                stiffness=rng.uniform(5.0, 30.0),
                damping=rng.uniform(0.1, 0.6),
            )
        )
        cases.append(
            c.at_pose(x, y).replace(excitation=Excitation("impulse", rng.uniform(0.2, 2)))
        )
    cases.append(base.replace(excitation=Excitation("half_sine", peak_force=20.0, duration=0.05)))
    cases.append(base.replace(settling=Settling("absolute", 1e-3)).at_pose(-0.2, 0.15))
    return cases


_REFERENCE: dict[str, tuple] = {}


def reference(kind: str):
    if kind not in _REFERENCE:
        batch = pack(varied_cases(kind))
        _REFERENCE[kind] = (batch, run_packed(batch, lanes=1))
    return _REFERENCE[kind]


@pytest.mark.slow
@pytest.mark.parametrize("lanes", LANE_WIDTHS)
def test_every_lane_width_is_bit_identical(kernel_kind, lanes):
    kind = kernel_kind
    batch, ref = reference(kind)
    assert np.sum(ref[:, O_STATUS] == SETTLED) >= len(batch) - 1
    out = run_packed(batch, lanes=lanes)
    assert out.shape == ref.shape
    assert np.array_equal(out, ref, equal_nan=True), (
        f"{kind}: lanes={lanes} differs from lanes=1 in rows "
        f"{sorted(set(np.nonzero(~((out == ref) | (np.isnan(out) & np.isnan(ref))))[0]))}"
    )


# -- e. the kernel module in the tree -------------------------------------------------------


def test_kernel_module_in_the_tree_is_current(kernel_kind):
    kind = kernel_kind
    mod = kernel_module(kind)
    assert mod.SOURCE_SHA256 == source_hash(SYSTEMS[kind]), (
        f"numerics/generated/ is stale for {kind!r}: run python -m cdpr_tmd.numerics"
    )
    assert mod.__name__.startswith("cdpr_tmd.numerics.generated."), (
        f"{kind!r} runs a kernel generated into the user cache ({mod.__file__}), not the one "
        "in the tree: run python -m cdpr_tmd.numerics"
    )
    assert tuple(mod.LANE_WIDTHS) == tuple(LANE_WIDTHS)
    assert mod.N_STATES == SYSTEMS[kind].n_states
    for v in table_variants(SYSTEMS[kind]):
        assert callable(getattr(mod, f"run_c{v}"))
        assert callable(getattr(mod, f"solve_fixed_c{v}"))
